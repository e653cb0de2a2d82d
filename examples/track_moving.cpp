// Thesis section 6.4, figures 6.11-6.14: tracking a target that moves at
// constant velocity with sudden changes of velocity (the thesis's joystick-
// driven tag), with one (--agents 1) or two (--agents 2) quadrotors. As in the
// thesis the agents hover first, then perception is enabled with the horizontal
// references freed (reset to the current position every step), and the target
// starts moving.
//
// Filter: the IKF assumes constant velocity (Q_c = q blockdiag(I, 10 I), q =
// 0.05: velocity changes of 0.3 m/s are followed within about a second), and
// its extrapolation over the horizon is the NMPC's target prediction, so the
// agents anticipate where the target will be. The NMPC's embedded covariance
// keeps the constant-position model of the other examples (the thesis's
// combination: a richer IKF, a constant-position embedded filter).
//
// Camera and tuning: common/tuning.hpp (pinhole variances, 60° half angle,
// out-of-view tail 0.5). The thesis's claims checked: the target stays in view
// (visible_fraction ≥ 0.98, the share of control periods in which at least one
// agent sees it), every loss of sight is regained within 3 s, and the rotor
// forces and rates never leave their bounds (max_force_violation_N and
// max_rate_violation zero, to 1e-9). These measure the plan's first input as
// the QP returned it, before TrackingNmpc clips its commands to the bounds
// (sim/step_record.hpp); the clipped commands are within bounds by
// construction, so they alone would prove nothing. lost_events counts every
// time an agent loses sight of the target (in view → out of view), summed
// over agents; regain_max_s is the longest time until that agent saw it
// again, never_regained the losses still open at the end
// (common/sight_losses.hpp). Recovery comes from the planning visibility's
// out-of-view tail (Camera::out_of_view_tail, docs/target_recovery.md), which
// --tail sets.
//
// The examples plan with hard field-of-view rows (NmpcSettings::fov_constraints,
// docs/user-guide.md; examples_fov_rows() in common/tuning.hpp): every agent
// keeps the predicted target within 45° of its optical axis and of its level
// axis at every node. --fov DEG changes the half angle (0: no rows),
// --fov_axis optical or level keeps only one of them (FovAxis), and
// --fov_back_off DEG (default 1) tightens the rows by that much. first_loss_s is the first time an agent lost sight
// of the target (-1: never), qp_failed and qp_capped count the steps whose QP
// failed or hit its iteration cap, fov_relaxed_steps the steps whose field-of-
// view rows were relaxed or took slack, fov_violation_max the largest slack
// (in units of cos α). fov_angle_max_deg is the largest true angle between an
// agent's optical axis and the true target, fov_exceeded_s the first time it
// went above --fov (-1: never), tilt_max_deg the largest tilt of a body from
// level (all from the true state, after perception starts), step_us_p50 the
// median control step.
//
// Output: track_moving_<agents>.csv (truth, estimate, per-agent positions,
// measurements, rotor forces and rates with bounds) and the summary
// rms_estimate_error_m, visible_fraction, max_force_violation_N,
// max_rate_violation, lost_events, never_regained, regain_max_s, first_loss_s,
// qp_failed, qp_capped, fov_relaxed_steps, fov_violation_max, fov_angle_max_deg,
// fov_exceeded_s, tilt_max_deg, step_us_p50.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <cotrack/math/quaternion.hpp>
#include <cotrack/sim/csv_writer.hpp>

#include "common/cli.hpp"
#include "common/experiment.hpp"
#include "common/sight_losses.hpp"
#include "common/tuning.hpp"

using namespace cotrack;
using namespace cotrack_examples;

