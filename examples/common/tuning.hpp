#pragma once
// The examples' shared NMPC tuning, target noise and camera, with the reasons
// (every number below was measured with these examples).
//
// Scales. The IKF fuses one image per control period (20 Hz) and the NMPC gets
// rate-matched cameras (Scenario::match_information_rate), so its embedded
// Kalman-Bucy filter predicts what the IKF reaches. Target models Q_c = q I
// with q = 1e-3 m²/s (kTargetNoise, a nearly still target): one quadrotor 2 m
// above the target reaches tr P ≈ 7.8e-4 m², IKF and embedded filter agree to
// 3 %; two reach ≈ 5.6e-5 (dual example) to 1.7e-4 m² (pinhole camera), the
// embedded filter ~20 % above the IKF (q dt is then not small against the
// lateral variance, where a discrete filter beats its continuous model). With
// q = 1e-4 they agreed better, but the single quadrotor then circled the target
// at ~1 m instead of settling above it: a moving camera triangulates, and with
// a long filter memory that beats the closer static view.
//
// Perception weight (perception_weight): 5e3 for one agent, 5e4 for two, i.e.
// scaled with the covariance the team reaches so that w tr P is about 4 per
// node either way. One quadrotor: 1.6e4 still settled above a static target
// but lost the moving one of track_moving (rates at 14 N/s std), 3e4 did not
// settle above the static target (0.47 m off after 30 s). Two quadrotors: 1.6e4
// recovered from the disturbances but slowly (ray dot 0.12-0.15 after 15 s),
// 5e4 (and 1e5) return to the model optimum (0.107) within ~5 s.
//
// z position weight 30 (table 6.1: 0.1). With variances that grow with
// distance "closer is better" pulls the agents down (the balance is
// z ≈ z_ref - w ∂trP/∂z / (2 w_z)); 30 holds one quadrotor at 1.97 m. x, y
// weights stay at table 6.1's 0.01: with the references reset to the current
// position every step they act as damping only.
//
// Input weight 1e-3 s²/N² (cotrack's default 1e-6, not in table 6.1): without
// it the single quadrotor's rotor-force rates followed the estimate's noise
// (10 N/s std while hovering over a static target); with it 1.2 N/s.
//
// Camera: one for every chapter-6 program (issue 21 item 2), a marker camera
// (Camera's image-angle terms, docs/marker_camera.md "The examples' camera").
// Measured with the programs' --check runs (seed 1):
//   f_xy = 2.75e-5 m², f_z = 300 f_xy at 1 m: a marker's depth error is far
//     larger than its lateral error, and the depth-to-lateral ratio sets the
//     one-versus-two ratio (100 gave 4.5, 300 gives 12.1; 1000 gives more, but
//     the single quadrotor then no longer settled above the target: 0.9 m and
//     3.4 m off after 20 s with offcentre_depth 20 and 200; a camera that gains
//     so much from crossing rays rewards an agent that moves to triangulate).
//     Without the field-of-view rows below, track_moving --agents 1 lost the
//     target after the dash at 49 s and did not regain it (visible fraction
//     0.87; the same with 150 and 200, with oblique_lateral 500 and with
//     perception weight 1e4; with 500-2500 and the filter noise 0.05-2, one
//     loss of 1.05-1.65 s, visible 0.971-0.980). With 100 it kept the target, but
//     the ratio is then about 7 (steady-state model).
//   variance_growth 0.02: the variances barely grow with distance, so the best
//     pair is near orthogonal (growth 10 pulled it in to ray dot 0.47); the
//     slightest growth makes the symmetric placement the unique optimum (with
//     0 every pair with r_0 r_1 = h² is equally good and the pair slid along
//     that family until one agent lost the target).
//   offcentre_depth 100 (depth × 1.1 at 15° off the image centre, × 9.6 at
//     45°; order 2): what pulls one quadrotor over the target (every start
//     within 0.2 m by 5.1 s; with 20 and f_z = 100 f_xy, 16.7 s). One
//     camera's tr P is set by its depth variance, a pair's by the lateral
//     ones, so it barely moves the pair's optimum; offcentre_lateral stays 0 for that reason (table 6.2's
//     fit, 127, pulls the pair to ray dot 0.77). The planner takes the image
//     angles of the levelled body (model/camera.hpp): with the tilted body's,
//     the NMPC tilted the camera towards the target, which accelerates the
//     body away from it: with four cameras tried the runs ended 4.0-6.9 m
//     off after 20 s.
//   oblique_lateral 2000, oblique_depth 11 (lateral × 173, depth × 1.9 for a tag
//     seen 45° obliquely; lateral × 1.46 at a 10° tilt): table 6.2's static d,
//     tilted onto the target, far worse than c (d/c 22, the thesis 31.7).
//   60° half angle instead of 50°. A quadrotor's camera is body-fixed: to move
//     towards the target it must tilt the camera away from it. Near the edge of
//     the field of view, where the smooth visibility is steep, the NMPC then
//     prefers tilting the camera towards the target, which accelerates the
//     agent away from it. With 50° the pair's optimum lies 40° off axis and
//     after the disturbances of optimal_config_dual one agent lost the target;
//     with 60° the optimum lies ~18° inside the cone.
//
// Out-of-view tail ε = 0.5 (Camera::out_of_view_tail, library default 0.05;
// docs/target_recovery.md). It gives the planner a gradient towards a lost
// target, on the level camera's axis, and near the edge of the view it pulls
// the body over the target instead of letting it tilt the camera towards it
// and accelerate away. track_moving, full length: with 0.05 one quadrotor lost
// the target after the dash and never regained it (seed 1), with 0.2 one
// quadrotor kept it but one of two did not, with 0.35 two kept it with seed 1
// but not seed 2; with 0.5 neither team lost it (seeds 1-3 for two, 1-2 for one).
//
// Hard field-of-view rows (examples_fov_rows(), NmpcSettings::fov_constraints,
// off in the library; docs/user-guide.md), θ = 45° with 1° of back-off, on the
// optical and the level axis, in every chapter-6 example (base_experiment;
// heterogeneous plans without them, the level rows would hold its hexarotor's
// tilted camera level). The level row makes the lone quadrotor follow the
// target's dash instead of tilting its camera towards it and falling behind:
// track_moving --agents 1 kept the target throughout (visible 0.869 without).
// They cost the step about 22 % (the rows are condensed like the distance
// rows); they are relaxed, and reported, when the rate bounds cannot meet them.
//
// Lost-target pull w = 3 /m², δ = 1 m (NmpcSettings::lost_target_pull, off in
// the library; docs/target_recovery.md). It pulls an agent whose level camera
// would not see the predicted target back over it, with a gradient of at most
// about w δ per node whatever tr P is. track_random --seeds 12: with w = 1,
// 5 losses of one quadrotor and 1 of two were never regained; with 3 and 10
// none, every loss regained within 1.7 s. track_moving is unchanged by it (no
// loss there, rms within 0.1 %).

