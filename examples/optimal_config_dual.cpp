// Thesis section 6.2.2, figures 6.6-6.8: two identical quadrotors, a static
// target, height references 2 m, horizontal references reset to the current
// positions every step, and repeated step disturbances ("dragged away") of at
// least 1 m. The thesis: after every disturbance the pair returns to opposite
// sides of a circle centred on the target, rays near orthogonal (normalised dot
// product → 0), the target near the edge of both fields of view.
//
// What our camera model makes optimal, and why. Each camera is precise across
// its ray (f_xy) and poor along it (f_z = 300 f_xy, the examples' one camera,
// common/tuning.hpp). Two rays at angle φ cover each other's depth axis best
// when φ = 90°: in the plane of the rays the fused information has eigenvalues
// 2/f_xy + (1/f_z - 1/f_xy)(1 ± cos φ), so any other angle leaves one direction
// weaker. Orthogonal rays from level agents at 2 m need a horizontal radius of
// 2 m (target 45° off both optical axes). What moves the optimum away from
// that is what grows the lateral variances with distance or off the image
// centre. The camera's variances barely grow with distance (0.02) and its
// off-centre term is on the depth only (which sets one camera's tr P, not a
// pair's), so the one-dimensional search of common/optimal_geometry.hpp
// (minimum of tr Λ^{-1/2}, the steady embedded covariance, over the radius of
// a symmetric pair) gives radius 1.80 m, ray dot 0.10 (--growth 10 gives 1.21
// m, 0.46). So the thesis's picture (opposite sides, rays near orthogonal,
// target well off the optical axes, towards the FOV edge) is what our model
// predicts. With exactly constant variances every pair with r_0 r_1 = h² is
// orthogonal and equally good, and the pair slid along that family until one
// agent reached the edge of its field of view and lost the target; the
// slightest growth with distance makes the symmetric placement the unique
// optimum.
//
// The check (also with --short, which runs the full 80 s): after each of the
// four disturbances the configuration returns (the ray dot comes back to within
// 0.1 of the model optimum and to |ray dot| <= 0.2, the bound, and tr P
// to within 20 % of its value before), and the final ray dot is within 0.1 of
// the optimum and at most 0.2 in magnitude.
//
// Disturbances push one agent at a time by 1.1-1.3 m in directions that keep
// the target inside its field of view: outside it our visibility, and with it
// the perception gradient, is practically zero, and nothing would bring the
// agent back (the thesis's tag stayed in view as well).
//
// Tuning and camera: common/tuning.hpp (perception weight 5e4 for two agents,
// the one camera, and why). Output: optimal_config_dual.csv and the summary
// final_ray_dot, disturbances, recoveries, final_trP (+ expected_ray_dot).

#include <cmath>
#include <cstdio>
#include <numbers>

#include <cotrack/sim/csv_writer.hpp>

#include "common/cli.hpp"
#include "common/experiment.hpp"
#include "common/optimal_geometry.hpp"
#include "common/tuning.hpp"

using namespace cotrack;
using namespace cotrack_examples;

