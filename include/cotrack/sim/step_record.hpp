#pragma once
// What ClosedLoop (sim/closed_loop.hpp) reports for one control period: the
// agents' true states, what their cameras delivered, the filter's estimate, the
// NMPC's result and any bound violations. Fixed capacity (kMaxRecordedAgents
// agents of up to kMaxRecordedRotors rotors), no templates, no heap, so loggers
// and metrics need not know the team type.

#include <array>
#include <limits>

#include "cotrack/estimate/intermittent_kf.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/sim/team_plant.hpp"
#include "cotrack/nmpc/tracking_nmpc.hpp"

namespace cotrack::sim {

inline constexpr int kMaxRecordedAgents = 8;
inline constexpr int kMaxRecordedRotors = 12;

/// Per-rotor numbers of one agent (its first n_rotors entries are used).
using RotorVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRecordedRotors, 1>;

/// One agent during one control period [t, t + τ).
struct AgentRecord {
  Vec3<double> position = Vec3<double>::Zero();          ///< p at t [m], world
  Vec4<double> attitude = Vec4<double>(1, 0, 0, 0);      ///< q at t, body to world
  Vec3<double> velocity = Vec3<double>::Zero();          ///< v at t [m/s], world
  Vec3<double> angular_velocity = Vec3<double>::Zero();  ///< ω at t [rad/s], body
  RotorVector forces;      ///< γ at t [N]
  RotorVector rates;       ///< u = γ̇ applied over the period [N/s] (after saturation, see ClosedLoop)
  RotorVector force_min, force_max, rate_min, rate_max;  ///< the agent's bounds
  Vec3<double> reference_position = Vec3<double>::Zero();  ///< position reference used at t [m]
  bool in_view = false;    ///< target inside the hard FOV cone at t
  double visibility = 0;   ///< the NMPC's smooth visibility v at t
  Vec3<double> ray = Vec3<double>::Zero();  ///< unit vector camera centre → true target at t
  int measurements = 0;    ///< measurements of this agent fused during the period
  /// Last fused measurement z [m] and tr R [m²] (NaN when none this period).
  Vec3<double> measurement = Vec3<double>::Constant(std::numeric_limits<double>::quiet_NaN());
  double trace_R = std::numeric_limits<double>::quiet_NaN();
  /// How far γ + τ u_0, u_0 the plan's first input before the NMPC clips its
  /// commands, left [γ_min, γ_max], max over rotors [N] (the fallbacks' input
  /// when the NMPC holds hover). The clipped commands are always within bounds.
  double force_violation = 0;
  /// How far that u_0 left [u_min, u_max], max over rotors [N/s].
  double rate_violation = 0;
};

/// One control period [t, t + τ) of a closed-loop run.
struct StepRecord {
  double time = 0;   ///< t [s]
  int agents = 0;    ///< entries of `agent` in use
  std::array<AgentRecord, kMaxRecordedAgents> agent{};
  Vec3<double> target_position = Vec3<double>::Zero();    ///< truth at t [m]
  Vec3<double> target_velocity = Vec3<double>::Zero();    ///< truth at t [m/s]
  Vec3<double> estimate_position = Vec3<double>::Zero();  ///< filter at t, after fusing [m]
  Vec3<double> estimate_velocity = Vec3<double>::Zero();  ///< filter's velocity (0 for constant position) [m/s]
  Mat3<double> estimate_covariance = Mat3<double>::Zero();  ///< filter's position covariance [m²]
  double trace_P = 0;          ///< its trace: the thesis's tr P of the IKF [m²]
  double planned_trace_P = 0;  ///< tr of the NMPC's embedded covariance one interval ahead (node 1), position block [m²]
  double planned_trace_P_end = 0;  ///< the same at the end of the horizon (node N) [m²]
  bool perception_on = false;  ///< the NMPC's perception term was active
  int disturbances = 0;        ///< disturbances applied at t
  int measurements = 0;        ///< measurements fused during the period, all agents
  NmpcResult nmpc{};           ///< the control step's result (status, cost split, timings)
  PlantStatus plant = PlantStatus::Ok;
  KfStatus filter = KfStatus::kOk;  ///< first filter status that was not ok during the period

  /// Computation time of the control step, preparation + feedback [µs].
  double step_us() const { return nmpc.prepare_us + nmpc.feedback_us; }
  /// Number of agents seeing the target at t (hard FOV).
  int agents_in_view() const {
    int n = 0;
    for (int i = 0; i < agents; ++i) n += agent[static_cast<std::size_t>(i)].in_view ? 1 : 0;
    return n;
  }
};

}  // namespace cotrack::sim
