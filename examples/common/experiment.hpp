#pragma once
// The examples' one entry point into the closed loop: a plain description of an
// experiment (which team, cameras, scenario, NMPC settings, filter and plant)
// and run(), which simulates it and calls an observer every control period.
//
// Why a facade: each team's NMPC and closed loop are large instantiations
// (README, Build time). The NMPCs are compiled once each in instances/, the
// closed loops of each team once in experiment_<team>.cpp (a library per team,
// cotrack_example_team_<team>), and a program names the teams it flies, so it
// builds and links only those.

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include <cotrack/model/camera.hpp>
#include <cotrack/sim/csv_writer.hpp>
#include <cotrack/sim/scenario.hpp>
#include <cotrack/sim/step_record.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

namespace cotrack_examples {

/// The teams the examples fly (presets from model/presets.hpp).
enum class TeamKind {
  Quadrotor,       ///< one thesis quadrotor (table 5.2)
  TwoQuadrotors,   ///< two identical thesis quadrotors
  QuadHex,         ///< a thesis quadrotor (agent 0) and a tilted hexarotor (agent 1)
  Hexarotor        ///< one tilted hexarotor
};

/// Number of agents of a team kind.
int team_size(TeamKind kind);

/// The intermittent Kalman filter's target model.
enum class FilterModel { ConstantPosition, ConstantVelocity };

/// The plant integrator (CVODE needs SUNDIALS; without it Rk4 is used and run() says so).
enum class PlantKind { Cvode, Rk4 };

/// Everything that defines one closed-loop run.
struct Experiment {
  TeamKind team = TeamKind::Quadrotor;
  /// One camera per agent (the real cameras; the NMPC gets rate-matched copies,
  /// see Scenario::match_information_rate). Empty: default cameras.
  std::vector<cotrack::Camera> cameras;
  cotrack::sim::Scenario scenario;
  cotrack::NmpcSettings nmpc;
  /// noise_scale q of the NMPC's embedded constant-position model (Q_c = q I [m²/s]).
  double nmpc_target_noise = 1e-3;
  FilterModel filter = FilterModel::ConstantPosition;
  /// noise_scale of the filter's model (Q_c = q blockdiag(I, 10 I, ...)).
  double filter_noise = 1e-3;
  PlantKind plant = PlantKind::Cvode;
};

/// Called after every control period.
using Observer = std::function<void(const cotrack::sim::StepRecord&)>;

/// The columns the 3D replay page reads (viewer/, docs/viewer.md), for a CSV
/// with one row per control period. An example builds its own column list,
/// then lets this append the viewer columns that list lacks (its own names and
/// their order stay as they are) and, per row, add() the cells of those:
///
///   std::vector<std::string> cols = {"t", ...};
///   const ViewerColumns viewer(cols, e);
///   csv.open(path, cols);
///   run<...>(e, [&](const StepRecord& r) { csv.add(r.time)...; viewer.add(csv, r); csv.end_row(); });
class ViewerColumns {
 public:
  /// Appends to `columns` the viewer columns it lacks for the team of `e`:
  /// target_x..z, est_x..z, est_P_xx, est_P_xy, est_P_xz, est_P_yy, est_P_yz,
  /// est_P_zz, trP, status, and per agent k a<k>_x..z, a<k>_qw..qz,
  /// a<k>_in_view, a<k>_measured, a<k>_meas_x..z, a<k>_fov_deg.
  ViewerColumns(std::vector<std::string>& columns, const Experiment& e);
  /// Appends the cells of the columns the constructor added, for record `r`.
  void add(cotrack::sim::CsvWriter& csv, const cotrack::sim::StepRecord& r) const;
  /// Number of columns the constructor appended.
  int size() const { return static_cast<int>(cells_.size()); }

 private:
  enum class Quantity { Target, Estimate, Covariance, TraceP, Status, Position, Attitude, InView, Measured, Measurement, Fov };
  struct Cell {
    Quantity quantity;
    int agent;  ///< agent index (per-agent quantities)
    int index;  ///< component (vectors, quaternion w x y z, covariance xx xy xz yy yz zz)
  };
  std::vector<Cell> cells_;
  std::vector<double> fov_deg_;  ///< camera half angle per agent [deg] (NaN: the team's default cameras)
};

namespace detail {
/// Simulates `e` with the team of kind K (defined in experiment_<team>.cpp).
template <TeamKind K>
const char* run_kind(const Experiment& e, const Observer& observer);
template <>
const char* run_kind<TeamKind::Quadrotor>(const Experiment& e, const Observer& observer);
template <>
const char* run_kind<TeamKind::TwoQuadrotors>(const Experiment& e, const Observer& observer);
template <>
const char* run_kind<TeamKind::QuadHex>(const Experiment& e, const Observer& observer);
template <>
const char* run_kind<TeamKind::Hexarotor>(const Experiment& e, const Observer& observer);
}  // namespace detail

/// Simulates `e` to the end of its scenario with its team, which must be one of
/// Kinds: the teams this program links (examples/CMakeLists.txt). Returns the
/// plant integrator's name ("cvode" or "rk4"). Throws std::invalid_argument for
/// an invalid set-up or a team the program was not built for.
template <TeamKind... Kinds>
const char* run(const Experiment& e, const Observer& observer) {
  const char* plant = nullptr;
  ((e.team == Kinds && (plant = detail::run_kind<Kinds>(e, observer)) != nullptr) || ...);
  if (plant == nullptr) throw std::invalid_argument("cotrack_examples::run: this program is not built for that team");
  return plant;
}

}  // namespace cotrack_examples