int main(int argc, char** argv) {
  const Options opt = parse_options(argc, argv, "Two quadrotors: optimal sensing configuration under disturbances (thesis 6.2.2)",
                                    {{"growth", "camera variance growth (default: common/tuning.hpp, 0.02)"},
                                     {"duration", "simulated seconds (default 80, also with --short: the four pushes)"},
                                     {"weight", "perception weight (default 5e4)"},
                                     {"fov", "camera half angle [deg] (default 60)"}});

  const double duration = opt.number("duration", 80.0);
  const double perception_start = 2.0;

  Experiment e = base_experiment(TeamKind::TwoQuadrotors, opt);
  e.cameras = {examples_camera(), examples_camera()};
  for (auto& c : e.cameras) {
    c.variance_growth = opt.number("growth", c.variance_growth);
    c.fov_half_angle = opt.number("fov", 60) * std::numbers::pi / 180;
  }
  e.nmpc.perception_weight = opt.number("weight", e.nmpc.perception_weight);
  e.scenario.duration = duration;
  e.scenario.perception_start = perception_start;
  sim::AgentSetup a0 = free_agent(Vec3<double>(1.0, 0.4, kHeight));
  sim::AgentSetup a1 = free_agent(Vec3<double>(-0.5, -0.9, kHeight));
  e.scenario.agents = {a0, a1};
  // Every 15 s (short run: two, at 8 and 18 s), alternating agents and directions.
  std::vector<sim::Disturbance> pushes = {
      {17.0, 0, sim::DisturbanceKind::PositionStep, Vec3<double>(-1.0, 0.5, 0)},
      {32.0, 1, sim::DisturbanceKind::PositionStep, Vec3<double>(0.6, 1.2, 0)},
      {47.0, 0, sim::DisturbanceKind::PositionStep, Vec3<double>(0.8, -1.0, 0)},
      {62.0, 1, sim::DisturbanceKind::PositionStep, Vec3<double>(1.0, -0.4, 0)}};
  std::vector<sim::Disturbance> applied;
  for (const auto& d : pushes)
    if (d.time < duration) applied.push_back(d);
  e.scenario.disturbances = sim::DisturbanceSchedule(applied);

  const PairOptimum optimum = best_pair(e.cameras[0], e.cameras[1], kHeight);
  std::printf("model optimum at %.1f m: radius %.3f m, ray dot %.3f (%.1f deg off axis)\n", kHeight, optimum.radius,
              optimum.ray_dot, std::atan2(optimum.radius, kHeight) * 180 / std::numbers::pi);

  sim::CsvWriter csv;
  std::vector<std::string> cols = {"t"};
  for (const char* p : {"a0", "a1"})
    for (const char* c : {"_x", "_y", "_z", "_qw", "_qx", "_qy", "_qz", "_in_view"}) cols.push_back(std::string(p) + c);
  for (const char* c : {"ray_dot", "trP", "nmpc_trP", "cost_total", "cost_perception", "disturbance", "status", "qp_iterations", "step_us"}) cols.push_back(c);
  const ViewerColumns viewer(cols, e);  // what the replay page needs beyond these (docs/viewer.md)
  if (!csv.open(opt.path("optimal_config_dual.csv"), cols)) {
    std::fprintf(stderr, "cannot write to %s\n", opt.out.c_str());
    return 2;
  }
  std::vector<double> times, dots, traces;
  const char* plant = run<TeamKind::TwoQuadrotors>(e, [&](const sim::StepRecord& r) {
    const double dot = r.agent[0].ray.dot(r.agent[1].ray);
    csv.add(r.time);
    for (int i = 0; i < 2; ++i)
      csv.add(r.agent[i].position).add(r.agent[i].attitude).add(r.agent[i].in_view ? 1.0 : 0.0);
    csv.add(dot).add(r.trace_P).add(r.planned_trace_P).add(r.nmpc.cost.total()).add(r.nmpc.cost.perception);
    csv.add(double(r.disturbances)).add(double(static_cast<int>(r.nmpc.status))).add(double(r.nmpc.qp_iterations));
    csv.add(r.step_us());
    viewer.add(csv, r);
    csv.end_row();
    times.push_back(r.time);
    dots.push_back(dot);
    traces.push_back(r.trace_P);
  });
  csv.close();

  // Recovery after disturbance j: in the last 2 s before the next one (or the
  // end), the mean ray dot is within 0.1 of the optimum and the mean tr P within
  // 20 % of the 2 s before the disturbance.
  auto window_mean = [&](const std::vector<double>& v, double from, double to) {
    double s = 0;
    int n = 0;
    for (std::size_t k = 0; k < times.size(); ++k)
      if (times[k] >= from && times[k] < to) {
        s += v[k];
        ++n;
      }
    return n ? s / n : NAN;
  };
  int recoveries = 0;
  for (std::size_t j = 0; j < applied.size(); ++j) {
    const double t = applied[j].time;
    const double next = j + 1 < applied.size() ? applied[j + 1].time : duration;
    const double dot_after = window_mean(dots, next - 2, next), tr_after = window_mean(traces, next - 2, next);
    const double tr_before = window_mean(traces, t - 2, t);
    const bool back = std::abs(dot_after - optimum.ray_dot) < 0.1 && std::abs(dot_after) <= 0.2 &&
                      tr_after < 1.2 * tr_before;
    std::printf("disturbance %zu at %.0f s (agent %d, %.2f m): before tr P %.3e, after ray dot %.3f tr P %.3e -> %s\n",
                j + 1, t, applied[j].agent, applied[j].vector.norm(), tr_before, dot_after, tr_after,
                back ? "recovered" : "NOT recovered");
    recoveries += back ? 1 : 0;
  }
  const double final_dot = window_mean(dots, duration - 1, duration + 1);
  const double final_trP = window_mean(traces, duration - 1, duration + 1);
  std::printf("wrote %s (plant: %s)\n", opt.path("optimal_config_dual.csv").c_str(), plant);

  Summary s;
  s.add("final_ray_dot", final_dot);
  s.add("disturbances", double(applied.size()));
  s.add("recoveries", recoveries);
  s.add("final_trP", final_trP);
  s.add("expected_ray_dot", optimum.ray_dot);
  s.expect(applied.size() == 4 && recoveries == 4, "the configuration returns after each of the four disturbances");
  s.expect(std::abs(final_dot - optimum.ray_dot) < 0.1, "the final ray dot is within 0.1 of the model optimum");
  s.expect(std::abs(final_dot) <= 0.2, "the final rays are near orthogonal (|ray dot| <= 0.2)");
  return s.finish(opt);
}
