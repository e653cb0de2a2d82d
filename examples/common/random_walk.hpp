#pragma once
// The random target walk of track_random and of the mission campaign
// (tools/campaign): horizontal, from the origin, in segments of 1-4 s, each
// (uniform unless said) a stop (25 %), a walk at 0.1-1 m/s turning by
// N(0, 1 rad) (55 %), or a dash at 1.2-2 m/s in any direction for 0.5-2 s (20 %).

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include <cotrack/sim/random.hpp>
#include <cotrack/sim/target_trajectory.hpp>

namespace cotrack_examples {

/// A random walk starting at `start` [s], with segments drawn from `r` until
/// `duration` [s]; `max_speed` gets the fastest segment's speed [m/s].
inline cotrack::sim::TargetTrajectory random_walk(cotrack::sim::RandomSource& r, double start, double duration,
                                                  double& max_speed) {
  const auto uniform = [&r](double lo, double hi) { return lo + (hi - lo) * r.uniform(); };
  std::vector<cotrack::sim::VelocitySegment> segments;
  double t = start, heading = uniform(-std::numbers::pi, std::numbers::pi);
  max_speed = 0;
  while (t < duration) {
    const double kind = r.uniform();
    double speed = 0, length = uniform(1.0, 4.0);
    if (kind < 0.25) {
      speed = 0;  // a stop
    } else if (kind < 0.8) {
      speed = uniform(0.1, 1.0);  // a walk, turning by about a radian
      heading += r.normal();
    } else {
      speed = uniform(1.2, 2.0);  // a dash, in any direction
      heading = uniform(-std::numbers::pi, std::numbers::pi);
      length = uniform(0.5, 2.0);
    }
    segments.push_back({t, cotrack::Vec3<double>(speed * std::cos(heading), speed * std::sin(heading), 0)});
    max_speed = std::max(max_speed, speed);
    t += length;
  }
  return cotrack::sim::TargetTrajectory::piecewise_velocity(cotrack::Vec3<double>::Zero(), std::move(segments));
}

}  // namespace cotrack_examples
