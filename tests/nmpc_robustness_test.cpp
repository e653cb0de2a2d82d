// Specification of TrackingNmpc's promises to a flight controller (that the
// control step allocates nothing is nmpc_allocation_test's): whatever the
// input, the returned rates and forces are finite and within their bounds and
// the status says how they were obtained; bad input is rejected without
// corrupting the plan, and the next valid call recovers; a quadrotor at its
// reference holds it; a heterogeneous team runs.
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPCs used here are compiled once, in instances/

using namespace cotrack;

using Quad = Multirotor<4>;
using Hex = Multirotor<6>;
using Solo = Team<Quad>;
using Mixed = Team<Quad, Hex>;
template class cotrack::Team<Quad, Hex>;

namespace {

constexpr int N = 20;
/// Fallbacks allowed among the 1000 random states (1 measured; the test prints
/// the count).
constexpr int kMaxRandomStateFallbacks = 10;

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
  int violations = 0, plan_violations = 0, relaxed = 0, fallbacks = 0, inaccurate = 0, capped = 0;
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
    // The clipped commands are within bounds by construction; what the QP
    // promises is that the plan itself is: u_k within the rate bounds and, where
    // the force rows were not relaxed, γ_k within the force bounds, to the
    // tolerance NmpcSettings::plan_force_tolerance (1e-6 N) that separates Ok
    // from QpInaccurate. A capped QP (QpIterationLimit) promises neither.
    if (res.status == NmpcStatus::Ok) {
      constexpr double tol = 1e-6 + 1e-9;
      for (int k = 0; k < N; ++k) {
        const Vec<double, 4>& u = nmpc.planned_inputs()[static_cast<std::size_t>(k)];
        if ((u.array() < quad.params.rate_min.array() - tol).any() ||
            (u.array() > quad.params.rate_max.array() + tol).any())
          ++plan_violations;
        const Vec<double, 4> gamma = nmpc.planned_states()[static_cast<std::size_t>(k + 1)].segment<4>(13);
        if (!res.bounds_relaxed && ((gamma.array() < quad.params.gamma_min.array() - tol).any() ||
                                    (gamma.array() > quad.params.gamma_max.array() + tol).any()))
          ++plan_violations;
      }
    }
    inaccurate += res.status == NmpcStatus::QpInaccurate;
    capped += res.status == NmpcStatus::QpIterationLimit;
    relaxed += res.bounds_relaxed;
    fallbacks += res.source != InputSource::Plan;
    if (res.source != InputSource::Plan && fallbacks < 6)
      std::printf("  fallback: %s (qp %s after %d iterations)\n", to_string(res.status), to_string(res.qp_status),
                  res.qp_iterations);
  }
  std::printf("1000 random states: %d bound violations, %d plan bound violations (of Ok results), %d with relaxed "
              "force rows, %d fallbacks, %d QPs capped, %d inaccurate\n",
              violations, plan_violations, relaxed, fallbacks, capped, inaccurate);
  CHECK(violations == 0);
  CHECK(plan_violations == 0);
  // Most of these states are far from anything a flight would see, but the
  // controller must still solve them: a fallback is the exception.
  CHECK(fallbacks <= kMaxRandomStateFallbacks);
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

  // Each rejected call follows the stored plan: the j-th applies its input j
  // (control period = h, so one shift per call), not the same input again.
  int rejected = 0;
  auto expect_rejected = [&](const Vec<double, 17>& state, const Mat3<double>& P, NmpcStatus expected) {
    const NmpcResult bad = nmpc.step(state, P);
    ++rejected;
    CHECK(bad.status == expected);
    CHECK(bad.source == InputSource::ShiftedPlan);
    CHECK(commands_within_bounds(nmpc));
    const Vec<double, 4> planned =
        plan_before[static_cast<std::size_t>(rejected)].cwiseMax(quad.params.rate_min).cwiseMin(quad.params.rate_max);
    CHECK_MATRIX_NEAR(nmpc.rate_command(), planned, 1e-9);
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
  // A rejected target prediction leaves a stale one: every step falls back
  // (InvalidTarget) until a valid prediction is set.
  Mat<double, 3, N + 1> nan_target = Mat<double, 3, N + 1>::Zero();
  nan_target(1, 7) = nan;
  CHECK(nmpc.set_target_prediction(nan_target) == NmpcStatus::InvalidTarget);
  expect_rejected(x, P0, NmpcStatus::InvalidTarget);
  CHECK(nmpc.set_static_target(Vec3<double>(0, nan, 0)) == NmpcStatus::InvalidTarget);
  expect_rejected(x, P0, NmpcStatus::InvalidTarget);

  // The rejected calls changed nothing but the plan's clock: its inputs are the
  // old plan's, shifted by one period per call.
  for (int k = 0; k + rejected < N; ++k)
    CHECK(nmpc.planned_inputs()[static_cast<std::size_t>(k)] == plan_before[static_cast<std::size_t>(k + rejected)]);
  CHECK(nmpc.set_static_target(Vec3<double>::Zero()) == NmpcStatus::Ok);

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

void invalid_obstacles_and_settings_are_refused() {
  NmpcSettings settings;
  settings.perception_weight = 10;
  settings.max_obstacles = 1;
  settings.distance_constraints.enabled = true;
  const Quad quad = presets::thesis_quadrotor();
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(quad), ConstantPosition{}, settings);
  nmpc.set_static_target(Vec3<double>::Zero());
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const SphereObstacle far{Vec3<double>(5, 5, 2), 0.5};
  CHECK(nmpc.set_obstacles(&far, 1));
  for (const SphereObstacle& bad : {SphereObstacle{Vec3<double>(nan, 0, 2), 0.5},
                                    SphereObstacle{Vec3<double>(1, 0, 2), -0.5},
                                    SphereObstacle{Vec3<double>(1, 0, 2), inf},
                                    SphereObstacle{Vec3<double>(1, 0, 2), nan}})
    CHECK(!nmpc.set_obstacles(&bad, 1));
  // The refused obstacles changed nothing: the distance rows still solve.
  Vec<double, 17> x = quad.hover_state(Vec3<double>(0.3, 0, 2));
  for (int i = 0; i < 10; ++i) {
    const NmpcResult r = nmpc.step(x, Mat3<double>::Identity() * 1e-2);
    CHECK(r.status == NmpcStatus::Ok);
    x = nmpc.planned_states()[1];
  }
  // Non-finite settings are refused at construction with a message.
  auto refused = [&](auto edit) {
    NmpcSettings s;
    edit(s);
    try {
      TrackingNmpc<Solo, ConstantPosition, N> bad(Solo(quad), ConstantPosition{}, s);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what()).find("cotrack::TrackingNmpc") != std::string::npos;
    }
    return false;
  };
  CHECK(refused([&](NmpcSettings& s) { s.variance_guard = inf; }));
  CHECK(refused([&](NmpcSettings& s) { s.information_floor = inf; }));
  CHECK(refused([&](NmpcSettings& s) { s.perception_trace_limit = std::nan(""); }));
  CHECK(refused([&](NmpcSettings& s) { s.lost_target_pull.weight = std::nan(""); }));
  CHECK(refused([&](NmpcSettings& s) { s.lost_target_pull.weight = -1; }));
  CHECK(refused([&](NmpcSettings& s) { s.lost_target_pull.scale = std::nan(""); }));
  CHECK(refused([&](NmpcSettings& s) { s.lost_target_pull.scale = 0; }));
  CHECK(refused([&](NmpcSettings& s) { s.lost_target_pull.half_angle = std::nan(""); }));
  CHECK(refused([&](NmpcSettings& s) { s.lost_target_pull.half_angle = 4; }));
  CHECK(refused([&](NmpcSettings& s) { s.avoidance.weight = inf; }));
  CHECK(refused([&](NmpcSettings& s) { s.quaternion_tolerance = inf; }));
  // Times that would make h or τ underflow, or a period beyond the plan
  // (fuzz/findings/nmpc_horizon_underflow, nmpc_shift_int_overflow).
  CHECK(refused([](NmpcSettings& s) { s.horizon = 4.9e-323; }));
  CHECK(refused([](NmpcSettings& s) { s.horizon = 1e-307; }));  // normal, but h = T / 20 is not
  CHECK(refused([](NmpcSettings& s) { s.control_period = 1e-310; }));
  CHECK(refused([](NmpcSettings& s) { s.control_period = 2 * s.horizon; }));
  CHECK(!refused([](NmpcSettings& s) { s.control_period = s.horizon; }));
  CHECK(!refused([](NmpcSettings&) {}));
}