int main(int argc, char** argv) {
  const Options opt = parse_options(argc, argv, "Tracking a moving target with 1 or 2 quadrotors (thesis 6.4)",
                                    {{"agents", "1 or 2 quadrotors (default 2)"},
                                     {"duration", "simulated seconds (default 60, --short 14)"},
                                     {"speed", "target speed [m/s] (default 0.3)"},
                                     {"burst", "speed of the 2 s dash at 49 s [m/s] (default 1.4)"},
                                     {"filter_noise", "noise_scale of the constant-velocity IKF (default 0.002)"},
                                     {"weight", "perception weight (default 5e3 for 1 agent, 5e4 for 2)"},
                                     {"tail", "out-of-view tail of the planning visibility (default 0.5)"},
                                     {"pull", "weight of the lost-target pull [1/m^2] (default: common/tuning.hpp)"},
                                     {"pull_scale", "scale of the lost-target pull [m] (default: common/tuning.hpp)"},
                                     {"fov", "hard field-of-view rows: half angle [deg], 0 for none (default 45, common/tuning.hpp)"},
                                     {"fov_back_off", "tightening of the field-of-view rows [deg] (default 1)"},
                                     {"fov_axis", "optical, level or optical_and_level (default): the axes of the field-of-view rows"}});
  const int agents = static_cast<int>(opt.number("agents", 2));
  if (agents != 1 && agents != 2) {
    std::fprintf(stderr, "--agents must be 1 or 2\n");
    return 2;
  }
  const double duration = opt.number("duration", opt.short_run ? 14.0 : 60.0);
  const double v = opt.number("speed", 0.3);
  const double burst = opt.number("burst", 1.4);
  const double perception_start = 2.0, move_start = 5.0;

  Experiment e = base_experiment(agents == 1 ? TeamKind::Quadrotor : TeamKind::TwoQuadrotors, opt);
  e.filter = FilterModel::ConstantVelocity;
  e.filter_noise = opt.number("filter_noise", 0.002);
  e.nmpc.perception_weight = opt.number("weight", e.nmpc.perception_weight);
  e.nmpc.lost_target_pull.weight = opt.number("pull", e.nmpc.lost_target_pull.weight);
  e.nmpc.lost_target_pull.scale = opt.number("pull_scale", e.nmpc.lost_target_pull.scale);
  constexpr double deg = std::numbers::pi / 180;
  // base_experiment's rows (examples_fov_rows), changed only where asked.
  FovConstraintSettings& fov = e.nmpc.fov_constraints;
  const double fov_limit = opt.number("fov", fov.half_angle / deg) * deg;
  fov.enabled = fov_limit > 0;
  fov.half_angle = fov_limit;
  fov.back_off = opt.number("fov_back_off", fov.back_off / deg) * deg;
  if (const auto axis = opt.extra.find("fov_axis"); axis != opt.extra.end()) {
    if (axis->second == "optical") fov.axis = FovAxis::optical;
    else if (axis->second == "level") fov.axis = FovAxis::level;
    else if (axis->second == "optical_and_level") fov.axis = FovAxis::optical_and_level;
    else {
      std::fprintf(stderr, "--fov_axis must be optical, level or optical_and_level\n");
      return 2;
    }
  }
  e.scenario.duration = duration;
  e.scenario.perception_start = perception_start;
  // A walk with a change of velocity every 8 s and a 2 s dash at 49 s (the
  // short run: the first two legs).
  e.scenario.target = sim::TargetTrajectory::piecewise_velocity(
      Vec3<double>::Zero(), {{move_start, Vec3<double>(v, 0, 0)},
                             {move_start + 8, Vec3<double>(0, v, 0)},
                             {move_start + 16, Vec3<double>(-v, -0.5 * v, 0)},
                             {move_start + 24, Vec3<double>(-0.5 * v, v, 0)},
                             {move_start + 32, Vec3<double>(v, 0.3 * v, 0)},
                             {move_start + 40, Vec3<double>(0, -v, 0)},
                             {move_start + 44, Vec3<double>(burst, 0, 0)},  // the thesis's rapid acceleration
                             {move_start + 46, Vec3<double>(0, -v, 0)},
                             {move_start + 50, Vec3<double>::Zero()}});
  const std::vector<Vec3<double>> starts = {{0.8, 0.3, kHeight}, {-0.5, -0.9, kHeight}};
  for (int i = 0; i < agents; ++i) {
    e.scenario.agents.push_back(free_agent(starts[static_cast<std::size_t>(i)]));
    e.cameras.push_back(examples_camera());
    e.cameras.back().out_of_view_tail = opt.number("tail", e.cameras.back().out_of_view_tail);
  }

  const std::string file = "track_moving_" + std::to_string(agents) + ".csv";
  std::vector<std::string> cols = {"t", "target_x", "target_y", "target_z", "est_x", "est_y", "est_z",
                                   "trP", "nmpc_trP", "cost_total", "cost_perception", "status", "step_us"};
  for (int i = 0; i < agents; ++i) {
    const std::string a = "a" + std::to_string(i);
    for (const char* c : {"_x", "_y", "_z", "_in_view", "_measured", "_meas_x", "_meas_y", "_meas_z", "_trR"})
      cols.push_back(a + c);
    for (const std::string& c : sim::vector_columns(a + "_gamma", 4, "0123")) cols.push_back(c);
    for (const std::string& c : sim::vector_columns(a + "_rate", 4, "0123")) cols.push_back(c);
    for (const char* c : {"_gamma_min", "_gamma_max", "_rate_min", "_rate_max"}) cols.push_back(a + c);
  }
  const ViewerColumns viewer(cols, e);  // what the replay page needs beyond these (docs/viewer.md)
  sim::CsvWriter csv;
  if (!csv.open(opt.path(file), cols)) {
    std::fprintf(stderr, "cannot write to %s\n", opt.out.c_str());
    return 2;
  }

  double err2 = 0, max_force = 0, max_rate = 0;
  int samples = 0, visible = 0, steps = 0, qp_failed = 0, qp_capped = 0, fov_relaxed = 0;
  double fov_violation_max = 0, fov_angle_max = 0, fov_exceeded_at = -1, tilt_max = 0;
  std::vector<double> step_us;
  SightLosses losses(agents, perception_start);
  const char* plant = run<TeamKind::Quadrotor, TeamKind::TwoQuadrotors>(e, [&](const sim::StepRecord& r) {
    csv.add(r.time).add(r.target_position).add(r.estimate_position).add(r.trace_P).add(r.planned_trace_P);
    csv.add(r.nmpc.cost.total()).add(r.nmpc.cost.perception).add(double(static_cast<int>(r.nmpc.status)));
    csv.add(r.step_us());
    for (int i = 0; i < agents; ++i) {
      const sim::AgentRecord& a = r.agent[static_cast<std::size_t>(i)];
      csv.add(a.position).add(a.in_view ? 1.0 : 0.0).add(a.measurements > 0 ? 1.0 : 0.0).add(a.measurement);
      csv.add(a.trace_R).add(a.forces).add(a.rates);
      csv.add(a.force_min(0)).add(a.force_max(0)).add(a.rate_min(0)).add(a.rate_max(0));
      max_force = std::max(max_force, a.force_violation);
      max_rate = std::max(max_rate, a.rate_violation);
      if (r.time >= perception_start) {
        const Camera& camera = e.cameras[static_cast<std::size_t>(i)];
        const Mat3<double> R = quat_to_rotation<double>(a.attitude.normalized());
        const Vec3<double> ray = r.target_position - (a.position + R * camera.offset);
        const double angle = std::acos(std::clamp((R * camera.mounting.col(2)).dot(ray.normalized()), -1.0, 1.0));
        fov_angle_max = std::max(fov_angle_max, angle);
        if (fov_limit > 0 && angle > fov_limit && fov_exceeded_at < 0) fov_exceeded_at = r.time;
        tilt_max = std::max(tilt_max, std::acos(std::clamp(R(2, 2), -1.0, 1.0)));
      }
    }
    step_us.push_back(r.step_us());
    losses.observe(r);
    qp_failed += r.nmpc.status == NmpcStatus::QpFailed;
    qp_capped += r.nmpc.status == NmpcStatus::QpIterationLimit;
    fov_relaxed += r.nmpc.fov_relaxed || r.nmpc.fov_violation > 0;
    fov_violation_max = std::max(fov_violation_max, r.nmpc.fov_violation);
    viewer.add(csv, r);
    csv.end_row();
    if (r.time >= perception_start) {
      err2 += (r.estimate_position - r.target_position).squaredNorm();
      ++samples;
      visible += r.agents_in_view() > 0 ? 1 : 0;
    }
    ++steps;
  });
  csv.close();
  const int never_regained = losses.never_regained();
  const double regain_max = losses.regain_max_s();
  const double rms = std::sqrt(err2 / std::max(samples, 1));
  const double visible_fraction = double(visible) / std::max(samples, 1);
  std::printf("%d agent(s), %d control periods, plant %s: wrote %s\n", agents, steps, plant, opt.path(file).c_str());

  Summary s;
  s.add("rms_estimate_error_m", rms);
  s.add("visible_fraction", visible_fraction);
  s.add("max_force_violation_N", max_force);
  s.add("max_rate_violation", max_rate);
  s.add("lost_events", losses.lost_events());
  s.add("never_regained", never_regained);
  s.add("regain_max_s", regain_max);
  s.add("first_loss_s", losses.losses().empty() ? -1.0 : losses.losses().front().lost_at);
  s.add("qp_failed", qp_failed);
  s.add("qp_capped", qp_capped);
  s.add("fov_relaxed_steps", fov_relaxed);
  s.add("fov_violation_max", fov_violation_max);
  s.add("fov_angle_max_deg", fov_angle_max / deg);
  s.add("fov_exceeded_s", fov_exceeded_at);
  s.add("tilt_max_deg", tilt_max / deg);
  std::nth_element(step_us.begin(), step_us.begin() + static_cast<std::ptrdiff_t>(step_us.size() / 2), step_us.end());
  s.add("step_us_p50", step_us.empty() ? 0.0 : step_us[step_us.size() / 2]);
  s.expect(visible_fraction >= 0.98, "at least one agent sees the target at least 98 % of the time");
  s.expect(never_regained == 0 && regain_max <= 3, "every loss of sight is regained within 3 s");
  s.expect(max_force <= 1e-9, "rotor forces stay within their bounds");
  s.expect(max_rate <= 1e-9, "rotor force rates stay within their bounds");
  return s.finish(opt);
}
