// ClosedLoop (sim/closed_loop.hpp) with one quadrotor and the NMPC, RK4 plant:
// - hover at a fixed reference with perception off stays within 1 cm for 5 s,
//   one measurement fused per period, every NMPC step Ok;
// - the filter's covariance converges to the discrete Riccati fixed point
//   P = ((P + q dt I)⁻¹ + R⁻¹)⁻¹ computed here from the camera's R (1 %);
// - with rate-matched cameras the NMPC's embedded covariance at the end of the
//   horizon approaches the Kalman-Bucy steady state √q Λ^{-1/2}, Λ = f R⁻¹
//   (15 %), the consistency the examples rely on;
// - a target outside the field of view: no measurements, tr P grows exactly by
//   3 q per second (constant-position prediction);
// - a scheduled position step moves the agent by the step at its time;
// - a constant-velocity filter (richer than the NMPC's model) runs and tracks a
//   moving target seen from above;
// - the recorded force and rate violations are those of the plan's u_0 (before
//   the NMPC clips its commands), and stay at solver tolerance through a blow;
// - an inconsistent scenario is rejected at construction.
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/sim/closed_loop.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <stdexcept>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPCs used here are compiled once, in instances/

using namespace cotrack;
using namespace cotrack::sim;
using V3 = Vec3<double>;
using Solo = Team<Multirotor<4>>;

template class cotrack::sim::ClosedLoop<Solo, ConstantPosition>;
template class cotrack::sim::ClosedLoop<Solo, ConstantPosition, ConstantVelocity>;

