// Beyond the thesis (its section 7.1 left heterogeneous teams open): a
// quadrotor and a fully actuated tilted hexarotor whose cameras differ, and
// the NMPC planning for both at once (Team<Multirotor<4>, Multirotor<6>>).
//
//   quadrotor (agent 0): a precise camera (half the default variances) with a
//     narrow field of view (30° half angle), horizontal references freed as in
//     the thesis, height 2 m: alone it settles straight above the target; in
//     the team it moves ~0.5 m to the side away from the hexarotor, which
//     widens the angle between the two rays;
//   hexarotor (agent 1): a noisy camera (4× the default variances) with a wide
//     field of view (60°), held at a fixed position 3.8 m to the side of the
//     target at 2 m height (strong position weights), where the target is 62°
//     off its optical axis: outside its field of view while it flies level.
//
// Why the team does better than either alone: the quadrotor's ray is vertical,
// so its weak (depth) axis is z; the hexarotor looks from 62° off vertical, and
// its precise lateral axes cover z. Alone, the quadrotor keeps its depth error;
// alone, the hexarotor is far (variances grow with d²) and noisy.
//
// Why the hexarotor's full actuation matters: to see the target at all it must
// tilt its camera by more than 2° towards it, and it can do so while staying
// where it is, because its canted rotors make thrust direction and attitude
// independent (a quadrotor tilting in place would accelerate sideways). The
// summary reports hex_tilt_deg (its tilt at the end) and hex_drift_m (its
// largest horizontal distance from its reference after the start), and the
// check asserts tilt > 5° with drift < 0.1 m, and team < each alone.
//
// Output: heterogeneous.csv (case, t, agent positions, hexarotor tilt, trP,
// in_view) and the summary mean_trP_team, mean_trP_quad_alone, mean_trP_hex_alone.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <cotrack/sim/csv_writer.hpp>

#include "common/cli.hpp"
#include "common/experiment.hpp"
#include "common/tuning.hpp"

using namespace cotrack;
using namespace cotrack_examples;

namespace {

constexpr double kDeg = std::numbers::pi / 180;

Camera quad_camera() {
  Camera c = pinhole_camera();
  c.f_xy *= 0.5;
  c.f_z *= 0.5;
  c.fov_half_angle = 30 * kDeg;
  return c;
}

Camera hex_camera() {
  Camera c = pinhole_camera();
  c.f_xy *= 4;
  c.f_z *= 4;
  c.fov_half_angle = 60 * kDeg;
  return c;
}

sim::AgentSetup quad_setup() { return free_agent(Vec3<double>(0.6, 0.4, kHeight)); }

sim::AgentSetup hex_setup(const Options& opt) {
  sim::AgentSetup a = free_agent(Vec3<double>(opt.number("hex_x", 3.76), 0, kHeight));
  a.reference_policy = sim::ReferencePolicy::Fixed;
  a.reference_position = a.initial_position;
  a.weights.position = Vec3<double>::Constant(opt.number("hex_position_weight", 30));
  return a;
}

struct CaseResult {
  double mean_trP = 0, tilt_deg = 0, drift = 0, seen = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse_options(argc, argv, "Heterogeneous team: quadrotor + tilted hexarotor (beyond the thesis)",
                                    {{"duration", "simulated seconds per case (default 30, --short 10)"},
                                     {"hex_x", "hexarotor's distance from the target [m] (default 3.76)"},
                                     {"hex_position_weight", "hexarotor position weight (default 30)"}});
  const double duration = opt.number("duration", opt.short_run ? 10.0 : 30.0);
  const double settled = 0.6 * duration;

