// The campaign's mission distribution (docs/campaign.md lists it as a table)
// and the dispatch of a mission to its team's loop. Every number is drawn from one RandomSource seeded by (campaign seed, mission
// index), so a mission can be replayed alone with the same pair.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <cotrack/sim/random.hpp>

#include "mission.hpp"
#include "random_walk.hpp"

namespace cotrack_campaign {
namespace {

using cotrack::Vec3;

/// SplitMix64 finaliser: neighbouring (seed, index) pairs give unrelated streams.
std::uint64_t mix(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

double uniform(cotrack::sim::RandomSource& r, double lo, double hi) { return lo + (hi - lo) * r.uniform(); }

/// Required agent-agent separation (DistanceConstraintSettings' default) and
/// obstacle margin, plus what the starts keep on top of them.
constexpr double kAgentDistance = 0.8, kObstacleMargin = 0.3, kStartSlack = 0.3;

}  // namespace

MissionSpec draw_mission(std::uint64_t seed, int index, double duration) {
  cotrack::sim::RandomSource r(mix(mix(seed) + static_cast<std::uint64_t>(index)));
  MissionSpec s;
  s.index = index;
  s.seed = seed;
  s.duration = duration;
  s.team = static_cast<TeamChoice>(std::min(kTeamChoices - 1, static_cast<int>(r.uniform() * kTeamChoices)));
  const int K = team_size(s.team);

  s.static_target = r.uniform() < 0.2;
  if (s.static_target)
    s.target = cotrack::sim::TargetTrajectory::fixed(Vec3<double>::Zero());
  else
    s.target = cotrack_examples::random_walk(r, s.perception_start + uniform(r, 0.0, 1.0), duration,
                                             s.max_target_speed);

  const int n_obstacles = r.uniform() < 0.5 ? 0 : (r.uniform() < 0.5 ? 1 : 2);
  for (int i = 0; i < n_obstacles; ++i) {
    const double a = uniform(r, -std::numbers::pi, std::numbers::pi), d = uniform(r, 2.0, 4.0);
    s.obstacles.push_back({Vec3<double>(d * std::cos(a), d * std::sin(a), uniform(r, 1.0, 3.0)), uniform(r, 0.2, 0.5)});
  }

  // Starts around the target, apart from each other and clear of the obstacles
  // (redrawn until they are; the ring's radius leaves room for four agents).
  s.agents.resize(static_cast<std::size_t>(K));
  for (int attempt = 0;; ++attempt) {
    const double phase = uniform(r, -std::numbers::pi, std::numbers::pi);
    for (int i = 0; i < K; ++i) {
      AgentDraw& a = s.agents[static_cast<std::size_t>(i)];
      a.height_reference = uniform(r, 1.5, 3.0);
      const double radius = K == 1 ? uniform(r, 0.0, 1.0) : uniform(r, 0.7, 1.5);
      const double angle = phase + 2 * std::numbers::pi * i / K + uniform(r, -0.3, 0.3);
      a.start = Vec3<double>(radius * std::cos(angle), radius * std::sin(angle),
                             a.height_reference + uniform(r, -0.3, 0.3));
    }
    bool clear = true;
    for (int i = 0; i < K; ++i) {
      const Vec3<double>& p = s.agents[static_cast<std::size_t>(i)].start;
      for (int j = i + 1; j < K; ++j)
        clear = clear && (p - s.agents[static_cast<std::size_t>(j)].start).norm() >= kAgentDistance + kStartSlack;
      for (const cotrack::SphereObstacle& o : s.obstacles)
        clear = clear && (p - o.center).norm() >= o.radius + kObstacleMargin + kStartSlack;
    }
    if (clear) break;
    if (attempt > 1000) throw std::logic_error("draw_mission: no clear start found");
  }

  for (AgentDraw& a : s.agents) {
    a.mass_scale = uniform(r, 0.8, 1.2);
    for (int i = 0; i < 3; ++i) a.inertia_scale(i) = uniform(r, 0.8, 1.2);
    for (double& f : a.thrust_scale) f = uniform(r, 0.8, 1.2);
    a.drag_scale = uniform(r, 0.8, 1.2);
    a.rotor_time_constant = uniform(r, 0.0, 0.04);
    a.latency = uniform(r, 0.0, 0.1);
    a.dropout = uniform(r, 0.0, 0.3);
  }
  const double wind = uniform(r, 0.0, 1.5), wind_heading = uniform(r, -std::numbers::pi, std::numbers::pi);
  s.wind = Vec3<double>(wind * std::cos(wind_heading), wind * std::sin(wind_heading), uniform(r, -0.2, 0.2));
  s.position_noise = uniform(r, 0.0, 0.03);
  s.velocity_noise = uniform(r, 0.0, 0.05);
  s.attitude_noise = uniform(r, 0.0, 0.01);
  s.outlier_probability = uniform(r, 0.0, 0.02);

  // 0-3 bad inputs at random steps after the first, when the NMPC has a plan to fall back on.
  const int steps = static_cast<int>(std::lround(duration / kControlPeriod));
  const int n_bad = std::min(3, static_cast<int>(r.uniform() * 4));
  for (int i = 0; i < n_bad && steps > 2; ++i) {
    const int step = 1 + static_cast<int>(r.uniform() * (steps - 2));
    const auto kind = static_cast<Injection>(std::min(kInjectionKinds - 1, static_cast<int>(r.uniform() * kInjectionKinds)));
    // One bad input per step, so that the status it must get is unambiguous.
    if (std::none_of(s.injections.begin(), s.injections.end(), [&](const auto& b) { return b.first == step; }))
      s.injections.emplace_back(step, kind);
  }
  std::sort(s.injections.begin(), s.injections.end());
  return s;
}

void make_nominal(MissionSpec& spec, unsigned groups) {
  for (AgentDraw& a : spec.agents) {
    if (groups & kNominalScales) {
      a.mass_scale = 1.0;
      a.inertia_scale.setOnes();
      a.thrust_scale.fill(1.0);
      a.drag_scale = 1.0;
    }
    if (groups & kNominalLag) a.rotor_time_constant = 0.0;
    if (groups & kNominalSensors) a.latency = a.dropout = 0.0;
  }
  if (groups & kNominalWind) spec.wind.setZero();
  if (groups & kNominalSensors)
    spec.position_noise = spec.velocity_noise = spec.attitude_noise = spec.outlier_probability = 0.0;
  if (groups & kNominalInjections) spec.injections.clear();
}

MissionResult fly_mission(const MissionSpec& spec) {
  MissionResult r;
  switch (spec.team) {
    case TeamChoice::OneQuadrotor: r = detail::fly_one_quadrotor(spec); break;
    case TeamChoice::TwoQuadrotors: r = detail::fly_two_quadrotors(spec); break;
    case TeamChoice::FourQuadrotors: r = detail::fly_four_quadrotors(spec); break;
    case TeamChoice::QuadHex: r = detail::fly_quad_hex(spec); break;
  }
  // What was drawn, for finding what failing missions have in common.
  r.max_target_speed = spec.max_target_speed;
  r.static_target = spec.static_target ? 1 : 0;
  r.wind_force = spec.wind.norm();
  r.outlier_probability = spec.outlier_probability;
  r.position_noise = spec.position_noise;
  r.obstacles = static_cast<int>(spec.obstacles.size());
  r.mass_scale_min = 1e9;
  for (const AgentDraw& a : spec.agents) {
    r.latency_max = std::max(r.latency_max, a.latency);
    r.dropout_max = std::max(r.dropout_max, a.dropout);
    r.mass_scale_min = std::min(r.mass_scale_min, a.mass_scale);
    r.mass_scale_max = std::max(r.mass_scale_max, a.mass_scale);
    r.rotor_time_constant_max = std::max(r.rotor_time_constant_max, a.rotor_time_constant);
  }
  return r;
}

}  // namespace cotrack_campaign