namespace {

constexpr double kQ = 1e-3;

Solo solo() {
  Solo t(presets::thesis_quadrotor());
  t.cameras[0].variance_growth = 10;
  return t;
}

Scenario hover_scenario(const V3& target, double duration) {
  Scenario s;
  s.duration = duration;
  AgentSetup a;
  a.initial_position = V3(0, 0, 2);
  a.reference_policy = ReferencePolicy::Fixed;
  a.reference_position = V3(0, 0, 2);
  s.agents = {a};
  s.target = TargetTrajectory::fixed(target);
  return s;
}

NmpcSettings no_perception() {
  NmpcSettings n;
  n.perception = PerceptionObjective::None;
  return n;
}

void hover_and_filter() {
  const Solo team = solo();
  ClosedLoop<Solo, ConstantPosition> loop(team, ConstantPosition{.noise_scale = kQ}, ConstantPosition{.noise_scale = kQ},
                                          hover_scenario(V3::Zero(), 5.0), no_perception());
  double max_drift = 0;
  bool all_ok = true, one_each = true;
  int steps = loop.run([&](const StepRecord& r) {
    max_drift = std::max(max_drift, (r.agent[0].position - V3(0, 0, 2)).norm());
    all_ok = all_ok && r.nmpc.status == NmpcStatus::Ok && r.plant == PlantStatus::Ok && r.filter == KfStatus::kOk;
    one_each = one_each && r.measurements == 1 && r.agent[0].in_view;
  });
  CHECK(steps == 100);
  CHECK(max_drift < 0.01);
  CHECK(all_ok);
  CHECK(one_each);
  CHECK_NEAR(loop.time(), 5.0, 1e-9);

  // Discrete Riccati fixed point for the R the camera gives at this pose.
  const double dt = loop.control_period();
  const V3 camera_at(0, 0, 2), origin = V3::Zero();
  const Mat3<double> R = team.cameras[0].covariance(camera_at, origin);
  Mat3<double> P = Mat3<double>::Identity();
  for (int k = 0; k < 2000; ++k) P = ((P + kQ * dt * Mat3<double>::Identity()).inverse() + R.inverse()).inverse();
  // The loop ends after a prediction: the filter holds P + q dt I.
  const Mat3<double> Pf = loop.filter().covariance();
  const Mat3<double> P_pred = P + kQ * dt * Mat3<double>::Identity();
  CHECK((Pf - P_pred).norm() < 0.01 * P_pred.norm());

  // The embedded Kalman-Bucy steady state with the rate-matched camera (f = 20 Hz).
  const Mat3<double> Lambda = R.inverse() / dt;
  const Eigen::SelfAdjointEigenSolver<Mat3<double>> es(Lambda);
  const double kb_trace = std::sqrt(kQ) * es.eigenvalues().cwiseSqrt().cwiseInverse().sum();
  const double end_trace = loop.nmpc().planned_covariance(20).trace();
  CHECK(std::abs(end_trace / kb_trace - 1) < 0.15);
}

void unseen_target_grows() {
  // 5 m to the side at 2 m height: 68° off the axis, outside the 50° cone.
  Scenario s = hover_scenario(V3(5, 0, 0), 2.0);
  s.filter_initial_sigma = 0.2;
  ClosedLoop<Solo, ConstantPosition> loop(solo(), ConstantPosition{.noise_scale = kQ},
                                          ConstantPosition{.noise_scale = kQ}, s, no_perception());
  int fused = 0;
  loop.run([&](const StepRecord& r) { fused += r.measurements + (r.agent[0].in_view ? 1 : 0); });
  CHECK(fused == 0);
  CHECK_NEAR(loop.filter().covariance().trace(), 3 * (0.2 * 0.2 + kQ * 2.0), 1e-12);
}

void disturbance_at_its_time() {
  Scenario s = hover_scenario(V3::Zero(), 1.5);
  s.disturbances = DisturbanceSchedule({{1.0, 0, DisturbanceKind::PositionStep, V3(0.7, -0.3, 0)}});
  ClosedLoop<Solo, ConstantPosition> loop(solo(), ConstantPosition{.noise_scale = kQ},
                                          ConstantPosition{.noise_scale = kQ}, s, no_perception());
  V3 before = V3::Zero(), at = V3::Zero();
  int applied = 0;
  loop.run([&](const StepRecord& r) {
    if (std::abs(r.time - 0.95) < 1e-9) before = r.agent[0].position;
    if (std::abs(r.time - 1.0) < 1e-9) at = r.agent[0].position;
    applied += r.disturbances;
  });
  CHECK(applied == 1);
  CHECK((at - before - V3(0.7, -0.3, 0)).norm() < 1e-3);
}

void constant_velocity_filter() {
  // The examples' tuning (examples/common/tuning.hpp): z weight 30, input weight 1e-3, w = 5e3.
  Scenario s = hover_scenario(V3::Zero(), 4.0);
  s.agents[0].reference_policy = ReferencePolicy::HoldCurrentHorizontal;
  s.agents[0].weights.position.z() = 30;
  s.agents[0].weights.input = 1e-3;
  s.target = TargetTrajectory::piecewise_velocity(V3::Zero(), {{0.5, V3(0.2, 0, 0)}});
  NmpcSettings n;
  n.perception_weight = 5e3;
  Solo team = solo();
  team.cameras[0].fov_half_angle = 60 * 3.14159265358979 / 180;
  ClosedLoop<Solo, ConstantPosition, ConstantVelocity> loop(team, ConstantPosition{.noise_scale = kQ},
                                                            ConstantVelocity{.noise_scale = 0.002}, s, n);
  StepRecord last;
  loop.run([&](const StepRecord& r) { last = r; });
  CHECK(last.agent[0].in_view);
  CHECK((last.estimate_position - last.target_position).norm() < 0.05);
  CHECK(std::abs(last.estimate_velocity.x() - 0.2) < 0.05);
  CHECK(last.agent[0].force_violation <= 1e-9 && last.agent[0].rate_violation <= 1e-9);
}

void violations_are_the_plans() {
  // StepRecord's force and rate violations measure the plan's u_0 before the
  // NMPC clips its commands (which are within bounds by construction): recomputed
  // here from planned_inputs() after every step, through a 2 N s blow. The QP
  // enforces both bounds, so they stay at solver tolerance, and a plan within
  // them reaches the rotors unclipped.
  Scenario s = hover_scenario(V3::Zero(), 3.0);
  s.disturbances.add({.time = 1.0, .agent = 0, .kind = DisturbanceKind::ForceImpulse, .vector = V3(2.0, 0, 0)});
  NmpcSettings n;
  n.perception_weight = 5e3;
  ClosedLoop<Solo, ConstantPosition> loop(solo(), ConstantPosition{.noise_scale = kQ}, ConstantPosition{.noise_scale = kQ},
                                          s, n);
  const auto& p = loop.plant().team().agent<0>().params;
  double worst_mismatch = 0, worst_violation = 0, command_change = 0;
  int plans_within_bounds = 0;
  bool moved = false;
  while (!loop.done()) {
    const Vec<double, 4> gamma = loop.state().segment<4>(Multirotor<4>::ig);
    const StepRecord& r = loop.step();
    const Vec<double, 4> u0 = loop.nmpc().planned_inputs()[0];
    const Vec<double, 4> f = gamma + loop.control_period() * u0;
    const double rate = std::max(0.0, std::max((u0 - p.rate_max).maxCoeff(), (p.rate_min - u0).maxCoeff()));
    const double force = std::max(0.0, std::max((f - p.gamma_max).maxCoeff(), (p.gamma_min - f).maxCoeff()));
    if (r.nmpc.source != InputSource::Hover)
      worst_mismatch = std::max({worst_mismatch, std::abs(rate - r.agent[0].rate_violation),
                                 std::abs(force - r.agent[0].force_violation)});
    worst_violation = std::max({worst_violation, r.agent[0].rate_violation, r.agent[0].force_violation});
    // Clipping is there for bad plans only: a plan within its bounds is sent as
    // it is (the command is the plan's u_0 to rounding). The measured γ is the
    // one the NMPC saw: the plant's state before the step.
    if (r.nmpc.source == InputSource::Plan && rate == 0 && force == 0) {
      command_change = std::max(command_change, (loop.nmpc().rate_command() - u0).cwiseAbs().maxCoeff());
      ++plans_within_bounds;
    }
    moved = moved || r.agent[0].velocity.norm() > 0.5;
  }
  CHECK(moved);  // the blow did act (2 N s on 1.39 kg: 1.4 m/s)
  CHECK(worst_mismatch < 1e-12);
  CHECK(worst_violation < 1e-6);
  CHECK(plans_within_bounds > 0);
  CHECK(command_change < 1e-9);
}

void rejects_bad_scenarios() {
  Scenario two = hover_scenario(V3::Zero(), 1.0);
  two.agents.push_back(two.agents[0]);
  bool threw = false;
  try {
    ClosedLoop<Solo, ConstantPosition> loop(solo(), {}, {}, two, no_perception());
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  CHECK(threw);
  Scenario zero = hover_scenario(V3::Zero(), 1.0);
  zero.camera_samples_per_period = 0;
  threw = false;
  try {
    ClosedLoop<Solo, ConstantPosition> loop(solo(), {}, {}, zero, no_perception());
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  CHECK(threw);
}

}  // namespace

int main() {
  hover_and_filter();
  unseen_target_grows();
  disturbance_at_its_time();
  constant_velocity_filter();
  violations_are_the_plans();
  rejects_bad_scenarios();
  return cotrack_test::report("sim_closed_loop");
}
