// Specification of TrackingNmpc's hard field-of-view constraints
// (NmpcSettings::fov_constraints, ocp/fov_constraints.hpp):
// - cos α's gradient with respect to the pose (p, q) agrees with central finite
//   differences, for a tilted camera mounted off the body's centre, for the
//   optical and the level axis;
// - each condensed QP row (node k, selected agent, axis) is the derivative of
//   cos α at node k with respect to every input of the horizon, checked against
//   central finite differences of the NMPC's own RK4 map, and its lower bound
//   is cos θ - cos α_k; only the selected agents carry rows, two per node with
//   FovAxis::optical_and_level;
// - in closed loop (the examples' tuning), a target that dashes sideways
//   leaves a lone quadrotor's view without the constraint, and with it (the
//   default optical and level rows) stays within θ of the real optical axis at
//   every control period (the true angle, from the true state and the true
//   target), with the quadrotor following it and no failed step;
// - a cone that cannot be met (θ = 0.5° with the target 30° off axis) is
//   relaxed and reported (fov_relaxed, fov_violation > 0) without dropping the
//   rows, and every step still comes from a new plan, its commands within the
//   rotor bounds;
// - invalid settings are refused at construction, with the reason.
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/math/quaternion.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/sim/closed_loop.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPCs used here are compiled once, in instances/
#include "sight_losses.hpp"
#include "tuning.hpp"

using namespace cotrack;
using namespace cotrack::sim;
using V3 = Vec3<double>;
using Quad = instances::Quadrotor;
using Solo = instances::OneQuadrotor;
using Pair = instances::TwoQuadrotors;

