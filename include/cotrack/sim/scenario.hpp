#pragma once
// What a closed-loop simulation (sim/closed_loop.hpp) runs: the agents' start
// poses, references and weights, the target's true motion, the disturbances,
// the sensing set-up and the seeds. Plain data, no templates, so a program can
// build a Scenario without instantiating any controller.

#include <cstdint>
#include <vector>

#include "cotrack/math/quaternion.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/ocp/costs.hpp"
#include "cotrack/sim/camera_simulator.hpp"
#include "cotrack/sim/disturbance.hpp"
#include "cotrack/sim/target_trajectory.hpp"
#include "cotrack/sim/team_plant.hpp"

namespace cotrack::sim {

/// How an agent's position reference is set before every control step.
enum class ReferencePolicy {
  Fixed,                  ///< reference_position as given, every step
  HoldCurrentHorizontal,  ///< x, y = the agent's current position, z = reference_position.z: the
                          ///< thesis's "freed" horizontal references (section 6.2.1), a low pass
                          ///< that leaves the horizontal placement to the perception term
};

/// Name of a ReferencePolicy for logs.
inline const char* to_string(ReferencePolicy p) {
  switch (p) {
    case ReferencePolicy::Fixed: return "fixed";
    case ReferencePolicy::HoldCurrentHorizontal: return "hold_current_horizontal";
  }
  return "unknown";
}

/// One agent's part of a scenario.
struct AgentSetup {
  Vec3<double> initial_position{0, 0, 2};                  ///< [m]; the agent starts at rest, hover forces
  Vec4<double> initial_attitude = quat_identity<double>();  ///< body to world
  ReferencePolicy reference_policy = ReferencePolicy::HoldCurrentHorizontal;
  Vec3<double> reference_position{0, 0, 2};                 ///< [m] (only z with HoldCurrentHorizontal)
  Vec4<double> reference_attitude = quat_identity<double>();
  ReferenceWeights weights{};                               ///< NMPC reference weights of this agent
  CameraImperfections camera{};                             ///< dropout and latency of its camera
};

/// A complete closed-loop experiment, validated by ClosedLoop's constructor.
struct Scenario {
  double duration = 10.0;          ///< simulated time [s]
  std::vector<AgentSetup> agents;  ///< one per team agent, in team order
  TargetTrajectory target{};       ///< the target's true motion
  DisturbanceSchedule disturbances{};
  /// Before this time [s] the NMPC runs without its perception term (the thesis
  /// lets the agents settle in hover first); from then on with NmpcSettings' objective.
  double perception_start = 0.0;
  /// Camera images per control period (camera rate = this / control period), ≥ 1.
  int camera_samples_per_period = 1;
  /// Give the NMPC cameras with R / f (information_rate_camera), f the camera
  /// rate, so that its embedded filter predicts the covariance the real filter
  /// reaches. false: the NMPC uses the cameras as they are (a 1 Hz camera).
  bool match_information_rate = true;
  double filter_initial_sigma = 0.1;  ///< std of the filter's initial position error [m] (derivatives: 1 per s^k)
  double position_noise = 0.0;        ///< std of the fed-back position measurement [m]
  double velocity_noise = 0.0;        ///< std of the fed-back velocity measurement [m/s]
  std::uint64_t seed = 1;             ///< seeds every random stream (cameras, filter start, state noise)
  /// Rotors saturate: the plant applies the rate that reaches the NMPC's command
  /// clipped to [γ_min, γ_max] (and to the rate bounds). false: u_0 as commanded.
  bool saturate_rotor_forces = true;
  PlantSettings plant{};              ///< integrator settings of the simulated team
};

}  // namespace cotrack::sim
