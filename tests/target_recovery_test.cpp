// Regaining a lost target (docs/target_recovery.md), in closed loop with the
// examples' tuning (examples/common/tuning.hpp: weights, cameras with the
// out-of-view tail kOutOfViewTail) and RK4 plant:
// - two quadrotors settle over a static target; at t0 the target jumps 3 m
//   along x, out of quadrotor 1's field of view and inside quadrotor 0's;
// - quadrotor 0 keeps it in view and the filter follows it to its new place;
// - quadrotor 1 regains sight within 3 s of every loss after the jump (losses
//   and regains as track_moving counts them, examples/common/sight_losses.hpp),
//   and flies back: it sees the target throughout the last kSettled seconds
//   and ends within 2 m of it, horizontally. Without the lost-target pull
//   (NmpcSettings::lost_target_pull) it hovered about 9 m away and only
//   glimpsed the target by tilting its camera, each glimpse later than the
//   last; without the out-of-view tail too, it lost the target for good.
// - a lone quadrotor whose target dashes out of its view finds it again
//   (every loss regained within 3 s), staying above 1 m and within 60° of level;
// - with the pull off, the same target is lost for good, and it does not bring
//   the quadrotor down: while the constant-velocity filter's estimate runs on
//   and its covariance grows, the quadrotor stays above 1 m and within 60° of
//   level (NmpcSettings::perception_trace_limit; without it the perception
//   term's pull, which grows like P², tilts the quadrotor until it falls).
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/sim/closed_loop.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPC used here is compiled once, in instances/
#include "sight_losses.hpp"
#include "tuning.hpp"

using namespace cotrack;
using namespace cotrack::sim;
using V3 = Vec3<double>;
using Pair = instances::TwoQuadrotors;
using Solo = instances::OneQuadrotor;

