// Thesis section 6.3, figures 6.9-6.10 and table 6.2: does the NMPC use a second
// quadrotor to reach a lower target covariance?
//
// Part 1 (closed loop, figure 6.9): one quadrotor, then two, with the examples'
// camera (below), perception on
// after 2 s of hover, horizontal references freed; means of the filter's tr P
// (the IKF) and of the NMPC's embedded covariance one interval ahead, over the
// last part of the run once the agents have settled. The thesis: IKF and
// embedded filter agree, two quadrotors improve the mean tr P by an order of
// magnitude (1.59e-2 → 1.24e-3, ratio 12.8).
//
// The camera (common/tuning.hpp, the one every chapter-6 example uses) is a
// marker camera: depth variance 300 times the lateral one, the depth worse off
// the image centre, both worse for a tag seen obliquely. The one-versus-two
// ratio is set by the depth-to-lateral ratio: one camera's tr P is dominated
// by depth, the best pair's (opposite sides, rays near orthogonal) by the
// lateral variances. The IKF's ratio comes out at ≈ 12 (the thesis: 12.8);
// the embedded filter's is lower (≈ 7.6, close to the model steady state that
// common/optimal_geometry.hpp prints as expected_ratio, 6.9): with two agents
// every axis is precise and q·dt is no longer small against the lateral
// variance, where the 20 Hz discrete filter does much better than its
// continuous model (the pair's embedded tr P is 1.66 times the IKF's). The
// check asserts ratio_1_over_2 >= 10.
//
// Part 2 (figure 6.10, table 6.2 "static test"): agents held still 1 m above
// ground, the IKF alone over 60 s: (a) one level quadrotor over the target,
// (b) one shifted 1 m along x, (c) two level quadrotors at x = ±1 m, (d) the same
// two tilted 45° so the target is on their optical axes. The camera's R grows
// with the obliqueness of the tag's plane against the image plane (0 in c, 45°
// in d), so d is far worse than c although the target is centred in d's images;
// the check asserts static d/c >= 10 (the thesis: 31.7).
//
// Output: one_vs_two.csv (t, tr P series), one_vs_two_1.csv and one_vs_two_2.csv
// (each closed loop for the replay page, docs/viewer.md), static_setups.csv (table 6.2 rows),
// and the summary mean_trP_1, mean_trP_2, ratio_1_over_2, static_a..d_trP, static_d_over_c.

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <cotrack/estimate/intermittent_kf.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/sim/camera_simulator.hpp>
#include <cotrack/sim/csv_writer.hpp>

#include "common/cli.hpp"
#include "common/experiment.hpp"
#include "common/optimal_geometry.hpp"
#include "common/tuning.hpp"

using namespace cotrack;
using namespace cotrack_examples;

