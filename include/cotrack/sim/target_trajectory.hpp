#pragma once
// The true motion of the tracked target in a simulation (world frame, SI):
// static, piecewise-constant velocity (the thesis's joystick-driven tag, section
// 6.1 and 6.4), or scripted by any function of time.

#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>
#include <vector>

#include "cotrack/math/types.hpp"

namespace cotrack::sim {

/// From `start` [s] on, the target moves with `velocity` [m/s] (until the next segment).
struct VelocitySegment {
  double start = 0.0;
  Vec3<double> velocity = Vec3<double>::Zero();
};

/// Ground-truth target position p(t) and velocity ṗ(t).
class TargetTrajectory {
 public:
  /// At rest at `position` (the default: at the origin).
  TargetTrajectory() = default;

  /// At rest at `position` [m].
  static TargetTrajectory fixed(const Vec3<double>& position) {
    TargetTrajectory t;
    t.origin_ = position;
    return t;
  }

  /// Starts at `position` at t = 0 and moves with the velocity of the latest
  /// segment whose start ≤ t (at rest before the first); the position is
  /// continuous, the velocity jumps. Segments are sorted by start time here.
  static TargetTrajectory piecewise_velocity(const Vec3<double>& position, std::vector<VelocitySegment> segments) {
    TargetTrajectory t;
    t.origin_ = position;
    std::sort(segments.begin(), segments.end(),
              [](const VelocitySegment& a, const VelocitySegment& b) { return a.start < b.start; });
    t.segments_ = std::move(segments);
    return t;
  }

  /// p(t) = position(t) for a user function [m]; the velocity is its central
  /// difference with a 1 ms step.
  static TargetTrajectory scripted(std::function<Vec3<double>(double)> position) {
    TargetTrajectory t;
    t.script_ = std::move(position);
    return t;
  }

  /// True position at time t [m].
  Vec3<double> position(double t) const {
    if (script_) return script_(t);
    Vec3<double> p = origin_;
    for (std::size_t i = 0; i < segments_.size(); ++i) {
      const double begin = segments_[i].start;
      if (t <= begin) break;
      const double end = i + 1 < segments_.size() ? std::min(t, segments_[i + 1].start) : t;
      p += segments_[i].velocity * (end - begin);
    }
    return p;
  }

  /// True velocity at time t [m/s] (right-continuous at a velocity change).
  Vec3<double> velocity(double t) const {
    if (script_) {
      constexpr double h = 1e-3;
      return (script_(t + h) - script_(t - h)) / (2 * h);
    }
    Vec3<double> v = Vec3<double>::Zero();
    for (const VelocitySegment& s : segments_)
      if (t >= s.start) v = s.velocity;
    return v;
  }

 private:
  Vec3<double> origin_ = Vec3<double>::Zero();
  std::vector<VelocitySegment> segments_;
  std::function<Vec3<double>(double)> script_;
};

}  // namespace cotrack::sim