namespace {

constexpr double kJumpAt = 4.0;         // t0 [s]
constexpr double kWindow = 8.0;         // the run lasts t0 + kWindow + kRegainBound [s]
constexpr double kSettled = 5.0;        // quadrotor 1 sees the target throughout the last kSettled [s]
constexpr double kRegainBound = 3.0;    // issue 21's bound [s]
const V3 kJump(3.0, 0, 0);              // [m]

void regains_after_a_jump_out_of_view() {
  Pair team(presets::thesis_quadrotor(), presets::thesis_quadrotor());
  for (Camera& c : team.cameras) c = cotrack_examples::pinhole_camera();
  Scenario s;
  s.duration = kJumpAt + kWindow + kRegainBound;
  s.perception_start = 0.5;
  s.target = TargetTrajectory::scripted([](double t) { return t < kJumpAt ? V3::Zero() : kJump; });
  s.agents = {cotrack_examples::free_agent(V3(1.2, 0.3, cotrack_examples::kHeight)),
              cotrack_examples::free_agent(V3(-1.2, -0.3, cotrack_examples::kHeight))};
  const ConstantPosition target_model{.noise_scale = cotrack_examples::kTargetNoise};
  ClosedLoop<Pair, ConstantPosition> loop(team, target_model, target_model, s, cotrack_examples::nmpc_settings(2));

  cotrack_examples::SightLosses losses(2, kJumpAt);
  bool both_before = true, first_keeps_it = true, second_settled = true;
  StepRecord last;
  loop.run([&](const StepRecord& r) {
    losses.observe(r);
    if (r.time >= kJumpAt - 1 && r.time < kJumpAt) both_before = both_before && r.agents_in_view() == 2;
    if (r.time >= kJumpAt) first_keeps_it = first_keeps_it && r.agent[0].in_view;
    if (r.time >= s.duration - kSettled) second_settled = second_settled && r.agent[1].in_view;
    last = r;
  });
  CHECK(both_before);  // settled: both see the target in the second before the jump
  CHECK(first_keeps_it);   // quadrotor 0 never loses it
  CHECK((last.estimate_position - kJump).norm() < 0.1);

  bool lost_at_jump = false;
  for (const auto& l : losses.losses()) {
    std::printf("quadrotor %d lost the target at %.2f s, regained after %.2f s (< 0: never)\n", l.agent, l.lost_at,
                l.regain_s);
    CHECK(l.agent == 1);
    lost_at_jump = lost_at_jump || l.lost_at < kJumpAt + 0.1;
    CHECK(l.regain_s >= 0 && l.regain_s <= kRegainBound);
  }
  CHECK(lost_at_jump);  // the jump takes the target out of quadrotor 1's view
  const double end_distance = (last.agent[1].position - last.target_position).head<2>().norm();
  std::printf("quadrotor 1 ends %.1f m from the target (horizontally)\n", end_distance);
  CHECK(second_settled);      // back over the target, not glimpsing it
  CHECK(end_distance < 2.0);
}

// Tilt of the body z axis from the world z axis [deg].
double tilt_deg(const Vec4<double>& q) {
  const double c = 1 - 2 * (q(1) * q(1) + q(2) * q(2));
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180 / M_PI;
}

/// A lone quadrotor whose target dashes out of its view, with the examples'
/// tuning and the lost-target pull as given.
void a_target_dashes_out_of_a_lone_quadrotors_view(const LostTargetPull& pull) {
  constexpr double kDashAt = 4.0, kDashSpeed = 2.0, kDashFor = 3.0;  // [s], [m/s], [s]
  Solo team(presets::thesis_quadrotor());
  team.cameras[0] = cotrack_examples::pinhole_camera();
  Scenario s;
  s.duration = 25;
  s.perception_start = 0.5;
  s.target = TargetTrajectory::scripted([&](double t) {
    const double d = kDashSpeed * std::clamp(t - kDashAt, 0.0, kDashFor);
    return V3(d, 0.5 * d, 0);
  });
  s.agents = {cotrack_examples::free_agent(V3(0.3, 0.2, cotrack_examples::kHeight))};
  const ConstantPosition nmpc_target{.noise_scale = cotrack_examples::kTargetNoise};
  NmpcSettings settings = cotrack_examples::nmpc_settings(1);
  settings.lost_target_pull = pull;
  ClosedLoop<Solo, ConstantPosition, ConstantVelocity> loop(team, nmpc_target, ConstantVelocity{.noise_scale = 0.002},
                                                            s, settings);
  cotrack_examples::SightLosses losses(1, s.perception_start);
  double lowest = 1e9, steepest = 0, last_seen = 0, largest_trace = 0;
  loop.run([&](const StepRecord& r) {
    losses.observe(r);
    if (r.agent[0].in_view) last_seen = r.time;
    lowest = std::min(lowest, r.agent[0].position.z());
    steepest = std::max(steepest, tilt_deg(r.agent[0].attitude));
    largest_trace = std::max(largest_trace, r.estimate_covariance.trace());
  });
  const bool pulled = pull.weight > 0;
  std::printf("lone quadrotor, pull %s: %d losses, longest regain %.2f s; target last seen at %.2f s, filter's "
              "largest tr P %.3g m^2; lowest %.2f m, steepest tilt %.1f deg\n",
              pulled ? "on" : "off", losses.lost_events(), losses.regain_max_s(), last_seen, largest_trace, lowest,
              steepest);
  CHECK(losses.lost_events() >= 1);  // the dash takes the target out of view
  if (pulled) {
    for (const auto& l : losses.losses()) CHECK(l.regain_s >= 0 && l.regain_s <= kRegainBound);
  } else {
    CHECK(last_seen < s.duration - 10);  // lost for good
    CHECK(largest_trace > 1.0);          // and the estimate becomes very uncertain
  }
  CHECK(lowest > 1.0);
  CHECK(steepest < 60);
}

}  // namespace

int main() {
  regains_after_a_jump_out_of_view();
  a_target_dashes_out_of_a_lone_quadrotors_view(cotrack_examples::nmpc_settings(1).lost_target_pull);
  a_target_dashes_out_of_a_lone_quadrotors_view(LostTargetPull{});
  return cotrack_test::report("target_recovery");
}
