// ViewerColumns (examples/common/experiment.hpp): appends only the replay
// page's columns an example's list lacks, leaves the existing names and order,
// and writes, per record, the cells the page reads back (docs/viewer.md).

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "check.hpp"
#include "common/experiment.hpp"

namespace {

using cotrack_examples::Experiment;
using cotrack_examples::TeamKind;
using cotrack_examples::ViewerColumns;

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream s(line);
  for (std::string cell; std::getline(s, cell, ',');) out.push_back(cell);
  return out;
}

void appends_only_missing_columns() {
  Experiment e;
  e.team = TeamKind::TwoQuadrotors;
  // optimal_config_dual's own columns.
  std::vector<std::string> cols = {"t"};
  for (const char* p : {"a0", "a1"})
    for (const char* c : {"_x", "_y", "_z", "_qw", "_qx", "_qy", "_qz", "_in_view"}) cols.push_back(std::string(p) + c);
  for (const char* c : {"ray_dot", "trP", "nmpc_trP", "status"}) cols.push_back(c);
  const std::vector<std::string> own = cols;
  const ViewerColumns viewer(cols, e);
  const std::vector<std::string> added(cols.begin() + static_cast<long>(own.size()), cols.end());
  const std::vector<std::string> expected = {
      "target_x", "target_y", "target_z", "est_x", "est_y", "est_z", "est_P_xx", "est_P_xy", "est_P_xz", "est_P_yy",
      "est_P_yz", "est_P_zz", "a0_measured", "a0_meas_x", "a0_meas_y", "a0_meas_z", "a0_fov_deg", "a1_measured",
      "a1_meas_x", "a1_meas_y", "a1_meas_z", "a1_fov_deg"};
  CHECK(std::equal(own.begin(), own.end(), cols.begin()));
  CHECK(added == expected);
  CHECK(viewer.size() == static_cast<int>(expected.size()));
}

void writes_the_record() {
  Experiment e;
  e.team = TeamKind::TwoQuadrotors;
  e.cameras.resize(2);
  e.cameras[0].fov_half_angle = 35 * std::numbers::pi / 180;
  e.cameras[1].fov_half_angle = 60 * std::numbers::pi / 180;
  std::vector<std::string> cols = {"t", "trP"};
  const ViewerColumns viewer(cols, e);

  cotrack::sim::StepRecord r;
  r.time = 1.25;
  r.agents = 2;
  r.trace_P = 6e-4;
  r.target_position << 0.5, -0.25, 0;
  r.estimate_position << 0.51, -0.26, 0.01;
  r.estimate_covariance << 3e-4, 1e-5, -2e-5, 1e-5, 2e-4, 3e-6, -2e-5, 3e-6, 1e-4;
  r.nmpc.status = cotrack::NmpcStatus::QpIterationLimit;
  r.agent[0].position << 1, 2, 2;
  r.agent[0].attitude << 0.9, 0.1, -0.2, 0.3742;
  r.agent[0].in_view = true;
  r.agent[0].measurements = 1;
  r.agent[0].measurement << 0.49, -0.24, 0.02;
  r.agent[1].position << -1, -2, 2.1;

  const std::string path = (std::filesystem::temp_directory_path() / "cotrack_viewer_columns_test.csv").string();
  cotrack::sim::CsvWriter csv;
  CHECK(csv.open(path, cols));
  csv.add(r.time).add(r.trace_P);
  viewer.add(csv, r);
  CHECK(csv.end_row());
  csv.close();

  std::ifstream in(path);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  std::filesystem::remove(path);
  const std::vector<std::string> names = split(header), cells = split(row);
  CHECK(names == cols);
  CHECK(cells.size() == names.size());
  auto cell = [&](const std::string& name) {
    for (std::size_t i = 0; i < names.size() && i < cells.size(); ++i)
      if (names[i] == name) return std::strtod(cells[i].c_str(), nullptr);
    return std::nan("");
  };
  CHECK_NEAR(cell("target_y"), -0.25, 1e-12);
  CHECK_NEAR(cell("est_z"), 0.01, 1e-12);
  CHECK_NEAR(cell("est_P_xy"), 1e-5, 1e-15);
  CHECK_NEAR(cell("est_P_xz"), -2e-5, 1e-15);
  CHECK_NEAR(cell("est_P_yz"), 3e-6, 1e-15);
  CHECK_NEAR(cell("est_P_zz"), 1e-4, 1e-15);
  CHECK_NEAR(cell("status"), 1, 0);  // QpIterationLimit
  CHECK_NEAR(cell("a0_qw"), 0.9, 1e-12);
  CHECK_NEAR(cell("a0_qz"), 0.3742, 1e-12);
  CHECK_NEAR(cell("a0_in_view"), 1, 0);
  CHECK_NEAR(cell("a1_in_view"), 0, 0);
  CHECK_NEAR(cell("a0_measured"), 1, 0);
  CHECK_NEAR(cell("a0_meas_x"), 0.49, 1e-12);
  CHECK(std::isnan(cell("a1_meas_x")));  // no measurement this period
  CHECK_NEAR(cell("a1_z"), 2.1, 1e-12);
  CHECK_NEAR(cell("a0_fov_deg"), 35, 1e-9);
  CHECK_NEAR(cell("a1_fov_deg"), 60, 1e-9);
  CHECK_NEAR(cell("trP"), 6e-4, 1e-15);  // the example's own column, written once
}

}  // namespace

int main() {
  appends_only_missing_columns();
  writes_the_record();
  return cotrack_test::report("viewer_columns");
}