// A first step from an absurd but finite state (rotor forces of 1e20 N) fails,
// and must not poison what the controller keeps: the force rows are built once,
// and were built from that step's non-finite linearisation
// (fuzz/findings/nmpc_cold_step_poisons_rows). Valid steps afterwards plan again.
void an_absurd_first_state_does_not_poison_the_controller() {
  const Quad quad = presets::thesis_quadrotor();
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(quad), ConstantPosition{}, NmpcSettings{});
  nmpc.set_static_target(Vec3<double>::Zero());
  Vec<double, 17> absurd = quad.hover_state(Vec3<double>(0.3, 0, 2));
  absurd.segment<4>(Quad::ig).setConstant(1e20);
  const NmpcResult first = nmpc.step(absurd, Mat3<double>::Identity() * 1e-2);
  CHECK(first.status != NmpcStatus::Ok);
  CHECK(commands_within_bounds(nmpc));
  const Vec<double, 17> hover = quad.hover_state(Vec3<double>(0.3, 0, 2));
  int ok = 0;
  for (int i = 0; i < 5; ++i) {
    ok += nmpc.step(hover, Mat3<double>::Identity() * 1e-2).status == NmpcStatus::Ok;
    CHECK(commands_within_bounds(nmpc));
  }
  CHECK(ok >= 4);
}

// The last line of defence: whatever rate reaches the command, it leaves finite
// and within bounds (a NaN passes through min/max clipping unless caught).
void the_rotor_command_never_passes_a_nan() {
  const Quad quad = presets::thesis_quadrotor();
  const Solo team(quad);
  RotorCommand<Solo> command(team, 0.05);
  const Vec<double, 17> x = quad.hover_state(Vec3<double>(0, 0, 1));
  Vec<double, 4> u(std::numeric_limits<double>::quiet_NaN(), 1e9, -std::numeric_limits<double>::infinity(), 0.5);
  command.set(x, u);
  CHECK(command.rate().allFinite() && command.force().allFinite());
  CHECK_NEAR(command.rate()(0), 0.0, 0.0);
  CHECK(command.rate()(1) > 0 && command.rate()(1) <= quad.params.rate_max(1));
  CHECK_NEAR(command.rate()(2), 0.0, 0.0);
  CHECK_NEAR(command.rate()(3), 0.5, 1e-9);
  CHECK(((command.force() - x.segment<4>(Quad::ig)) / 0.05 - command.rate()).cwiseAbs().maxCoeff() < 1e-6);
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
  hover_holds_without_perception();
  random_states_never_leave_the_bounds();
  bad_input_is_rejected_and_recovered_from();
  invalid_obstacles_and_settings_are_refused();
  an_absurd_first_state_does_not_poison_the_controller();
  the_rotor_command_never_passes_a_nan();
  heterogeneous_team_runs();
  return cotrack_test::report("nmpc_robustness");
}
