// Specification of DisturbanceObserver and offset-free MPC
// (TrackingNmpc::set_disturbance).
// - On a plant that is the model plus constant accelerations, the linear
//   estimate's error shrinks by exactly (1 - τ/T_d) per period, and the
//   angular estimate converges to the true one.
// - A non-finite state, rate or period is refused and changes nothing; the
//   estimates stay within their caps; an update allocates nothing.
// - set_disturbance refuses non-finite offsets; with zero offsets the NMPC's
//   plan is bit-identical to one that never had any.
// - In closed loop on a plant with mass +20 %, thrusts ±20 % and a constant
//   wind, a hovering quadrotor settles off its position reference without the
//   observer and on it with the observer.
#include <cotrack/estimate/disturbance_observer.hpp>
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "alloc_counter.hpp"
#include "check.hpp"
#include "shared_instances.hpp"  // the NMPC used here is compiled once, in instances/

using namespace cotrack;

using Quad = Multirotor<4>;
using Solo = Team<Quad>;

namespace {

constexpr double kPeriod = 0.05;  // [s]

Quad with_offsets(const Quad& model, const Vec3<double>& linear, const Vec3<double>& angular) {
  auto p = model.params;
  p.acceleration_offset = linear;
  p.angular_acceleration_offset = angular;
  return Quad(p);
}

void estimates_converge_on_a_plant_that_is_the_model_plus_constant_accelerations() {
  const Quad quad = presets::thesis_quadrotor();
  const Solo team(quad);
  DisturbanceObserverSettings settings;
  settings.time_constant = 0.5;
  const double shrink = 1.0 - kPeriod / settings.time_constant;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> rate(-2.0, 2.0);
  // Flies 60 periods of random rotor rates on the model plus (d, alpha) and returns the observer.
  auto observe = [&](const Vec3<double>& d, const Vec3<double>& alpha, bool exact) {
    const Rk4<Quad> plant(with_offsets(quad, d, alpha));
    DisturbanceObserver<Solo> observer(team, settings);
    Vec<double, 17> x = team.hover_state({Vec3<double>(0.0, 0.0, 1.0)});
    double previous_error = d.norm();
    for (int k = 0; k < 60; ++k) {
      const Vec<double, 4> u(rate(rng), rate(rng), rate(rng), rate(rng));
      const Vec<double, 17> next = plant.step(x, u, kPeriod);
      CHECK(observer.update(x, u, next, kPeriod));
      const double error = (observer.linear(0) - d).norm();
      if (exact) CHECK_NEAR(error, shrink * previous_error, 1e-9);
      previous_error = error;
      x = next;
    }
    std::printf("after 60 periods: linear error %.2e of %.2f m/s², angular error %.2e of %.2f rad/s²\n",
                previous_error, d.norm(), (observer.angular(0) - alpha).norm(), alpha.norm());
    return observer;
  };
  // Linear alone: v's misprediction is (d - d̂) τ exactly, so the error shrinks
  // geometrically and ω is predicted exactly.
  const Vec3<double> d(0.4, -0.3, 0.6), alpha(1.0, -2.0, 0.5);
  const auto linear_only = observe(d, Vec3<double>::Zero(), true);
  CHECK(linear_only.angular(0).norm() < 1e-9);
  // Both: the attitude couples them, and both still converge.
  const auto both = observe(d, alpha, false);
  CHECK((both.linear(0) - d).norm() < 2e-2 * d.norm());
  CHECK((both.angular(0) - alpha).norm() < 2e-2 * alpha.norm());
}

void bad_input_is_refused_and_estimates_stay_capped() {
  const Solo team(presets::thesis_quadrotor());
  DisturbanceObserverSettings settings;
  settings.max_linear = 0.5;
  settings.max_angular = 1.0;
  DisturbanceObserver<Solo> observer(team, settings);
  const Vec<double, 17> x = team.hover_state({Vec3<double>(0.0, 0.0, 1.0)});
  Vec<double, 17> pushed = x;
  pushed.segment<3>(Quad::iv) = Vec3<double>(5.0, 0.0, 0.0);  // far more than the caps in one period
  pushed.segment<3>(Quad::iw) = Vec3<double>(0.0, 5.0, 0.0);
  const Vec<double, 4> u = Vec<double, 4>::Zero();
  CHECK(observer.update(x, u, pushed, kPeriod));
  const Vec3<double> linear = observer.linear(0), angular = observer.angular(0);
  CHECK_NEAR(linear.norm(), 0.5, 1e-12);
  CHECK_NEAR(angular.norm(), 1.0, 1e-12);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  Vec<double, 17> bad = pushed;
  bad(4) = nan;
  CHECK(!observer.update(x, u, bad, kPeriod));
  CHECK(!observer.update(bad, u, pushed, kPeriod));
  CHECK(!observer.update(x, Vec<double, 4>::Constant(nan), pushed, kPeriod));
  CHECK(!observer.update(x, u, pushed, 0.0));
  CHECK(!observer.update(x, u, pushed, nan));
  CHECK(observer.linear(0) == linear && observer.angular(0) == angular);

  CHECK(cotrack_test::allocation_counter_works());
  cotrack_test::AllocationCounter count;
  for (int k = 0; k < 10; ++k) observer.update(x, u, pushed, kPeriod);
  CHECK(count.allocations() == 0);

  observer.reset();
  CHECK(observer.linear(0).isZero(0) && observer.angular(0).isZero(0));
  settings.time_constant = 0;
  bool threw = false;
  try {
    DisturbanceObserver<Solo> invalid(team, settings);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  CHECK(threw);
}

void set_disturbance_refuses_non_finite_offsets_and_zero_changes_nothing() {
  const Solo team(presets::thesis_quadrotor());
  TrackingNmpc<Solo, ConstantPosition, 20> plain(team, ConstantPosition{}), offset(team, ConstantPosition{});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(!offset.set_disturbance(0, Vec3<double>(nan, 0, 0)));
  CHECK(!offset.set_disturbance(0, Vec3<double>::Zero(), Vec3<double>(0, 0, nan)));
  CHECK(!offset.set_disturbance(1, Vec3<double>::Zero()));
  CHECK(offset.team().agent<0>().params.acceleration_offset.isZero(0));
  CHECK(offset.set_disturbance(0, Vec3<double>::Zero(), Vec3<double>::Zero()));
  const Vec<double, 17> x0 = team.hover_state({Vec3<double>(0.3, -0.2, 1.5)});
  const Mat3<double> P0 = 0.01 * Mat3<double>::Identity();
  for (auto* n : {&plain, &offset}) {
    n->set_static_target(Vec3<double>::Zero());
    AgentReference ref;
    ref.position = Vec3<double>(0.0, 0.0, 2.0);
    n->set_reference(0, ref);
  }
  for (int k = 0; k < 3; ++k) {
    plain.step(x0, P0);
    offset.step(x0, P0);
  }
  CHECK(plain.planned_states()[20] == offset.planned_states()[20]);
  // A non-zero offset moves the plan: a wind along +x carries it downwind.
  CHECK(offset.set_disturbance(0, Vec3<double>(1.0, 0.0, 0.0)));
  CHECK(offset.team().agent<0>().params.acceleration_offset.x() == 1.0);
  offset.step(x0, P0);
  plain.step(x0, P0);
  CHECK(offset.planned_states()[20](0) > plain.planned_states()[20](0));
}

/// The plant's quadrotor: mass +20 %, rotor thrusts and reaction torques ±20 % alternating.
Quad mismatched(const Quad& model) {
  auto p = model.params;
  p.mass *= 1.2;
  for (int i = 0; i < 4; ++i) {
    const double f = i % 2 == 0 ? 1.2 : 0.8;
    p.allocation.G_f.col(i) *= f;
    p.allocation.G_t.col(i) *= f;
  }
  return Quad(p);
}

/// Mean distance from the position reference over the last 5 s of 15 s of
/// hover on the mismatched plant in a constant wind [m].
double hover_offset(bool observe) {
  const Quad quad = presets::thesis_quadrotor();
  const Solo team(quad);
  TrackingNmpc<Solo, ConstantPosition, 20> nmpc(team, ConstantPosition{});
  nmpc.set_static_target(Vec3<double>::Zero());
  const Vec3<double> reference(0.5, -0.5, 2.0);
  AgentReference ref;
  ref.position = reference;
  CHECK(nmpc.set_reference(0, ref));
  ReferenceWeights w;
  w.position = Vec3<double>::Constant(10.0);  // a position hold, not the thesis's freed horizontal references
  CHECK(nmpc.set_weights(0, w));
  DisturbanceObserver<Solo> observer(nmpc.team());
  const Quad plant_quad = mismatched(quad);
  const Rk4<Quad> plant(with_offsets(plant_quad, Vec3<double>(1.0, 0.6, 0.2) / plant_quad.params.mass,
                                     Vec3<double>::Zero()), 5);
  const Mat3<double> P0 = 0.01 * Mat3<double>::Identity();
  Vec<double, 17> x = team.hover_state({reference});
  Vec<double, 17> x_prev = x;
  Vec<double, 4> u_prev = Vec<double, 4>::Zero();
  double sum = 0;
  int n = 0, failed = 0;
  for (int k = 0; k < 300; ++k) {
    if (observe && k > 0) {
      CHECK(observer.update(x_prev, u_prev, x, kPeriod));
      CHECK(observer.apply_to(nmpc));
    }
    const NmpcResult r = nmpc.step(x, P0);
    failed += r.status == NmpcStatus::Ok || r.status == NmpcStatus::QpIterationLimit ? 0 : 1;
    x_prev = x;
    u_prev = nmpc.rate_command();
    x = plant.step(x, u_prev, kPeriod);
    x.segment<4>(Quad::iq).normalize();
    if (k >= 200) {
      sum += (x.head<3>() - reference).norm();
      ++n;
    }
  }
  CHECK(failed == 0);
  const double offset = sum / n;
  std::printf("%s the observer: %.4f m from the reference (mean of the last 5 s); estimate %.3f %.3f %.3f m/s²\n",
              observe ? "with" : "without", offset, observer.linear(0).x(), observer.linear(0).y(),
              observer.linear(0).z());
  return offset;
}

void offset_free_mpc_holds_the_reference_in_wind_and_model_error() {
  const double without = hover_offset(false), with = hover_offset(true);
  CHECK(without > 0.05);
  CHECK(with < 0.01);
}

}  // namespace

int main() {
  estimates_converge_on_a_plant_that_is_the_model_plus_constant_accelerations();
  bad_input_is_refused_and_estimates_stay_capped();
  set_disturbance_refuses_non_finite_offsets_and_zero_changes_nothing();
  offset_free_mpc_holds_the_reference_in_wind_and_model_error();
  return cotrack_test::report("disturbance_observer");
}