namespace {

constexpr int N = 20;
constexpr double kDeg = std::numbers::pi / 180;

/// A camera tilted 20° about the body x axis from straight down, 5 cm off the
/// body's centre: every term of the gradient (the axis's and the centre's
/// dependence on q) is exercised.
Camera tilted_offset_camera() {
  Camera c = cotrack_examples::pinhole_camera();
  const double t = 20 * kDeg;
  Mat3<double> rx;
  rx << 1, 0, 0, 0, std::cos(t), -std::sin(t), 0, std::sin(t), std::cos(t);
  c.mounting = rx * Camera::downward();
  c.offset = V3(0.05, -0.02, -0.03);
  return c;
}

/// cos of the angle between the camera's optical axis and the ray to `target`,
/// computed here from the rotation matrix (not by Camera::axis_cosine).
double true_cosine(const Camera& camera, const V3& p, const Vec4<double>& q, const V3& target) {
  const Mat3<double> R = quat_to_rotation<double>(q.normalized());
  const V3 axis = R * camera.mounting.col(2);
  const V3 ray = target - (p + R * camera.offset);
  return axis.dot(ray) / (axis.norm() * ray.norm());
}

/// The same for the level axis: the camera of the body turned about the
/// vertical only, by the heading ψ = 2 atan2(q_z, q_w).
double true_level_cosine(const Camera& camera, const V3& p, const Vec4<double>& q, const V3& target) {
  const Vec4<double> u = q.normalized();
  const double psi = 2 * std::atan2(u(3), u(0));
  Mat3<double> yaw;
  yaw << std::cos(psi), -std::sin(psi), 0, std::sin(psi), std::cos(psi), 0, 0, 0, 1;
  const V3 axis = yaw * camera.mounting.col(2);
  const V3 ray = target - (p + quat_to_rotation<double>(u) * camera.offset);
  return axis.dot(ray) / ray.norm();
}

double true_angle_deg(const Camera& camera, const V3& p, const Vec4<double>& q, const V3& target) {
  return std::acos(std::clamp(true_cosine(camera, p, q, target), -1.0, 1.0)) / kDeg;
}

void cosine_gradient_matches_finite_differences() {
  const Camera camera = tilted_offset_camera();
  const V3 p(0.2, -0.1, 2.0), target(0.7, 0.4, 0.1);
  const Vec4<double> q = Vec4<double>(0.95, 0.08, -0.12, 0.27).normalized();
  for (const FovAxis axis : {FovAxis::optical, FovAxis::level}) {
    const bool optical = axis == FovAxis::optical;
    const FovLinearization lin = linearize_fov(camera, p, q, target, axis);
    CHECK(lin.valid);
    CHECK(std::abs(lin.cosine - (optical ? true_cosine(camera, p, q, target) : true_level_cosine(camera, p, q, target))) <
          1e-12);
    // On the unnormalised q, as the rows linearise it.
    auto cosine = [&](const V3& pe, const Vec4<double>& qe) {
      return optical ? camera.axis_cosine(pe, qe, target) : camera.level_axis_cosine(pe, qe, target);
    };
    Vec<double, 7> fd;
    const double eps = 1e-6;
    for (int i = 0; i < 7; ++i) {
      V3 pp = p, pm = p;
      Vec4<double> qp = q, qm = q;
      if (i < 3) {
        pp(i) += eps;
        pm(i) -= eps;
      } else {
        qp(i - 3) += eps;
        qm(i - 3) -= eps;
      }
      fd(i) = (cosine(pp, qp) - cosine(pm, qm)) / (2 * eps);
    }
    const double err = (lin.gradient - fd).norm() / fd.norm();
    std::printf("cos of the angle from the %s axis: gradient vs central differences, relative error %.2e\n",
                optical ? "optical" : "level", err);
    CHECK(err < 1e-7);
  }
  // Degenerate geometry: no row.
  CHECK(!linearize_fov(camera, p, q, camera.center(p, q)).valid);
}

/// The FOV rows of the first QP from hover (the initial plan is the hover,
/// inputs zero, so the plan has no gaps) against central finite differences
/// of cos α at node k through the NMPC's RK4 map (one RK4 step per interval);
/// with optical_and_level, each node has the optical row, then the level row.
template <class TeamT>
void rows_match_finite_differences(unsigned agents, int selected, FovAxis axis) {
  constexpr int K = TeamT::size, nx = 17, nu = 4 * K;
  const Quad quad = presets::thesis_quadrotor();
  TeamT team = [&] {
    if constexpr (K == 1) return TeamT(quad);
    else return TeamT(quad, quad);
  }();
  for (Camera& c : team.cameras) c = tilted_offset_camera();
  NmpcSettings s;
  s.perception = PerceptionObjective::None;
  s.fov_constraints.enabled = true;
  s.fov_constraints.half_angle = 60 * kDeg;
  s.fov_constraints.agents = agents;
  s.fov_constraints.axis = axis;
  TrackingNmpc<TeamT, ConstantPosition, N> nmpc(team, ConstantPosition{}, s);
  Mat<double, 3, N + 1> target;
  for (int k = 0; k <= N; ++k) target.col(k) = V3(0.6 + 0.03 * k, 0.3 - 0.02 * k, 0.0);
  CHECK(nmpc.set_target_prediction(target) == NmpcStatus::Ok);
  std::array<V3, K> positions;
  for (int i = 0; i < K; ++i) positions[static_cast<std::size_t>(i)] = V3(0.2 - 0.5 * i, -0.1 + 0.4 * i, 2.0);
  auto x0 = team.hover_state(positions);
  for (int i = 0; i < K; ++i)  // yawed hover is still hover
    x0.template segment<4>(nx * i + 3) = Vec4<double>(std::cos(0.35 + 0.2 * i), 0, 0, std::sin(0.35 + 0.2 * i));
  const NmpcResult r = nmpc.step(x0, Mat3<double>::Identity() * 1e-2);
  CHECK(r.source == InputSource::Plan);
  const Eigen::MatrixXd& A = nmpc.qp_constraints();
  const Eigen::VectorXd& lbA = nmpc.qp_row_lower_bounds();
  const bool both = axis == FovAxis::optical_and_level;
  const int axes = both ? 2 : 1, rows_fov = N * axes;
  const int force_rows = N * nu, slack = N * nu;
  CHECK(A.rows() == force_rows + rows_fov);  // per node, the selected agent's rows only
  CHECK(A.cols() == N * nu + 1);             // and one slack

  const Rk4<Quad> rk4(quad);
  const double h = nmpc.interval();
  const Camera& camera = team.cameras[static_cast<std::size_t>(selected)];
  // cos α of the selected agent at every node and for each axis (row order), inputs `u` from x0.
  auto cosines = [&](const Eigen::VectorXd& u) {
    Eigen::VectorXd c(rows_fov);
    Vec<double, nx> xa = x0.template segment<nx>(nx * selected);
    for (int k = 1; k <= N; ++k) {
      xa = rk4.step(xa, Vec<double, 4>(u.segment<4>((k - 1) * nu + 4 * selected)), h);
      const V3 p = xa.segment<3>(0), t = target.col(k);
      const Vec4<double> q = xa.segment<4>(3);
      const double optical = true_cosine(camera, p, q, t), level = true_level_cosine(camera, p, q, t);
      if (both) c.segment<2>(2 * (k - 1)) << optical, level;
      else c(k - 1) = axis == FovAxis::optical ? optical : level;
    }
    return c;
  };
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(N * nu);
  const Eigen::VectorXd base = cosines(zero);
  Eigen::MatrixXd fd(rows_fov, N * nu);
  const double eps = 1e-3;  // [N/s]
  for (int j = 0; j < N * nu; ++j) {
    Eigen::VectorXd up = zero, um = zero;
    up(j) = eps;
    um(j) = -eps;
    fd.col(j) = (cosines(up) - cosines(um)) / (2 * eps);
  }
  const Eigen::MatrixXd rows = A.block(force_rows, 0, rows_fov, N * nu);
  const double err = (rows - fd).norm() / fd.norm();
  const double bound_err =
      (lbA.segment(force_rows, rows_fov) - (Eigen::VectorXd::Constant(rows_fov, std::cos(60 * kDeg)) - base))
          .cwiseAbs()
          .maxCoeff();
  std::printf("%d agent(s), %s rows of agent %d: relative error vs central differences %.2e, bound error %.2e, "
              "angle at node N %.1f deg\n",
              K, both ? "optical and level" : axis == FovAxis::optical ? "optical-axis" : "level-axis", selected, err,
              bound_err, std::acos(base(rows_fov - axes)) / kDeg);
  CHECK(err < 1e-6);
  CHECK(fd.norm() > 1e-3);  // the rows do depend on the inputs
  CHECK(bound_err < 1e-9);
  CHECK((A.block(force_rows, slack, rows_fov, 1).array() == 1.0).all());  // every row softened by the slack
}

/// What a lone quadrotor did while its target dashed sideways.
struct DashFlight {
  double largest_angle_deg = 0;  ///< largest true angle between the optical axis and the target
  int lost_events = 0;           ///< losses of sight (the camera's own cone)
  int failed = 0;                ///< steps whose input did not come from a new plan
  int relaxed = 0;               ///< steps with a FOV row relaxed or slack taken
  double largest_violation = 0;  ///< largest FOV slack [cos α]
  double farthest = 0;           ///< largest horizontal distance from the target [m]
  double lowest = 1e9;           ///< lowest height [m]
  double largest_level_deg = 0;  ///< largest true angle from the level axis
  double largest_tilt_deg = 0;   ///< largest tilt of the body from level
};

// From 3 s to 6 s the target moves at (1.2, 0.6, 0) m/s (1.34 m/s), then stops.
constexpr double kDashAt = 3.0, kDashSpeed = 1.2, kDashFor = 3.0;  // [s], [m/s], [s]

DashFlight fly_dash(const FovConstraintSettings& fov) {
  Solo team(presets::thesis_quadrotor());
  team.cameras[0] = cotrack_examples::pinhole_camera();  // 60° half angle
  Scenario s;
  s.duration = 9;
  s.perception_start = 0.5;
  s.target = TargetTrajectory::scripted([](double t) {
    const double d = kDashSpeed * std::clamp(t - kDashAt, 0.0, kDashFor);
    return V3(d, 0.5 * d, 0);
  });
  s.agents = {cotrack_examples::free_agent(V3(0.3, 0.2, cotrack_examples::kHeight))};
  NmpcSettings settings = cotrack_examples::nmpc_settings(1);
  settings.fov_constraints = fov;
  const ConstantPosition nmpc_target{.noise_scale = cotrack_examples::kTargetNoise};
  ClosedLoop<Solo, ConstantPosition, ConstantVelocity> loop(team, nmpc_target, ConstantVelocity{.noise_scale = 0.002},
                                                            s, settings);
  cotrack_examples::SightLosses losses(1, 0.0);
  DashFlight f;
  loop.run([&](const StepRecord& r) {
    losses.observe(r);
    const AgentRecord& a = r.agent[0];
    f.largest_angle_deg = std::max(f.largest_angle_deg, true_angle_deg(team.cameras[0], a.position, a.attitude,
                                                                       r.target_position));
    f.failed += r.nmpc.source != InputSource::Plan;
    f.relaxed += r.nmpc.fov_relaxed || r.nmpc.fov_violation > 0;
    f.largest_violation = std::max(f.largest_violation, r.nmpc.fov_violation);
    f.farthest = std::max(f.farthest, (a.position - r.target_position).head<2>().norm());
    const double level = true_level_cosine(team.cameras[0], a.position, a.attitude, r.target_position);
    f.largest_level_deg = std::max(f.largest_level_deg, std::acos(std::clamp(level, -1.0, 1.0)) / kDeg);
    f.lowest = std::min(f.lowest, a.position.z());
    const double tilt = quat_to_rotation<double>(a.attitude.normalized())(2, 2);
    f.largest_tilt_deg = std::max(f.largest_tilt_deg, std::acos(std::clamp(tilt, -1.0, 1.0)) / kDeg);
  });
  f.lost_events = losses.lost_events();
  return f;
}

void a_dashing_target_stays_in_the_cone() {
  const DashFlight free = fly_dash(FovConstraintSettings{});
  FovConstraintSettings fov;
  fov.enabled = true;
  fov.axis = FovAxis::optical_and_level;  // the default (ocp/fov_constraints.hpp)
  fov.half_angle = 50 * kDeg;
  fov.back_off = 2 * kDeg;  // the estimate lags the dash and the plant flies between the nodes
  const DashFlight held = fly_dash(fov);
  std::printf("target dashing at %.2f m/s: without the constraint largest angle %.1f deg from the optical axis, %d "
              "losses, farthest %.2f m; with theta = 50 deg (rows at 48 deg) %.1f deg from the optical axis, %.1f deg "
              "from the level axis, largest tilt %.1f deg, %d losses, farthest %.2f m, lowest %.2f m; %d / %d failed "
              "steps; %d steps relaxed, largest slack %.3g\n",
              kDashSpeed * std::sqrt(1.25), free.largest_angle_deg, free.lost_events, free.farthest,
              held.largest_angle_deg, held.largest_level_deg, held.largest_tilt_deg, held.lost_events, held.farthest,
              held.lowest, free.failed, held.failed, held.relaxed, held.largest_violation);
  CHECK(free.lost_events >= 1);  // without it the dash takes the target out of view
  CHECK(free.largest_angle_deg > 60);
  CHECK(free.failed == 0);
  CHECK(held.largest_angle_deg <= 50);  // with it the target stays within θ of the real optical axis
  CHECK(held.largest_level_deg <= 50);  // and of the level axis
  CHECK(held.lost_events == 0);
  CHECK(held.farthest < 3.5);  // because the quadrotor follows it, not by tilting and flying off
  CHECK(held.lowest > 1.0);
  CHECK(held.failed == 0);
}

void an_infeasible_cone_is_relaxed_and_reported() {
  const Quad quad = presets::thesis_quadrotor();
  Solo team(quad);
  team.cameras[0] = cotrack_examples::pinhole_camera();
  NmpcSettings s = cotrack_examples::nmpc_settings(1);
  s.fov_constraints.enabled = true;
  s.fov_constraints.half_angle = 0.5 * kDeg;
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(team, ConstantPosition{}, s);
  ReferenceWeights held = cotrack_examples::reference_weights();
  held.position = V3(1, 1, 30);  // pulled to its reference: the cone stays out of reach
  nmpc.set_weights(0, held);
  AgentReference ref;
  ref.position = V3(1.15, 0, 2);  // 30° off the target, at 2 m
  nmpc.set_reference(0, ref);
  CHECK(nmpc.set_static_target(V3::Zero()) == NmpcStatus::Ok);
  auto x = team.hover_state({ref.position});
  const Rk4<Quad> plant(quad, 5);
  int relaxed = 0, took_slack = 0, dropped = 0, planned = 0, within_bounds = 0;
  double largest_violation = 0;
  const double start_angle = true_angle_deg(team.cameras[0], x.segment<3>(0), x.segment<4>(3), V3::Zero());
  constexpr int steps = 60;
  for (int i = 0; i < steps; ++i) {
    const NmpcResult r = nmpc.step(x, Mat3<double>::Identity() * 1e-3);
    relaxed += r.fov_relaxed;
    took_slack += r.fov_violation > 0;
    dropped += r.fov_dropped;
    planned += r.source == InputSource::Plan && r.status != NmpcStatus::QpFailed &&
               r.status != NmpcStatus::NumericalFailure;
    largest_violation = std::max(largest_violation, r.fov_violation);
    const Vec<double, 4> u = nmpc.rate_command(), f = nmpc.force_command();
    within_bounds += (u.array() >= quad.params.rate_min.array() - 1e-12).all() &&
                     (u.array() <= quad.params.rate_max.array() + 1e-12).all() &&
                     (f.array() >= quad.params.gamma_min.array() - 1e-12).all() &&
                     (f.array() <= quad.params.gamma_max.array() + 1e-12).all();
    x = plant.step(x, u, nmpc.interval());
    x.segment<4>(3).normalize();
  }
  const double end_angle = true_angle_deg(team.cameras[0], x.segment<3>(0), x.segment<4>(3), V3::Zero());
  std::printf("theta = 0.5 deg: of %d steps %d relaxed, %d took slack (largest %.3g), %d dropped the rows, %d from "
              "a new plan, %d within the rotor bounds; angle %.1f deg -> %.1f deg\n",
              steps, relaxed, took_slack, largest_violation, dropped, planned, within_bounds, start_angle, end_angle);
  CHECK(relaxed > 0);     // rows out of reach of the rate bounds were relaxed
  CHECK(took_slack > 0);  // and what remained was taken by the slack, reported
  CHECK(largest_violation > 0 && std::isfinite(largest_violation));
  CHECK(dropped == 0);  // never the last resort: the slack keeps the QP feasible
  CHECK(planned == steps);
  CHECK(within_bounds == steps);
}

/// The message of the std::invalid_argument TrackingNmpc throws for `s`, or "".
std::string refusal(const NmpcSettings& s) {
  try {
    TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(presets::thesis_quadrotor()), ConstantPosition{}, s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

void invalid_settings_are_refused() {
  NmpcSettings s;
  s.fov_constraints.enabled = true;
  CHECK(refusal(s).empty());
  s.fov_constraints.half_angle = 0;
  CHECK(refusal(s).find("half_angle") != std::string::npos);
  s.fov_constraints.half_angle = 100 * kDeg;
  CHECK(refusal(s).find("half_angle") != std::string::npos);
  s.fov_constraints.half_angle = 30 * kDeg;
  s.fov_constraints.back_off = 30 * kDeg;
  CHECK(refusal(s).find("back_off") != std::string::npos);
  s.fov_constraints.back_off = 0;
  s.fov_constraints.violation_weight = -1;
  CHECK(refusal(s).find("violation_weight") != std::string::npos);
  s.fov_constraints.violation_weight = 1e4;
  s.fov_constraints.recovery_rate = 0;
  CHECK(refusal(s).find("recovery_rate") != std::string::npos);
  s.fov_constraints.recovery_rate = 1;
  s.fov_constraints.max_correction = 0;
  CHECK(refusal(s).find("max_correction") != std::string::npos);
  s.fov_constraints.max_correction = 0.1;
  s.fov_constraints.agents = 0b10;  // agent 1 of a one-agent team
  CHECK(refusal(s).find("selects no agent") != std::string::npos);
  s.fov_constraints.enabled = false;  // disabled settings are not checked
  s.fov_constraints.half_angle = 0;
  CHECK(refusal(s).empty());
}

}  // namespace

int main() {
  cosine_gradient_matches_finite_differences();
  rows_match_finite_differences<Solo>(~0u, 0, FovAxis::optical);
  rows_match_finite_differences<Solo>(~0u, 0, FovAxis::level);
  rows_match_finite_differences<Solo>(~0u, 0, FovAxis::optical_and_level);
  rows_match_finite_differences<Pair>(0b10, 1, FovAxis::optical);
  rows_match_finite_differences<Pair>(0b10, 1, FovAxis::optical_and_level);
  a_dashing_target_stays_in_the_cone();
  an_infeasible_cone_is_relaxed_and_reported();
  invalid_settings_are_refused();
  return cotrack_test::report("nmpc_fov_constraint");
}