namespace {

struct Series {
  std::vector<double> t, ikf, nmpc;
};

Series closed_loop(TeamKind team, const Options& opt, double duration) {
  Experiment e = base_experiment(team, opt);
  e.scenario.duration = duration;
  e.scenario.perception_start = 2.0;
  std::vector<Vec3<double>> starts = {{1.0, 0.4, kHeight}, {-0.5, -0.9, kHeight}};
  starts.resize(static_cast<std::size_t>(team_size(team)));
  for (const auto& p : starts) {
    e.scenario.agents.push_back(free_agent(p));
    e.cameras.push_back(examples_camera());
  }
  // The run itself, for the replay page: one_vs_two_<agents>.csv (docs/viewer.md).
  std::vector<std::string> cols = {"t"};
  const ViewerColumns viewer(cols, e);
  sim::CsvWriter csv;
  const bool replay = csv.open(opt.path("one_vs_two_" + std::to_string(team_size(team)) + ".csv"), cols);
  Series s;
  run<TeamKind::Quadrotor, TeamKind::TwoQuadrotors>(e, [&](const sim::StepRecord& r) {
    s.t.push_back(r.time);
    s.ikf.push_back(r.trace_P);
    s.nmpc.push_back(r.planned_trace_P);
    if (!replay) return;
    csv.add(r.time);
    viewer.add(csv, r);
    csv.end_row();
  });
  csv.close();
  return s;
}

std::vector<double> tail(const Series& s, const std::vector<double>& v, double from) {
  std::vector<double> out;
  for (std::size_t k = 0; k < s.t.size(); ++k)
    if (s.t[k] >= from) out.push_back(v[k]);
  return out;
}

/// One static set-up: cameras at fixed poses, the IKF fusing their images at 20 Hz.
struct StaticResult {
  double trR0 = 0, trR1 = NAN, trP = 0, trP_std = 0;
};

StaticResult static_setup(const std::vector<std::pair<Vec3<double>, Vec4<double>>>& poses, double duration,
                          std::uint64_t seed) {
  const Camera camera = examples_camera();
  std::vector<sim::CameraSimulator> cams;
  for (std::size_t i = 0; i < poses.size(); ++i) cams.emplace_back(camera, int(i), sim::CameraImperfections{}, seed + i);
  IntermittentKF<ConstantPosition> kf(ConstantPosition{.noise_scale = kTargetNoise},
                                      Vec3<double>(0.05, -0.05, 0.05), Mat3<double>::Identity() * 0.01);
  const double dt = nmpc_settings(1).horizon / 20;
  std::vector<double> trP;
  std::vector<std::vector<double>> trR(poses.size());
  const Vec3<double> target = Vec3<double>::Zero();
  for (double t = 0; t < duration; t += dt) {
    kf.predict(dt);
    for (std::size_t i = 0; i < poses.size(); ++i) {
      cams[i].observe(t, poses[i].first, poses[i].second, target);
      cams[i].deliver(t, [&](const sim::SimulatedMeasurement& m) {
        kf.update(m.z, m.R);
        trR[i].push_back(m.R.trace());
      });
    }
    if (t >= 1.0) trP.push_back(kf.covariance().trace());  // after the start-up transient
  }
  StaticResult r;
  r.trR0 = mean(trR[0]);
  if (poses.size() > 1) r.trR1 = mean(trR[1]);
  r.trP = mean(trP);
  r.trP_std = stddev(trP);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse_options(argc, argv, "One vs two quadrotors: estimate covariance (thesis 6.3, table 6.2)",
                                    {{"duration", "closed-loop seconds (default 40, --short 12)"}});
  const double duration = opt.number("duration", opt.short_run ? 12.0 : 40.0);
  const double settled = duration * 0.6;  // mean over the last 40 % of the run

  const Series one = closed_loop(TeamKind::Quadrotor, opt, duration);
  const Series two = closed_loop(TeamKind::TwoQuadrotors, opt, duration);
  sim::CsvWriter csv;
  if (!csv.open(opt.path("one_vs_two.csv"), {"t", "trP_1", "nmpc_trP_1", "trP_2", "nmpc_trP_2"})) {
    std::fprintf(stderr, "cannot write to %s\n", opt.out.c_str());
    return 2;
  }
  for (std::size_t k = 0; k < std::min(one.t.size(), two.t.size()); ++k)
    csv.add(one.t[k]).add(one.ikf[k]).add(one.nmpc[k]).add(two.ikf[k]).add(two.nmpc[k]).end_row();
  csv.close();
  const double m1 = mean(tail(one, one.ikf, settled)), m2 = mean(tail(two, two.ikf, settled));
  const double n1 = mean(tail(one, one.nmpc, settled)), n2 = mean(tail(two, two.nmpc, settled));
  const PairOptimum optimum = best_pair(examples_camera(), examples_camera(), kHeight);
  std::printf("closed loop, t >= %.0f s: mean tr P  IKF: 1 quad %.3e, 2 quads %.3e;  NMPC embedded: %.3e, %.3e\n",
              settled, m1, m2, n1, n2);
  std::printf("model steady state (Kalman-Bucy, opposite sides at %.2f m): expected ratio %.2f\n", optimum.radius,
              optimum.single_trace / optimum.trace);

  // Figure 6.10's static set-ups at 1 m (tilt about body y so the axis meets the target).
  const double static_time = opt.short_run ? 10.0 : 60.0;
  const Vec4<double> level = quat_identity<double>();
  const double tilt = std::numbers::pi / 4;
  const Vec4<double> tilt_pos = quat_exp<double>(Vec3<double>(0, tilt, 0));   // axis → -x: for the agent at x = +1
  const Vec4<double> tilt_neg = quat_exp<double>(Vec3<double>(0, -tilt, 0));  // axis → +x: for the agent at x = -1
  const StaticResult a = static_setup({{Vec3<double>(0, 0, 1), level}}, static_time, opt.seed * 10 + 1);
  const StaticResult b = static_setup({{Vec3<double>(1, 0, 1), level}}, static_time, opt.seed * 10 + 2);
  const StaticResult c = static_setup({{Vec3<double>(1, 0, 1), level}, {Vec3<double>(-1, 0, 1), level}},
                                      static_time, opt.seed * 10 + 3);
  const StaticResult d = static_setup({{Vec3<double>(1, 0, 1), tilt_pos}, {Vec3<double>(-1, 0, 1), tilt_neg}},
                                      static_time, opt.seed * 10 + 3);
  sim::CsvWriter table;
  table.open(opt.path("static_setups.csv"), {"setup", "mean_trR0", "mean_trR1", "mean_trP", "std_trP"});
  int index = 0;
  for (const StaticResult* r : {&a, &b, &c, &d}) {
    table.add(double(index)).add(r->trR0).add(r->trR1).add(r->trP).add(r->trP_std).end_row();
    std::printf("static %c: mean tr R0 %.3e, tr R1 %.3e, mean tr P %.3e (std %.2e)\n", 'a' + index, r->trR0, r->trR1,
                r->trP, r->trP_std);
    ++index;
  }
  table.close();
  std::printf("wrote %s and %s\n", opt.path("one_vs_two.csv").c_str(), opt.path("static_setups.csv").c_str());

  Summary s;
  s.add("mean_trP_1", m1);
  s.add("mean_trP_2", m2);
  s.add("ratio_1_over_2", m1 / m2);
  s.add("nmpc_mean_trP_1", n1);
  s.add("nmpc_mean_trP_2", n2);
  s.add("expected_ratio", optimum.single_trace / optimum.trace);
  s.add("static_a_trP", a.trP);
  s.add("static_b_trP", b.trP);
  s.add("static_c_trP", c.trP);
  s.add("static_d_trP", d.trP);
  s.add("static_d_over_c", d.trP / c.trP);
  s.expect(m1 / m2 >= 10, "two quadrotors reach a mean tr P at least 10 times lower than one");
  // The embedded filter is the continuous-time (Kalman-Bucy) model of the 20 Hz
  // IKF. For one agent they agree (the depth variance dominates, q·dt is small
  // against it). With two every axis is as precise as a lateral one and q·dt
  // (5e-5 m²) is larger than a lateral variance per image (2.75e-5 m² at 1 m),
  // where the discrete filter does much better than its continuous model: the
  // embedded covariance is 1.66 times the IKF's (file comment), conservative.
  s.expect(std::abs(n1 / m1 - 1) < 0.3, "one agent: the NMPC's embedded covariance agrees with the IKF's within 30 %");
  s.expect(n2 >= m2 && n2 < 2 * m2, "two agents: the embedded covariance is above the IKF's, by less than 2 times");
  s.expect(c.trP < a.trP && a.trP < b.trP, "static: two level quadrotors < one centred < one shifted (a, b, c order)");
  s.expect(d.trP >= 10 * c.trP, "static: the pair tilted onto the tag (d) at least 10 times worse than level (c)");
  return s.finish(opt);
}
