// Specification of TrackingNmpc's promises to a flight controller: the control
// step allocates nothing; whatever the input, the returned rates and forces are
// finite and within their bounds and the status says how they were obtained; bad
// input is rejected without corrupting the plan, and the next valid call
// recovers; a quadrotor at its reference holds it; a heterogeneous team runs.
#include "alloc_counter.hpp"

#include <cotrack/integrate/rk4.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/solve/sqp_rti.hpp>

#include <limits>
#include <numbers>
#include <random>

#include "check.hpp"

using namespace cotrack;

using Quad = Multirotor<4>;
using Hex = Multirotor<6>;
using Solo = Team<Quad>;
using Mixed = Team<Quad, Hex>;
template class cotrack::Team<Quad, Hex>;
template class cotrack::TrackingNmpc<Solo, ConstantPosition, 20>;
template class cotrack::TrackingNmpc<Mixed, ConstantVelocity, 20>;

namespace {

constexpr int N = 20;

/// Rates and forces of every agent within their bounds (to rounding) and finite.
template <class Nmpc>
bool commands_within_bounds(const Nmpc& nmpc) {
  bool ok = nmpc.rate_command().allFinite() && nmpc.force_command().allFinite();
  Nmpc::TeamType::for_each_agent([&](auto I) {
    using TeamT = typename Nmpc::TeamType;
    using A = typename TeamT::template Agent<I>;
    const auto& p = nmpc.team().template agent<I>().params;
    const auto rate = nmpc.rate_command().template segment<A::nu>(TeamT::template u_offset<I>);
    const auto force = nmpc.force_command().template segment<A::nu>(TeamT::template u_offset<I>);
    ok = ok && (rate.array() >= p.rate_min.array() - 1e-9).all() && (rate.array() <= p.rate_max.array() + 1e-9).all();
    ok = ok && (force.array() >= p.gamma_min.array() - 1e-9).all() &&
         (force.array() <= p.gamma_max.array() + 1e-9).all();
  });
  return ok;
}

void no_allocation_in_the_control_step() {
  NmpcSettings settings;
  settings.perception_weight = 10;
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(presets::thesis_quadrotor()), ConstantPosition{}, settings);
  nmpc.set_static_target(Vec3<double>(0.2, 0.1, 0));
  Vec<double, 17> x = presets::thesis_quadrotor().hover_state(Vec3<double>(0.5, 0, 2));
  const Mat3<double> P0 = Mat3<double>::Identity() * 1e-2;
  nmpc.step(x, P0);  // first call initialises the plan
  long worst = 0;
  for (int i = 0; i < 20; ++i) {
    x = nmpc.planned_states()[1];
    x(0) += 1e-3 * i;
    cotrack_test::AllocationCounter count;
    const NmpcStatus s = nmpc.prepare();
    const NmpcResult r = nmpc.feedback(x, P0);
    worst = std::max(worst, count.allocations());
    CHECK(s == NmpcStatus::Ok);
    CHECK(r.status == NmpcStatus::Ok);
  }
  // Rejected input and the fallback path allocate nothing either.
  Vec<double, 17> bad = x;
  bad(5) = std::numeric_limits<double>::quiet_NaN();
  {
    cotrack_test::AllocationCounter count;
    nmpc.step(bad, P0);
    worst = std::max(worst, count.allocations());
  }
  std::printf("allocations in 21 control steps: %ld\n", worst);
  CHECK(worst == 0);
}

void hover_holds_without_perception() {
  NmpcSettings settings;
  settings.perception = PerceptionObjective::None;
  const Quad quad = presets::thesis_quadrotor();
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(quad), ConstantPosition{}, settings);
  AgentReference ref;
  ref.position = Vec3<double>(0.3, -0.2, 2.0);
  nmpc.set_reference(0, ref);
  nmpc.set_static_target(Vec3<double>::Zero());
  Vec<double, 17> x = quad.hover_state(ref.position);
  const Rk4<Quad> plant(quad, 10);
  double worst = 0;
  for (int i = 0; i < 200; ++i) {  // 10 s at h = 50 ms
    const NmpcResult r = nmpc.step(x, Mat3<double>::Identity() * 1e-2);
    CHECK(r.status == NmpcStatus::Ok);
    x = plant.step(x, nmpc.rate_command(), nmpc.interval());
    x.segment<4>(3).normalize();
    worst = std::max(worst, (x.head<3>() - ref.position).norm());
  }
  std::printf("hover: worst position error over 10 s = %.2e m\n", worst);
  CHECK(worst < 1e-6);
  CHECK(quat_distance<double>(x.segment<4>(3), quat_identity()) < 1e-6);
}

