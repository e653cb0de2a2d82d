#pragma once
// Scheduled external disturbances of the simulated agents: the thesis's
// "dragged away" step in position (section 6.2.2) and an impulsive force
// (a blow of impulse J [N s], which changes the velocity by J / m at once).

#include <algorithm>
#include <vector>

#include "cotrack/math/types.hpp"

namespace cotrack::sim {

/// What a disturbance does to an agent's state.
enum class DisturbanceKind {
  PositionStep,  ///< p ← p + vector [m] (velocity, attitude and rotor forces unchanged)
  ForceImpulse   ///< v ← v + vector / m, vector an impulse [N s] in the world frame
};

/// Name of a DisturbanceKind for logs.
inline const char* to_string(DisturbanceKind k) {
  switch (k) {
    case DisturbanceKind::PositionStep: return "position_step";
    case DisturbanceKind::ForceImpulse: return "force_impulse";
  }
  return "unknown";
}

/// One disturbance of agent `agent` at time `time` [s].
struct Disturbance {
  double time = 0.0;
  int agent = 0;
  DisturbanceKind kind = DisturbanceKind::PositionStep;
  Vec3<double> vector = Vec3<double>::Zero();  ///< [m] or [N s] (world frame), see kind
};

/// Disturbances in time order; each is handed out once, by due().
class DisturbanceSchedule {
 public:
  DisturbanceSchedule() = default;
  /// Sorts `events` by time.
  explicit DisturbanceSchedule(std::vector<Disturbance> events) : events_(std::move(events)) {
    std::stable_sort(events_.begin(), events_.end(),
                     [](const Disturbance& a, const Disturbance& b) { return a.time < b.time; });
  }

  /// Adds one event (keeps the order; events already handed out stay handed out).
  void add(const Disturbance& d) {
    const auto at = std::upper_bound(events_.begin() + static_cast<std::ptrdiff_t>(next_), events_.end(), d,
                                     [](const Disturbance& a, const Disturbance& b) { return a.time < b.time; });
    events_.insert(at, d);
  }

  /// Calls f(d) for every event with time ≤ t not handed out before; returns how many.
  template <class F>
  int due(double t, F&& f) {
    int n = 0;
    while (next_ < events_.size() && events_[next_].time <= t) {
      f(events_[next_]);
      ++next_;
      ++n;
    }
    return n;
  }

  /// All events, in time order.
  const std::vector<Disturbance>& events() const { return events_; }

 private:
  std::vector<Disturbance> events_;
  std::size_t next_ = 0;
};

}  // namespace cotrack::sim
