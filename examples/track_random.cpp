// Randomised tracking (issue 21, item 6): --seeds S missions per team size, one
// (--agents 1) or two (--agents 2) quadrotors, or both (the default), each
// mission a random target walk (common/random_walk.hpp: stops, walks with
// turns, dashes at 1.2-2 m/s). Everything else is track_moving's set-up: the
// examples' tuning and camera (common/tuning.hpp, out-of-view tail 0.5), the
// agents hovering at track_moving's starts, perception from 2 s on, the target
// walking from 5 s on, the constant-velocity IKF whose extrapolation is the
// NMPC's target prediction, the CVODE plant. Mission m flies with seed
// --seed + m (its walk, camera noise and filter start).
//
// Losses of sight are counted as track_moving counts them
// (common/sight_losses.hpp): an agent loses the target when it leaves that
// agent's field of view, and regains it when the same agent sees it again. A
// loss still open at the end of the mission is never regained if it began at
// least 3 s before the end, else censored (too late to tell; the campaign's
// rule, docs/campaign.md). Summary, per team size n: lost_events_n,
// regain_p95_s_n and regain_max_s_n (over all regained losses of the n-agent
// missions), never_regained_n, censored_n, visible_fraction_min_n (the worst
// mission's share of control periods after the perception start in which at
// least one agent sees the target), missions_failed_n (missions with a loss
// not regained within 3 s) and missions_below_ground_n (missions in which an
// agent fell below z = 0: the flight diverged, and the hard cone of a camera
// tumbling far away then "sees" the target in flickers that count as regains,
// so the loss keys alone can look better than the mission was). --check
// asserts the targets for every team size flown, never_regained = 0 and
// regain_p95_s ≤ 3, and that no mission fell below the ground.
//
// Output: track_random_<n>.csv (one row per mission), track_random_<n>_losses.csv
// (one row per loss: mission, seed, agent, when, regain time or -1, censored), with
// --traces 1 also track_random_<n>_<seed>.csv per mission (the 3D replay
// page's columns, docs/viewer.md); examples/plot.py draws track_random.png,
// the distribution of the regain times.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <cotrack/sim/csv_writer.hpp>
#include <cotrack/sim/random.hpp>

#include "common/cli.hpp"
#include "common/experiment.hpp"
#include "common/random_walk.hpp"
#include "common/sight_losses.hpp"
#include "common/tuning.hpp"

using namespace cotrack;
using namespace cotrack_examples;