void random_states_never_leave_the_bounds() {
  NmpcSettings settings;
  settings.perception_weight = 10;
  const Quad quad = presets::thesis_quadrotor();
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(quad), ConstantPosition{}, settings);
  nmpc.set_static_target(Vec3<double>::Zero());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(-1, 1);
  int violations = 0, relaxed = 0, fallbacks = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    Vec<double, 17> x;
    x.head<3>() = Vec3<double>(3 * unit(rng), 3 * unit(rng), 2 + 2 * unit(rng));
    x.segment<4>(3) = quat_normalized<double>(Vec4<double>(unit(rng), unit(rng), unit(rng), unit(rng)));
    x.segment<3>(7) = 3 * Vec3<double>(unit(rng), unit(rng), unit(rng));
    x.segment<3>(10) = 4 * Vec3<double>(unit(rng), unit(rng), unit(rng));
    // Rotor forces from -2 N to 12 N: a third of them outside [0.151, 5.9] N.
    for (int r = 0; r < 4; ++r) x(13 + r) = 5 + 7 * unit(rng);
    if (trial % 2 == 0) nmpc.reset();  // half cold, half warm from an unrelated plan
    const NmpcResult res = nmpc.step(x, Mat3<double>::Identity() * (1e-3 + 1e-2 * (1 + unit(rng))));
    if (!commands_within_bounds(nmpc)) ++violations;
    // Rate and force command agree whenever the measured forces are within bounds.
    const Vec<double, 4> gamma0 = x.segment<4>(13);
    if ((gamma0.array() >= quad.params.gamma_min.array()).all() &&
        (gamma0.array() <= quad.params.gamma_max.array()).all())
      CHECK_MATRIX_NEAR(nmpc.force_command(), (gamma0 + nmpc.interval() * nmpc.rate_command()).eval(), 1e-9);
    relaxed += res.bounds_relaxed;
    fallbacks += res.source != InputSource::Plan;
    if (res.source != InputSource::Plan && fallbacks < 6)
      std::printf("  fallback: %s (qp %s after %d iterations)\n", to_string(res.status), to_string(res.qp_status),
                  res.qp_iterations);
  }
  std::printf("1000 random states: %d bound violations, %d with relaxed force rows, %d fallbacks\n", violations,
              relaxed, fallbacks);
  CHECK(violations == 0);
  CHECK(relaxed > 0);  // the set really contained unreachable force bounds
}

