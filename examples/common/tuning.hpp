#pragma once
// The examples' shared NMPC tuning, target noise and camera, with the reasons.
//
// Scales. The IKF fuses one image per control period (20 Hz) and the NMPC gets
// rate-matched cameras (Scenario::match_information_rate), so its embedded
// Kalman-Bucy filter predicts what the IKF reaches. That holds when the
// process noise per image is below the lateral measurement variance
// (q·dt ≲ f_xy), otherwise the discrete filter does better than the
// continuous one: with the target model's Q_c = q I, q = 1e-4 m²/s
// (kTargetNoise, a target that is nearly still), IKF and embedded tr P agree to
// ~10 %; with q = 1e-3 the two-agent covariances differed by 75 %. One
// quadrotor 2 m above the target then has tr P ≈ 2.4e-4 m², two ≈ 2.5e-5 m².
//
// Perception weight 5e4 (kPerceptionWeight): w tr P is then 1-10 per node,
// above what an agent pays in reference terms for moving a metre over the
// horizon, so perception decides where the agents go. In
// optimal_config_dual, 1.6e4 left the pair short of orthogonal after 15 s
// (ray dot 0.2-0.3); 1e5 and more made the pair slide to the edge of the
// field of view and lose the target (see the camera below).
//
// z position weight 30 (table 6.1: 0.1). With variances that grow with
// distance, "closer is better" pulls the agents down: the balance is
// z ≈ z_ref - w ∂trP/∂z / (2 w_z); 30 holds them within ~0.1 m of 2 m. x, y
// weights stay at table 6.1's 0.01: with the references reset to the current
// position every step they act as damping only. Attitude weights stay at 0.75:
// raising them to 10-50 changed nothing measurable.
//
// Camera. The default camera (f_xy 2.75e-5 m², f_z 2.75e-3 m² at 1 m) with a
// 60° half angle instead of 50°: a quadrotor's camera is body-fixed, and to
// move towards the target it must tilt the camera away from it. Near the edge
// of the field of view, where the smooth visibility is steep, the NMPC then
// prefers to tilt the camera towards the target, which accelerates the agent
// away from it: with 50°, two agents at their optimum (41° off axis) drifted
// outwards and lost the target after a disturbance. With 60° the optimum lies
// 15-30° inside the cone.

#include <cotrack/model/camera.hpp>
#include <cotrack/ocp/costs.hpp>
#include <cotrack/solve/sqp_rti.hpp>

#include <numbers>

#include "cli.hpp"
#include "experiment.hpp"

namespace cotrack_examples {

/// Perception weight for a team of `agents` agents (see file comment): scaled
/// with the covariance level the team reaches, so that w tr P ≈ 4 per node.
inline double perception_weight(int agents) { return agents == 1 ? 5e3 : 5e4; }
/// Weight on the rotor-force rates u [s²/N²] (see file comment).
inline constexpr double kInputWeight = 1e-3;
/// z position weight [1/m²] of the examples (see file comment).
inline constexpr double kHeightWeight = 30;
/// Height reference of the thesis's experiments [m].
inline constexpr double kHeight = 2.0;
/// noise_scale q of the target models (filter and embedded): Q_c = q I [m²/s].
inline constexpr double kTargetNoise = 1e-3;
/// Half angle of the examples' cameras [rad].
inline constexpr double kFovHalfAngle = 60 * std::numbers::pi / 180;

/// NMPC settings of the examples: thesis horizon (T = 1 s, N = 20, period 50 ms),
/// RTI, trace-of-P perception with perception_weight(agents).
inline cotrack::NmpcSettings nmpc_settings(int agents) {
  cotrack::NmpcSettings s;
  s.perception = cotrack::PerceptionObjective::TraceP;
  s.perception_weight = perception_weight(agents);
  return s;
}

/// Table 6.1 weights with the z position weight raised to kHeightWeight and
/// the input weight kInputWeight.
inline cotrack::ReferenceWeights reference_weights() {
  cotrack::ReferenceWeights w;
  w.position.z() = kHeightWeight;
  w.input = kInputWeight;
  return w;
}

/// The examples' camera: the default variances growing with distance as
/// s(d) = (1 + k d²)/(1 + k), 60° half angle. k = 10 (the default) is ≈ d², a
/// pinhole camera's law; it also reproduces table 6.2's centre vs corner ratio
/// (tr R 2.81e-3 vs 5.36e-3 m² here, 2.80e-3 vs 5.62e-3 there).
inline cotrack::Camera pinhole_camera(double growth = 10) {
  cotrack::Camera c;
  c.variance_growth = growth;
  c.fov_half_angle = kFovHalfAngle;
  return c;
}

/// An experiment with the examples' settings: team, plant and seed from the
/// options, NMPC settings, target noise, a static target at the origin.
inline Experiment base_experiment(TeamKind team, const Options& opt) {
  Experiment e;
  e.team = team;
  e.plant = opt.plant;
  e.nmpc = nmpc_settings(team_size(team));
  e.nmpc_target_noise = kTargetNoise;
  e.filter_noise = kTargetNoise;
  e.scenario.seed = opt.seed;
  e.scenario.target = cotrack::sim::TargetTrajectory::fixed(cotrack::Vec3<double>::Zero());
  return e;
}

/// An agent hovering at `start` with the thesis's freed horizontal references,
/// height reference kHeight and the examples' weights.
inline cotrack::sim::AgentSetup free_agent(const cotrack::Vec3<double>& start) {
  cotrack::sim::AgentSetup a;
  a.initial_position = start;
  a.reference_policy = cotrack::sim::ReferencePolicy::HoldCurrentHorizontal;
  a.reference_position = cotrack::Vec3<double>(0, 0, kHeight);
  a.weights = reference_weights();
  return a;
}

}  // namespace cotrack_examples