namespace {

constexpr double kPerceptionStart = 2.0, kMoveStart = 5.0;
/// The bound on the time to regain a lost target [s].
constexpr double kRegainBound = 3.0;

/// An open loss that began less than kRegainBound before the end of the mission (`duration` [s]).
bool is_censored(const SightLosses::Loss& l, double duration) {
  return l.regain_s < 0 && l.lost_at > duration - kRegainBound;
}

/// What one mission measured.
struct Mission {
  int index = 0;
  unsigned long long seed = 0;
  double max_target_speed = 0;  ///< fastest segment of the walk [m/s]
  double visible_fraction = 0;
  double rms_estimate_error = 0;  ///< [m], after the perception start
  double max_agent_target_distance = 0;  ///< largest horizontal agent-target distance [m], after the perception start
  double min_agent_height = 1e9;         ///< lowest agent z [m], after the perception start (< 0: the flight diverged)
  SightLosses losses{0, 0};
  int never_regained = 0;  ///< losses open at the end that began at least kRegainBound before it
  int censored = 0;        ///< losses open at the end that began less than kRegainBound before it
  /// A loss not regained within kRegainBound.
  bool failed() const { return never_regained > 0 || losses.regain_max_s() > kRegainBound; }
};

/// Flies mission `index` (seed --seed + index) with `agents` quadrotors for
/// `duration` [s]; with `trace`, writes its per-period CSV (throws if it cannot).
Mission fly(int agents, int index, const Options& opt, double duration, bool trace) {
  Mission m;
  m.index = index;
  m.seed = opt.seed + static_cast<unsigned long long>(index);
  Experiment e = base_experiment(agents == 1 ? TeamKind::Quadrotor : TeamKind::TwoQuadrotors, opt);
  e.scenario.seed = m.seed;
  e.filter = FilterModel::ConstantVelocity;
  e.filter_noise = opt.number("filter_noise", 0.002);  // track_moving's
  e.nmpc.lost_target_pull.weight = opt.number("pull", e.nmpc.lost_target_pull.weight);
  e.nmpc.lost_target_pull.scale = opt.number("pull_scale", e.nmpc.lost_target_pull.scale);
  e.scenario.duration = duration;
  e.scenario.perception_start = kPerceptionStart;
  sim::RandomSource walk_rng(m.seed * 0xD1B54A32D192ED03ULL + 11);  // a stream apart from the scenario's
  e.scenario.target = random_walk(walk_rng, kMoveStart, duration, m.max_target_speed);
  const std::vector<Vec3<double>> starts = {{0.8, 0.3, kHeight}, {-0.5, -0.9, kHeight}};  // track_moving's
  for (int i = 0; i < agents; ++i) {
    e.scenario.agents.push_back(free_agent(starts[static_cast<std::size_t>(i)]));
    e.cameras.push_back(examples_camera());
    e.cameras.back().out_of_view_tail = opt.number("tail", e.cameras.back().out_of_view_tail);
  }

  std::vector<std::string> cols = {"t", "nmpc_trP"};
  const ViewerColumns viewer(cols, e);
  sim::CsvWriter csv;
  const std::string file = "track_random_" + std::to_string(agents) + "_" + std::to_string(m.seed) + ".csv";
  if (trace && !csv.open(opt.path(file), cols)) throw std::runtime_error("cannot write " + opt.path(file));

  m.losses = SightLosses(agents, kPerceptionStart);
  double err2 = 0;
  int samples = 0, visible = 0;
  run<TeamKind::Quadrotor, TeamKind::TwoQuadrotors>(e, [&](const sim::StepRecord& r) {
    m.losses.observe(r);
    if (trace) {
      csv.add(r.time).add(r.planned_trace_P);
      viewer.add(csv, r);
      csv.end_row();
    }
    if (r.time < kPerceptionStart) return;
    err2 += (r.estimate_position - r.target_position).squaredNorm();
    ++samples;
    visible += r.agents_in_view() > 0 ? 1 : 0;
    for (int i = 0; i < agents; ++i) {
      const Vec3<double>& p = r.agent[static_cast<std::size_t>(i)].position;
      m.max_agent_target_distance = std::max(m.max_agent_target_distance, (p - r.target_position).head<2>().norm());
      m.min_agent_height = std::min(m.min_agent_height, p.z());
    }
  });
  m.visible_fraction = double(visible) / std::max(samples, 1);
  m.rms_estimate_error = std::sqrt(err2 / std::max(samples, 1));
  for (const SightLosses::Loss& l : m.losses.losses()) {
    m.censored += is_censored(l, duration) ? 1 : 0;
    m.never_regained += l.regain_s < 0 && !is_censored(l, duration) ? 1 : 0;
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse_options(argc, argv, "Tracking random target walks with 1 and 2 quadrotors (issue 21)",
                                    {{"seeds", "missions per team size (default 50, --short 3)"},
                                     {"agents", "1 or 2 quadrotors, 0 for both (default 0)"},
                                     {"duration", "simulated seconds per mission (default 60, --short 20)"},
                                     {"filter_noise", "noise_scale of the constant-velocity IKF (default 0.002)"},
                                     {"tail", "out-of-view tail of the planning visibility (default 0.5)"},
                                     {"pull", "weight of the lost-target pull [1/m^2] (default: common/tuning.hpp)"},
                                     {"pull_scale", "scale of the lost-target pull [m] (default: common/tuning.hpp)"},
                                     {"traces", "1: also write every mission's trace (default 0)"}});
  const int seeds = static_cast<int>(opt.number("seeds", opt.short_run ? 3 : 50));
  const int agents_option = static_cast<int>(opt.number("agents", 0));
  const double duration = opt.number("duration", opt.short_run ? 20.0 : 60.0);
  const bool traces = opt.number("traces", 0) != 0;
  if (agents_option < 0 || agents_option > 2 || seeds < 1) {
    std::fprintf(stderr, "--agents must be 0, 1 or 2 and --seeds at least 1\n");
    return 2;
  }
  std::vector<int> team_sizes = agents_option == 0 ? std::vector<int>{1, 2} : std::vector<int>{agents_option};

  Summary s;
  for (int agents : team_sizes) {
    const std::string n = std::to_string(agents);
    sim::CsvWriter missions_csv, losses_csv;
    if (!missions_csv.open(opt.path("track_random_" + n + ".csv"),
                           {"mission", "seed", "max_target_speed", "lost_events", "never_regained", "censored",
                            "regain_max_s", "visible_fraction", "rms_estimate_error_m", "max_agent_target_distance_m",
                            "min_agent_height_m"}) ||
        !losses_csv.open(opt.path("track_random_" + n + "_losses.csv"),
                         {"mission", "seed", "agent", "lost_at_s", "regain_s", "regained", "censored"})) {
      std::fprintf(stderr, "cannot write to %s\n", opt.out.c_str());
      return 2;
    }
    std::vector<double> regain;
    int lost = 0, never = 0, censored = 0, failed = 0, below_ground = 0;
    double visible_min = 1;
    for (int k = 0; k < seeds; ++k) {
      const Mission m = fly(agents, k, opt, duration, traces);
      const SightLosses& ml = m.losses;
      for (const SightLosses::Loss& l : ml.losses()) {
        losses_csv.add(double(m.index)).add(double(m.seed)).add(double(l.agent)).add(l.lost_at).add(l.regain_s);
        losses_csv.add(l.regain_s >= 0 ? 1.0 : 0.0).add(is_censored(l, duration) ? 1.0 : 0.0).end_row();
      }
      for (double t : ml.regain_times()) regain.push_back(t);
      missions_csv.add(double(m.index)).add(double(m.seed)).add(m.max_target_speed).add(double(ml.lost_events()));
      missions_csv.add(double(m.never_regained)).add(double(m.censored)).add(ml.regain_max_s()).add(m.visible_fraction);
      missions_csv.add(m.rms_estimate_error).add(m.max_agent_target_distance).add(m.min_agent_height).end_row();
      lost += ml.lost_events();
      never += m.never_regained;
      censored += m.censored;
      failed += m.failed() ? 1 : 0;
      below_ground += m.min_agent_height < 0 ? 1 : 0;
      visible_min = std::min(visible_min, m.visible_fraction);
      std::printf("%d agent(s), seed %llu: max target speed %.2f m/s, %d losses (longest regain %.2f s), %d never "
                  "regained, %d censored, visible %.3f, farthest agent %.1f m, lowest %.1f m\n",
                  agents, m.seed, m.max_target_speed, ml.lost_events(), ml.regain_max_s(), m.never_regained, m.censored,
                  m.visible_fraction, m.max_agent_target_distance, m.min_agent_height);
      std::fflush(stdout);
    }
    missions_csv.close();
    losses_csv.close();
    const double p95 = quantile(regain, 0.95), regain_max = quantile(regain, 1.0);
    s.add("missions_" + n, seeds);
    s.add("lost_events_" + n, lost);
    s.add("regain_p95_s_" + n, p95);
    s.add("regain_max_s_" + n, regain_max);
    s.add("never_regained_" + n, never);
    s.add("censored_" + n, censored);
    s.add("visible_fraction_min_" + n, visible_min);
    s.add("missions_failed_" + n, failed);
    s.add("missions_below_ground_" + n, below_ground);
    s.expect(never == 0, n + " agent(s): every loss of sight is regained");
    s.expect(p95 <= kRegainBound, n + " agent(s): 95 % of the losses are regained within 3 s");
    s.expect(below_ground == 0, n + " agent(s): no agent falls below the ground");
  }
  s.add("duration_s", duration);
  return s.finish(opt);
}