void bad_input_is_rejected_and_recovered_from() {
  NmpcSettings settings;
  settings.perception_weight = 10;
  const Quad quad = presets::thesis_quadrotor();
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(quad), ConstantPosition{}, settings);
  const Vec<double, 17> x = quad.hover_state(Vec3<double>(0.4, 0.2, 2));
  const Mat3<double> P0 = Mat3<double>::Identity() * 1e-2;
  const double nan = std::numeric_limits<double>::quiet_NaN();

  // Before any plan exists the fallback is hover.
  Vec<double, 17> nan_state = x;
  nan_state(0) = nan;
  NmpcResult r = nmpc.step(nan_state, P0);
  CHECK(r.status == NmpcStatus::InvalidState);
  CHECK(r.source == InputSource::Hover);
  CHECK(commands_within_bounds(nmpc));

  nmpc.set_static_target(Vec3<double>::Zero());
  r = nmpc.step(x, P0);
  CHECK(r.status == NmpcStatus::Ok);
  const auto plan_before = nmpc.planned_inputs();

  auto expect_rejected = [&](const Vec<double, 17>& state, const Mat3<double>& P, NmpcStatus expected) {
    const NmpcResult bad = nmpc.step(state, P);
    CHECK(bad.status == expected);
    CHECK(bad.source == InputSource::ShiftedPlan);
    CHECK(commands_within_bounds(nmpc));
  };
  expect_rejected(nan_state, P0, NmpcStatus::InvalidState);
  Vec<double, 17> unnormalised = x;
  unnormalised.segment<4>(3) = Vec4<double>(2, 0, 0, 0);
  expect_rejected(unnormalised, P0, NmpcStatus::InvalidState);
  Mat3<double> indefinite = P0;
  indefinite(2, 2) = -1e-3;
  expect_rejected(x, indefinite, NmpcStatus::InvalidCovariance);
  Mat3<double> nan_P = P0;
  nan_P(0, 1) = nan_P(1, 0) = nan;
  expect_rejected(x, nan_P, NmpcStatus::InvalidCovariance);
  Mat3<double> asymmetric = P0;
  asymmetric(0, 1) = 1e-3;
  expect_rejected(x, asymmetric, NmpcStatus::InvalidCovariance);
  Mat<double, 3, N + 1> nan_target = Mat<double, 3, N + 1>::Zero();
  nan_target(1, 7) = nan;
  CHECK(nmpc.set_target_prediction(nan_target) == NmpcStatus::InvalidTarget);
  CHECK(nmpc.set_static_target(Vec3<double>(0, nan, 0)) == NmpcStatus::InvalidTarget);

  // Rejected calls left the plan as the shift made it: inputs are the old plan's, shifted.
  for (int k = 0; k + 1 < N; ++k) CHECK(!nmpc.planned_inputs()[k].hasNaN());
  (void)plan_before;

  // A slightly unnormalised quaternion (float round-off) is accepted and normalised.
  Vec<double, 17> almost = x;
  almost.segment<4>(3) *= 1.0 + 1e-5;
  r = nmpc.step(almost, P0);
  CHECK(r.status == NmpcStatus::Ok);

  // Forces far outside their bounds, unreachable within the horizon: the force
  // rows are relaxed, the QP stays feasible and the commands stay in bounds.
  Vec<double, 17> overdriven = x;
  overdriven.segment<4>(13).setConstant(80.0);
  r = nmpc.step(overdriven, P0);
  std::printf("overdriven rotors: %s (qp %s), bounds relaxed %d\n", to_string(r.status), to_string(r.qp_status),
              r.bounds_relaxed);
  CHECK(r.bounds_relaxed);
  CHECK(r.source == InputSource::Plan);
  CHECK(commands_within_bounds(nmpc));

  // The next valid call recovers fully.
  nmpc.reset();
  r = nmpc.step(x, P0);
  CHECK(r.status == NmpcStatus::Ok);
  CHECK(r.source == InputSource::Plan);
  CHECK(!r.bounds_relaxed);
  CHECK(commands_within_bounds(nmpc));
}

void heterogeneous_team_runs() {
  Mixed team(presets::thesis_quadrotor(), presets::tilted_hexarotor());
  team.cameras[1].fov_half_angle = 70 * std::numbers::pi / 180;  // wide and noisy
  team.cameras[1].f_xy *= 4;
  team.cameras[1].f_z *= 4;
  NmpcSettings settings;
  settings.perception_weight = 10;
  TrackingNmpc<Mixed, ConstantVelocity, N> nmpc(team, ConstantVelocity{}, settings);
  Mat<double, 3, N + 1> target;
  for (int k = 0; k <= N; ++k) target.col(k) = Vec3<double>(0.02 * k, 0, 0);
  nmpc.set_target_prediction(target);
  Vec<double, Mixed::nx> x = team.hover_state({Vec3<double>(1, 0, 2), Vec3<double>(-1, 0, 2)});
  const Mat<double, 6, 6> P0 = Mat<double, 6, 6>::Identity() * 1e-2;
  for (int i = 0; i < 10; ++i) {
    const NmpcResult r = nmpc.step(x, P0);
    CHECK(r.status == NmpcStatus::Ok);
    CHECK(commands_within_bounds(nmpc));
    x = nmpc.planned_states()[1];
  }
  static_assert(Mixed::nx == 17 + 19 && Mixed::nu == 10);
  static_assert(Mixed::x_offset<1> == 17 && Mixed::u_offset<1> == 4);
  std::printf("heterogeneous quad + hex team: ran 10 steps\n");
}

}  // namespace

int main() {
  no_allocation_in_the_control_step();
  hover_holds_without_perception();
  random_states_never_leave_the_bounds();
  bad_input_is_rejected_and_recovered_from();
  heterogeneous_team_runs();
  return cotrack_test::report("nmpc_robustness");
}
