#pragma once
// One randomised closed-loop mission of the campaign: what is drawn for it
// (MissionSpec, plain data built by draw_mission in mission_draw.cpp) and what
// it reports (MissionResult, trivially copyable so that a forked child can hand
// it to the parent through a pipe). fly_mission runs one; each team's loop is
// compiled in its own mission_<team>.cpp against the NMPC from instances/.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <cotrack/math/types.hpp>
#include <cotrack/ocp/costs.hpp>
#include <cotrack/sim/target_trajectory.hpp>

namespace cotrack_campaign {

/// The campaign's team menu: the teams whose NMPC instances/ compiles anyway.
enum class TeamChoice { OneQuadrotor, TwoQuadrotors, FourQuadrotors, QuadHex };
inline constexpr int kTeamChoices = 4;

/// Name of a TeamChoice for the CSV.
inline const char* to_string(TeamChoice t) {
  switch (t) {
    case TeamChoice::OneQuadrotor: return "quad";
    case TeamChoice::TwoQuadrotors: return "quad2";
    case TeamChoice::FourQuadrotors: return "quad4";
    case TeamChoice::QuadHex: return "quad_hex";
  }
  return "unknown";
}

/// Agents of a TeamChoice.
inline int team_size(TeamChoice t) {
  switch (t) {
    case TeamChoice::OneQuadrotor: return 1;
    case TeamChoice::TwoQuadrotors: return 2;
    case TeamChoice::FourQuadrotors: return 4;
    case TeamChoice::QuadHex: return 2;
  }
  return 0;
}

/// Bad input fed to TrackingNmpc::step at one control step.
enum class Injection { NanState, IndefiniteCovariance, NanTarget };
inline constexpr int kInjectionKinds = 3;

/// One agent's draw: start, reference and how the plant differs from the NMPC's model.
struct AgentDraw {
  cotrack::Vec3<double> start = cotrack::Vec3<double>::Zero();  ///< [m], hovering level at rest
  double height_reference = 2.0;      ///< z reference [m]; x, y follow the agent (the thesis's freed references)
  double mass_scale = 1.0;            ///< plant mass / model mass
  cotrack::Vec3<double> inertia_scale = cotrack::Vec3<double>::Ones();  ///< plant / model, per principal axis
  std::array<double, 6> thrust_scale{1, 1, 1, 1, 1, 1};  ///< per rotor: force the plant's rotor gives per commanded N
  double drag_scale = 1.0;            ///< plant / model reaction torque per unit force (c_τ / c_f)
  double rotor_time_constant = 0.0;   ///< first-order lag of the plant's rotor forces [s] (the model has none)
  double latency = 0.0;               ///< camera latency [s]
  double dropout = 0.0;               ///< camera dropout probability
};

/// Faults the campaign's own test plants to see each zero-tolerance check fire.
enum class TestFault {
  None,
  Throw,             ///< the mission throws
  Abort,             ///< the mission calls std::abort
  Segfault,          ///< the mission raises SIGSEGV
  NonfiniteCommand,  ///< the checked copy of the rate command gets a NaN
  BoundViolation,    ///< the checked copy of the force command exceeds γ_max by 1 N
  DistanceViolation,  ///< the distance check sees an extra obstacle where agent 0 starts
  UnansweredInput     ///< a bad state is counted at step 5 but fed intact: the NMPC answers Ok
};

/// Everything random about one mission.
struct MissionSpec {
  int index = 0;
  std::uint64_t seed = 1;
  TeamChoice team = TeamChoice::OneQuadrotor;
  double duration = 20.0;         ///< simulated time [s]
  double perception_start = 1.0;  ///< the NMPC runs without its perception term before this [s]
  bool static_target = false;
  double max_target_speed = 0.0;  ///< fastest segment of the target's walk [m/s]
  cotrack::sim::TargetTrajectory target{};
  std::vector<AgentDraw> agents;
  cotrack::Vec3<double> wind = cotrack::Vec3<double>::Zero();  ///< constant force on every agent [N], world
  double position_noise = 0.0;     ///< std of the fed-back position [m]
  double velocity_noise = 0.0;     ///< std of the fed-back velocity [m/s]
  double attitude_noise = 0.0;     ///< std of the fed-back attitude, per axis [rad]
  double outlier_probability = 0;  ///< chance that a delivered measurement is off by 0.5-2 m
  std::vector<cotrack::SphereObstacle> obstacles;  ///< known to the NMPC (hard distance rows on)
  /// DistanceConstraintSettings::back_off of the NMPC [m]: the rows plan this far
  /// beyond d_min and the obstacle margin, while violations are counted against
  /// d_min itself. Mass, wind, rotor lag and the flight between nodes took the
  /// true distance up to 3.6 cm below what the rows held (100 missions, no back-off).
  double distance_back_off = 0.1;
  /// DistanceConstraintSettings::closing_back_off of the NMPC [s²/m]: fast
  /// approaches, braked as the model can and the drawn plant cannot, ended up to
  /// 22 cm inside with the back-off alone (33 of 10,000 missions; none of them
  /// with 0.04, 4 with 0.02; docs/campaign.md).
  double distance_closing_back_off = 0.04;
  /// Offset-free MPC: a DisturbanceObserver with this time constant [s] estimates
  /// each agent's wind and model error, and the NMPC plans with it
  /// (TrackingNmpc::set_disturbance). 0: no observer.
  double observer_time_constant = 1.0;
  std::vector<std::pair<int, Injection>> injections;  ///< (control step, bad input)
  /// Test only (campaign --fault): corrupts what the checks see, to show they catch it.
  TestFault fault = TestFault::None;
  /// Not empty: the QPs of the first kMaxQpDumps capped and of the first
  /// kMaxQpDumps failed steps are written there (solve/qp_io.hpp's format) as m<index>_k<step>_<status>.qp.
  std::string dump_qp_dir;
};

/// QPs dumped per mission and kind (capped, failed) at most (MissionSpec::dump_qp_dir).
inline constexpr int kMaxQpDumps = 4;

/// Kinds of crash a mission can end in (none: it completed).
enum class CrashKind { None, Exception, Signal, Exit, NoResult };

/// Name of a CrashKind for the CSV.
inline const char* to_string(CrashKind c) {
  switch (c) {
    case CrashKind::None: return "none";
    case CrashKind::Exception: return "exception";
    case CrashKind::Signal: return "signal";
    case CrashKind::Exit: return "exit";
    case CrashKind::NoResult: return "no_result";
  }
  return "unknown";
}

inline constexpr int kStatusKinds = 8;     ///< NmpcStatus values (nmpc/status.hpp)
inline constexpr int kMaxLossesRecorded = 32;

/// What one mission measured (trivially copyable: it crosses a pipe).
struct MissionResult {
  int index = 0;
  std::uint64_t seed = 0;
  TeamChoice team = TeamChoice::OneQuadrotor;
  CrashKind crash = CrashKind::None;
  int crash_code = 0;             ///< signal number or exit status
  char crash_what[96] = {};       ///< exception message, truncated
  int steps = 0;                  ///< control steps flown
  int nonfinite_commands = 0;     ///< steps whose rate or force command had a non-finite entry
  int bound_violations = 0;       ///< steps whose applied command left a rate or force bound
  double max_plan_force_violation = 0;  ///< how far the plan's γ + τ u_0 left [γ_min, γ_max] (before the clip) [N]
  double max_plan_rate_violation = 0;   ///< how far the plan's u_0 left the rate bounds [N/s]
  double d_min_agents = 0;        ///< required agent-agent distance [m]
  double min_agent_distance = 1e9;       ///< smallest true agent-agent distance [m] (1e9: one agent)
  double min_obstacle_clearance = 1e9;   ///< smallest true distance minus (radius + margin) [m] (1e9: none)
  int distance_violation_steps = 0;      ///< steps with a true distance below its d_min
  double max_distance_violation = 0;     ///< deepest such violation [m]
  double max_plan_distance_slack = 0;    ///< largest slack the NMPC's QP accepted on its distance rows [m]
  int distance_relaxed_steps = 0;        ///< steps whose distance rows were relaxed to what the rate bounds give
  int distance_dropped_steps = 0;        ///< steps whose QP was solved again without the distance rows
  int plan_resets = 0;                   ///< steps solved again from a fresh plan (NmpcResult::plan_reset)
  int lost_events = 0;            ///< the target left every camera's field of view after being seen
  int regained_within_3s = 0;
  int censored_losses = 0;        ///< losses less than 3 s before the end, still unresolved (not counted)
  double max_regain_s = 0;        ///< longest regain time of a resolved loss [s]
  int losses_recorded = 0;
  std::array<float, kMaxLossesRecorded> regain_s{};  ///< regain times [s] (-1: not regained by the end)
  double visible_fraction = 0;    ///< share of steps after perception start with the target in some view
  double trP_p50 = 0, trP_p90 = 0, trP_max = 0;  ///< filter's tr P [m²] after perception start
  double step_us_p50 = 0, step_us_p99 = 0, step_us_max = 0;  ///< NMPC step time, thread CPU time [µs]
  std::array<int, kStatusKinds> statuses{};  ///< steps per NmpcStatus
  /// QpFailed steps by the QP's last status: Infeasible, NumericalFailure, other
  /// (of the solve without the distance rows when they were dropped).
  int qp_failed_infeasible = 0, qp_failed_numerical = 0, qp_failed_other = 0;
  int injections = 0;              ///< bad inputs fed
  int injections_unanswered = 0;   ///< bad inputs not answered by their status (InvalidState/Covariance/Target)
  int plant_failures = 0;          ///< plant integration failures
  double rms_estimate_error = 0;   ///< filter position error after perception start [m]
  // What was drawn (for finding what the failures have in common).
  double max_target_speed = 0, wind_force = 0, latency_max = 0, dropout_max = 0, mass_scale_min = 0,
         mass_scale_max = 0, rotor_time_constant_max = 0, outlier_probability = 0, position_noise = 0;
  int obstacles = 0;
  int static_target = 0;
};

/// Control period of every mission [s]: the NMPC's shooting interval T / N = 1 s / 20.
inline constexpr double kControlPeriod = 0.05;

/// p-th percentile (0..100) of v by nearest rank; 0 when empty.
template <class T>
double nearest_rank_percentile(std::vector<T> v, double p) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(
      std::clamp(std::ceil(p / 100.0 * static_cast<double>(v.size())) - 1.0, 0.0, static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return static_cast<double>(v[k]);
}

namespace detail {
/// The mission loop of each team of the menu (mission_<team>.cpp).
MissionResult fly_one_quadrotor(const MissionSpec& spec);
MissionResult fly_two_quadrotors(const MissionSpec& spec);
MissionResult fly_four_quadrotors(const MissionSpec& spec);
MissionResult fly_quad_hex(const MissionSpec& spec);
}  // namespace detail

/// Flies `spec` on its team (mission_<team>.cpp); throws std::invalid_argument
/// for an inconsistent spec.
MissionResult fly_mission(const MissionSpec& spec);

/// The random draw of mission `index` of a campaign seeded with `seed`
/// (reproducible: the same pair gives the same mission). `duration` [s].
MissionSpec draw_mission(std::uint64_t seed, int index, double duration);

/// Groups of drawn quantities that `make_nominal` resets (campaign --nominal).
enum NominalGroup : unsigned {
  kNominalScales = 1u << 0,      ///< mass, inertia, rotor thrust and drag scales to 1
  kNominalLag = 1u << 1,         ///< rotor time constant to 0
  kNominalWind = 1u << 2,        ///< wind to 0
  kNominalSensors = 1u << 3,     ///< latency, dropout, state noise and outliers to 0
  kNominalInjections = 1u << 4,  ///< no injected bad inputs
};

/// Resets the quantities of `groups` (NominalGroup bits) to nominal, leaving
/// every other draw of the mission as it was: one cause at a time can be
/// taken out of the same missions.
void make_nominal(MissionSpec& spec, unsigned groups);

}  // namespace cotrack_campaign