  sim::CsvWriter csv;
  if (!csv.open(opt.path("heterogeneous.csv"),
                {"case", "t", "quad_x", "quad_y", "quad_z", "hex_x", "hex_y", "hex_z", "hex_tilt_deg", "trP",
                 "quad_in_view", "hex_in_view"})) {
    std::fprintf(stderr, "cannot write to %s\n", opt.out.c_str());
    return 2;
  }
  // case 0: team, 1: quadrotor alone, 2: hexarotor alone.
  CaseResult results[3];
  const char* names[3] = {"team", "quadrotor alone", "hexarotor alone"};
  for (int c = 0; c < 3; ++c) {
    const TeamKind kind = c == 0 ? TeamKind::QuadHex : c == 1 ? TeamKind::Quadrotor : TeamKind::Hexarotor;
    Experiment e = base_experiment(kind, opt);
    // The level-axis rows would hold the hexarotor's tilted camera level: the
    // example shows that it tilts its camera without moving, so it plans without them.
    e.nmpc.fov_constraints.enabled = false;
    e.scenario.duration = duration;
    e.scenario.perception_start = 2.0;
    if (c != 2) {
      e.scenario.agents.push_back(quad_setup());
      e.cameras.push_back(quad_camera());
    }
    if (c != 1) {
      e.scenario.agents.push_back(hex_setup(opt));
      e.cameras.push_back(hex_camera());
    }
    const int hex = c == 0 ? 1 : c == 2 ? 0 : -1;
    const int quad = c == 2 ? -1 : 0;
    const Vec3<double> hex_ref = hex_setup(opt).reference_position;
    std::vector<double> trP;
    CaseResult& res = results[c];
    int seen = 0, n = 0;
    run<TeamKind::QuadHex, TeamKind::Quadrotor, TeamKind::Hexarotor>(e, [&](const sim::StepRecord& r) {
      const double nan = std::nan("");
      Vec3<double> qp = Vec3<double>::Constant(nan), hp = Vec3<double>::Constant(nan);
      double tilt = nan;
      if (quad >= 0) qp = r.agent[static_cast<std::size_t>(quad)].position;
      if (hex >= 0) {
        const sim::AgentRecord& h = r.agent[static_cast<std::size_t>(hex)];
        hp = h.position;
        // Tilt: angle between the body z axis and the world vertical.
        tilt = std::acos(std::clamp(quat_rotate<double>(h.attitude, Vec3<double>::UnitZ()).z(), -1.0, 1.0)) / kDeg;
        if (r.time >= e.scenario.perception_start) res.drift = std::max(res.drift, (hp - hex_ref).head<2>().norm());
        res.tilt_deg = tilt;
        if (r.time >= settled) {
          seen += h.in_view ? 1 : 0;
          ++n;
        }
      }
      csv.add(double(c)).add(r.time).add(qp).add(hp).add(tilt).add(r.trace_P);
      csv.add(quad >= 0 ? double(r.agent[static_cast<std::size_t>(quad)].in_view) : nan);
      csv.add(hex >= 0 ? double(r.agent[static_cast<std::size_t>(hex)].in_view) : nan).end_row();
      if (r.time >= settled) trP.push_back(r.trace_P);
    });
    res.mean_trP = mean(trP);
    res.seen = n ? double(seen) / n : 0;
    std::printf("%-16s mean tr P %.3e m²", names[c], res.mean_trP);
    if (hex >= 0)
      std::printf(", hexarotor tilt %.1f deg, drift %.3f m, sees the target %.0f %% of the time", res.tilt_deg,
                  res.drift, 100 * res.seen);
    std::printf("\n");
  }
  csv.close();
  std::printf("wrote %s\n", opt.path("heterogeneous.csv").c_str());

  Summary s;
  s.add("mean_trP_team", results[0].mean_trP);
  s.add("mean_trP_quad_alone", results[1].mean_trP);
  s.add("mean_trP_hex_alone", results[2].mean_trP);
  s.add("hex_tilt_deg", results[0].tilt_deg);
  s.add("hex_drift_m", results[0].drift);
  s.expect(results[0].mean_trP < results[1].mean_trP && results[0].mean_trP < results[2].mean_trP,
           "the team reaches a lower mean tr P than either agent alone");
  s.expect(results[0].tilt_deg > 5 && results[0].drift < 0.1,
           "the hexarotor tilts its camera (> 5 deg) without moving (< 0.1 m)");
  return s.finish(opt);
}
