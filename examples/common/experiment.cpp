// The examples' facade, the part that needs no team.
#include "experiment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace cotrack_examples {

int team_size(TeamKind kind) {
  switch (kind) {
    case TeamKind::Quadrotor: return 1;
    case TeamKind::TwoQuadrotors: return 2;
    case TeamKind::QuadHex: return 2;
    case TeamKind::Hexarotor: return 1;
  }
  return 0;
}

ViewerColumns::ViewerColumns(std::vector<std::string>& columns, const Experiment& e) {
  const int agents = team_size(e.team);
  for (int k = 0; k < agents; ++k)
    fov_deg_.push_back(e.cameras.empty() ? std::numeric_limits<double>::quiet_NaN()
                                         : e.cameras[static_cast<std::size_t>(k)].fov_half_angle * 180 / std::numbers::pi);
  auto want = [&](const std::string& name, Quantity q, int agent, int index) {
    if (std::find(columns.begin(), columns.end(), name) != columns.end()) return;
    columns.push_back(name);
    cells_.push_back({q, agent, index});
  };
  const char* xyz[] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) want(std::string("target_") + xyz[i], Quantity::Target, 0, i);
  for (int i = 0; i < 3; ++i) want(std::string("est_") + xyz[i], Quantity::Estimate, 0, i);
  const char* p[] = {"xx", "xy", "xz", "yy", "yz", "zz"};
  for (int i = 0; i < 6; ++i) want(std::string("est_P_") + p[i], Quantity::Covariance, 0, i);
  want("trP", Quantity::TraceP, 0, 0);
  want("status", Quantity::Status, 0, 0);
  const char* q[] = {"qw", "qx", "qy", "qz"};
  for (int k = 0; k < agents; ++k) {
    const std::string a = "a" + std::to_string(k) + "_";
    for (int i = 0; i < 3; ++i) want(a + xyz[i], Quantity::Position, k, i);
    for (int i = 0; i < 4; ++i) want(a + q[i], Quantity::Attitude, k, i);
    want(a + "in_view", Quantity::InView, k, 0);
    want(a + "measured", Quantity::Measured, k, 0);
    for (int i = 0; i < 3; ++i) want(a + "meas_" + xyz[i], Quantity::Measurement, k, i);
    want(a + "fov_deg", Quantity::Fov, k, 0);
  }
}

void ViewerColumns::add(cotrack::sim::CsvWriter& csv, const cotrack::sim::StepRecord& r) const {
  // Upper triangle of P in the order of the est_P_ names.
  static constexpr int row[] = {0, 0, 0, 1, 1, 2}, col[] = {0, 1, 2, 1, 2, 2};
  for (const Cell& c : cells_) {
    const auto& a = r.agent[static_cast<std::size_t>(c.agent)];
    switch (c.quantity) {
      case Quantity::Target: csv.add(r.target_position(c.index)); break;
      case Quantity::Estimate: csv.add(r.estimate_position(c.index)); break;
      case Quantity::Covariance: csv.add(r.estimate_covariance(row[c.index], col[c.index])); break;
      case Quantity::TraceP: csv.add(r.trace_P); break;
      case Quantity::Status: csv.add(double(static_cast<int>(r.nmpc.status))); break;
      case Quantity::Position: csv.add(a.position(c.index)); break;
      case Quantity::Attitude: csv.add(a.attitude(c.index)); break;
      case Quantity::InView: csv.add(a.in_view ? 1.0 : 0.0); break;
      case Quantity::Measured: csv.add(a.measurements > 0 ? 1.0 : 0.0); break;
      case Quantity::Measurement: csv.add(a.measurement(c.index)); break;
      case Quantity::Fov: csv.add(fov_deg_[static_cast<std::size_t>(c.agent)]); break;
    }
  }
}

}  // namespace cotrack_examples
