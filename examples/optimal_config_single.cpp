// Thesis section 6.2.1, figure 6.5: one quadrotor, a static target, height
// reference 2 m, horizontal references reset to the current position every
// step (so only the perception term moves it sideways), from four hovering
// starts with the target in view. The thesis: the quadrotor ends directly above
// the target, the closest point at the commanded height.
//
// Camera: the examples' one camera (common/tuning.hpp). With constant variances
// the covariance a single camera achieves does not depend on where it looks
// from (tr Λ^{-1/2} is invariant under rotations of R), so nothing would pull
// one quadrotor above the target. This camera's depth variance grows off the
// image centre (offcentre_depth, measured on the levelled body), and one
// camera's tr P is set by its depth variance: the best point at height 2 m is
// straight above the target. The check: every run is within 0.2 m of that
// point from 15 s on (max_settle_s, from the start of the run) and at the end.
//
// Tuning: common/tuning.hpp (perception weight 5e3 for one agent, z weight 30,
// input weight 1e-3, and why).
//
// Output: optimal_config_single.csv (run, t, x, y, z, trP, ...) and the summary
// max_final_xy_offset_m, final_trP, converged, max_settle_s.

#include <cmath>
#include <cstdio>

#include <cotrack/sim/csv_writer.hpp>

#include "common/cli.hpp"
#include "common/experiment.hpp"
#include "common/tuning.hpp"

using namespace cotrack;
using namespace cotrack_examples;

namespace {
/// Settled: within this horizontal distance of the point above the target [m] ...
constexpr double kSettleRadius = 0.2;
/// ... from this time on [s] (issue 21: from every start within 15 s).
constexpr double kSettleTime = 15;
}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse_options(argc, argv, "Single quadrotor optimal sensing configuration (thesis 6.2.1)",
                                    {{"weight", "perception weight (default 5e3)"},
                                     {"zweight", "z position weight (default 30)"},
                                     {"growth", "camera variance growth (default: common/tuning.hpp, 0.02)"},
                                     {"duration", "seconds per run (default 30, --short 20)"}});
  const double duration = opt.number("duration", opt.short_run ? 20.0 : 30.0);
  const std::vector<Vec3<double>> starts = {{1.5, 0.5, 2.0}, {-1.0, 1.2, 2.0}, {-0.8, -1.4, 2.0}, {1.2, -1.0, 2.0}};

  sim::CsvWriter csv;
  if (!csv.open(opt.path("optimal_config_single.csv"),
                {"run", "t", "x", "y", "z", "trP", "nmpc_trP", "cost_total", "cost_perception", "cost_reference",
                 "in_view", "perception_on", "step_us"})) {
    std::fprintf(stderr, "cannot write to %s\n", opt.out.c_str());
    return 2;
  }

  double worst_offset = 0, final_trP = 0, worst_settle = 0;
  const char* plant = "";
  for (std::size_t run_index = 0; run_index < starts.size(); ++run_index) {
    Experiment e = base_experiment(TeamKind::Quadrotor, opt);
    e.cameras = {examples_camera()};
    e.cameras[0].variance_growth = opt.number("growth", e.cameras[0].variance_growth);
    e.nmpc.perception_weight = opt.number("weight", perception_weight(1));
    e.scenario.duration = duration;
    e.scenario.perception_start = 2.0;  // hover first, as in the thesis
    e.scenario.seed = opt.seed + run_index;
    sim::AgentSetup a = free_agent(starts[run_index]);
    a.weights.position.z() = opt.number("zweight", kHeightWeight);
    e.scenario.agents = {a};

    sim::StepRecord last;
    double settled_from = 0;  // the last time the agent was more than kSettleRadius off
    plant = run<TeamKind::Quadrotor>(e, [&](const sim::StepRecord& r) {
      const sim::AgentRecord& q = r.agent[0];
      if ((q.position - r.target_position).head<2>().norm() > kSettleRadius) settled_from = r.time;
      csv.add(double(run_index + 1)).add(r.time).add(q.position).add(r.trace_P).add(r.planned_trace_P);
      csv.add(r.nmpc.cost.total()).add(r.nmpc.cost.perception).add(r.nmpc.cost.reference);
      csv.add(q.in_view ? 1.0 : 0.0).add(r.perception_on ? 1.0 : 0.0).add(r.step_us()).end_row();
      last = r;
    });
    const Vec3<double> p = last.agent[0].position;
    const double offset = (p - last.target_position).head<2>().norm();
    std::printf("run %zu: start (%.2f, %.2f, %.2f) -> end (%.3f, %.3f, %.3f), horizontal offset %.3f m, tr P %.3e m², "
                "within %.1f m from %.2f s\n",
                run_index + 1, starts[run_index].x(), starts[run_index].y(), starts[run_index].z(), p.x(), p.y(),
                p.z(), offset, last.trace_P, kSettleRadius, settled_from);
    worst_offset = std::max(worst_offset, offset);
    worst_settle = std::max(worst_settle, settled_from);
    final_trP = last.trace_P;  // the fourth run, like the thesis's cost plot
  }
  csv.close();
  std::printf("wrote %s (plant: %s)\n", opt.path("optimal_config_single.csv").c_str(), plant);

  Summary s;
  s.add("max_final_xy_offset_m", worst_offset);
  s.add("final_trP", final_trP);
  s.add("converged", worst_offset <= kSettleRadius ? 1 : 0);
  s.add("max_settle_s", worst_settle);
  s.expect(worst_offset <= kSettleRadius, "every run ends within 0.2 m of the point above the target");
  s.expect(worst_settle <= kSettleTime && duration > kSettleTime + 2,
           "every run is within 0.2 m of the point above the target from 15 s on");
  return s.finish(opt);
}