#include <cotrack/model/camera.hpp>
#include <cotrack/ocp/costs.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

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
/// ε of the examples' cameras' planning visibility tail (see file comment).
inline constexpr double kOutOfViewTail = 0.5;

/// w [1/m²] of the examples' lost-target pull (see file comment).
inline constexpr double kLostTargetPullWeight = 3.0;
/// δ [m] of the examples' lost-target pull (see file comment).
inline constexpr double kLostTargetPullScale = 1.0;

/// θ [deg] of the examples' hard field-of-view rows (see file comment).
inline constexpr double kFovRowsHalfAngleDeg = 45;
/// Back-off [deg] of the examples' hard field-of-view rows (see file comment).
inline constexpr double kFovRowsBackOffDeg = 1;

/// NMPC settings of the examples: thesis horizon (T = 1 s, N = 20, period 50 ms),
/// RTI, trace-of-P perception with perception_weight(agents), the lost-target pull.
inline cotrack::NmpcSettings nmpc_settings(int agents) {
  cotrack::NmpcSettings s;
  s.perception = cotrack::PerceptionObjective::TraceP;
  s.perception_weight = perception_weight(agents);
  s.lost_target_pull.weight = kLostTargetPullWeight;
  s.lost_target_pull.scale = kLostTargetPullScale;
  return s;
}

/// The chapter-6 examples' hard field-of-view rows (see file comment): both
/// axes, kFovRowsHalfAngleDeg with kFovRowsBackOffDeg of back-off, every agent.
inline cotrack::FovConstraintSettings examples_fov_rows() {
  cotrack::FovConstraintSettings f;
  f.enabled = true;
  f.half_angle = kFovRowsHalfAngleDeg * std::numbers::pi / 180;
  f.back_off = kFovRowsBackOffDeg * std::numbers::pi / 180;
  return f;
}

/// Table 6.1 weights with the z position weight raised to kHeightWeight and
/// the input weight kInputWeight.
inline cotrack::ReferenceWeights reference_weights() {
  cotrack::ReferenceWeights w;
  w.position.z() = kHeightWeight;
  w.input = kInputWeight;
  return w;
}

/// Depth-to-lateral variance ratio f_z / f_xy of the examples' camera (see file comment).
inline constexpr double kDepthToLateral = 300;

/// The camera of every chapter-6 example (see file comment): lateral variance 2.75e-5 m²
/// and depth variance 8.25e-3 m² at 1 m, growing slowly with distance, the
/// depth worse off the image centre, both worse for a tag seen obliquely; 60°
/// half angle, out-of-view tail kOutOfViewTail.
inline cotrack::Camera examples_camera() {
  cotrack::Camera c;
  c.f_xy = 2.75e-5;
  c.f_z = kDepthToLateral * c.f_xy;
  c.variance_growth = 0.02;
  c.offcentre_depth = 100;
  c.oblique_lateral = 2000;
  c.oblique_depth = 11;
  c.fov_half_angle = kFovHalfAngle;
  c.out_of_view_tail = kOutOfViewTail;
  return c;
}

/// The distance-law camera: the default variances growing with distance as
/// s(d) = (1 + k d²)/(1 + k), 60° half angle, out-of-view tail kOutOfViewTail;
/// k = 10 is ≈ d², a pinhole camera's law. The chapter-6 examples use
/// examples_camera(); the campaign, heterogeneous and the recovery and
/// field-of-view tests were tuned with this one.
inline cotrack::Camera pinhole_camera(double growth = 10) {
  cotrack::Camera c;
  c.variance_growth = growth;
  c.fov_half_angle = kFovHalfAngle;
  c.out_of_view_tail = kOutOfViewTail;
  return c;
}

/// An experiment with the examples' settings: team, plant and seed from the
/// options, NMPC settings, target noise, a static target at the origin.
inline Experiment base_experiment(TeamKind team, const Options& opt) {
  Experiment e;
  e.team = team;
  e.plant = opt.plant;
  e.nmpc = nmpc_settings(team_size(team));
  e.nmpc.fov_constraints = examples_fov_rows();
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
