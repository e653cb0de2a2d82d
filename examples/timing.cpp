// Thesis section 6.5, figure 6.15: computation time of every control step
// (preparation + feedback of the RTI) over at least three minutes of simulated
// flight, for one and for two quadrotors tracking a target that walks a square
// (0.3 m/s, a change of direction every 8 s). The thesis's controller (acados-
// style RTI on the same problem) took 1.63 ms on average with one quadrotor and
// 3.36 ms with two (+106 %).
//
// Timings are wall-clock times of TrackingNmpc::step inside the simulation, so
// they include whatever else the machine is doing: on a shared machine the
// mean is reliable, the tail (p99, max) shows the neighbours. The benchmarks
// (benchmarks/) measure the step in isolation.
//
// Output: timing_steps.csv (every step: agents, t, prepare_us, feedback_us,
// total_us, qp_iterations, status), timing_histogram.csv (percent of steps per
// 50 µs bin, as figure 6.15) and the summary mean_us_1, p99_us_1, max_us_1,
// mean_us_2, p99_us_2, max_us_2 (+ std and the share of steps over 10 ms).

#include <cmath>
#include <cstdio>

#include <cotrack/sim/csv_writer.hpp>

#include "common/cli.hpp"
#include "common/experiment.hpp"
#include "common/tuning.hpp"

using namespace cotrack;
using namespace cotrack_examples;

namespace {

/// Square walk: 8 s legs of speed v in +x, +y, -x, -y, repeated until `duration`.
sim::TargetTrajectory square_walk(double v, double start, double duration) {
  std::vector<sim::VelocitySegment> legs;
  const Vec3<double> dirs[4] = {{1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
  int k = 0;
  for (double t = start; t < duration; t += 8, ++k) legs.push_back({t, v * dirs[k % 4]});
  return sim::TargetTrajectory::piecewise_velocity(Vec3<double>::Zero(), legs);
}

struct Timings {
  std::vector<double> total;
  int over_10ms = 0;
  int periods = 0;           ///< control periods simulated, the first included
  int expected_periods = 0;  ///< duration / control period
  int fallbacks = 0;         ///< steps whose input did not come from a new plan
  bool times_valid = true;   ///< every step time finite and positive
};

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse_options(argc, argv, "Computation time per control step, 1 and 2 quadrotors (thesis 6.5)",
                                    {{"duration", "simulated seconds per team (default 180, --short 10)"}});
  const double duration = opt.number("duration", opt.short_run ? 10.0 : 180.0);

  sim::CsvWriter steps;
  if (!steps.open(opt.path("timing_steps.csv"),
                  {"agents", "t", "prepare_us", "feedback_us", "total_us", "qp_iterations", "status"})) {
    std::fprintf(stderr, "cannot write to %s\n", opt.out.c_str());
    return 2;
  }
  Timings timings[2];
  for (int agents = 1; agents <= 2; ++agents) {
    Experiment e = base_experiment(agents == 1 ? TeamKind::Quadrotor : TeamKind::TwoQuadrotors, opt);
    e.filter = FilterModel::ConstantVelocity;
    e.filter_noise = 0.002;  // as track_moving
    e.scenario.duration = duration;
    e.scenario.perception_start = 2.0;
    e.scenario.target = square_walk(0.3, 5.0, duration);
    const std::vector<Vec3<double>> starts = {{0.8, 0.3, kHeight}, {-0.5, -0.9, kHeight}};
    for (int i = 0; i < agents; ++i) {
      e.scenario.agents.push_back(free_agent(starts[static_cast<std::size_t>(i)]));
      e.cameras.push_back(examples_camera());
    }
    Timings& t = timings[agents - 1];
    const double tau = e.nmpc.control_period > 0 ? e.nmpc.control_period : e.nmpc.horizon / 20;
    t.expected_periods = static_cast<int>(std::lround(duration / tau));
    bool first = true;
    run<TeamKind::Quadrotor, TeamKind::TwoQuadrotors>(e, [&](const sim::StepRecord& r) {
      steps.add(double(agents)).add(r.time).add(r.nmpc.prepare_us).add(r.nmpc.feedback_us).add(r.step_us());
      steps.add(double(r.nmpc.qp_iterations)).add(double(static_cast<int>(r.nmpc.status))).end_row();
      ++t.periods;
      t.fallbacks += r.nmpc.source != InputSource::Plan;
      t.times_valid = t.times_valid && std::isfinite(r.step_us()) && r.step_us() > 0;
      if (first) {  // the first step allocates nothing but initialises the plan: not a control period
        first = false;
        return;
      }
      t.total.push_back(r.step_us());
      t.over_10ms += r.step_us() > 1e4 ? 1 : 0;
    });
    std::printf("%d agent(s): %zu steps, mean %.0f us, std %.0f us, p99 %.0f us, max %.0f us\n", agents,
                t.total.size(), mean(t.total), stddev(t.total), quantile(t.total, 0.99),
                quantile(t.total, 1.0));
  }
  steps.close();

  // Histogram in 50 µs bins up to the larger p99.9, the rest in the last bin.
  const double width = 50;
  const double top = std::max(quantile(timings[0].total, 0.999), quantile(timings[1].total, 0.999));
  const int bins = std::max(1, static_cast<int>(std::ceil(top / width)));
  sim::CsvWriter hist;
  hist.open(opt.path("timing_histogram.csv"), {"bin_lo_us", "bin_hi_us", "percent_1", "percent_2"});
  std::vector<double> count[2] = {std::vector<double>(bins, 0.0), std::vector<double>(bins, 0.0)};
  for (int a = 0; a < 2; ++a)
    for (double x : timings[a].total) count[a][std::min(bins - 1, static_cast<int>(x / width))] += 1;
  for (int b = 0; b < bins; ++b) {
    hist.add(b * width).add((b + 1) * width);
    for (int a = 0; a < 2; ++a) hist.add(100.0 * count[a][b] / std::max<std::size_t>(1, timings[a].total.size()));
    hist.end_row();
  }
  hist.close();
  std::printf("wrote %s and %s\n", opt.path("timing_steps.csv").c_str(), opt.path("timing_histogram.csv").c_str());

  Summary s;
  for (int a = 0; a < 2; ++a) {
    const std::string n = std::to_string(a + 1);
    s.add("mean_us_" + n, mean(timings[a].total));
    s.add("p99_us_" + n, quantile(timings[a].total, 0.99));
    s.add("max_us_" + n, quantile(timings[a].total, 1.0));
    s.add("std_us_" + n, stddev(timings[a].total));
    s.add("over_10ms_percent_" + n, 100.0 * timings[a].over_10ms / std::max<std::size_t>(1, timings[a].total.size()));
  }
  s.add("simulated_s", duration);
  // No assertion on the times themselves (a shared machine): the check is that
  // every period of both runs was timed and planned.
  for (int a = 0; a < 2; ++a) {
    const std::string n = std::to_string(a + 1);
    s.add("fallbacks_" + n, timings[a].fallbacks);
    s.expect(timings[a].periods == timings[a].expected_periods, "team " + n + " ran every control period");
    s.expect(timings[a].times_valid, "team " + n + "'s step times are finite and positive");
    s.expect(timings[a].fallbacks == 0, "team " + n + "'s every input came from a new plan");
  }
  return s.finish(opt);
}
