#pragma once
// Soft collision avoidance (thesis eq. 4.34 as a cost): hinge residuals on the
// distance between every pair of agents and from each agent to every obstacle,
// zero while the distance exceeds the safety distance. Also the obstacle set
// that the avoidance cost and the hard distance rows share.

#include <cmath>
#include <cstddef>
#include <tuple>
#include <vector>

#include "cotrack/nmpc/settings.hpp"
#include "cotrack/ocp/costs.hpp"
#include "cotrack/ocp/tracking/workspace.hpp"

namespace cotrack::tracking {

/// Static spherical obstacles, with a capacity fixed at construction.
struct ObstacleSet {
  std::vector<SphereObstacle> items;  ///< capacity entries; the first `count` are live
  int count = 0;

  explicit ObstacleSet(int capacity) : items(static_cast<std::size_t>(capacity), SphereObstacle{}) {}
  int capacity() const { return static_cast<int>(items.size()); }
  const SphereObstacle& operator[](int o) const { return items[static_cast<std::size_t>(o)]; }

  /// Replaces the obstacles; false, and nothing changed, if too many or if a
  /// centre is not finite or a radius not finite and non-negative.
  bool set(const SphereObstacle* obstacles, int n) {
    if (n < 0 || n > capacity()) return false;
    for (int i = 0; i < n; ++i)
      if (!obstacles[i].center.allFinite() || !(obstacles[i].radius >= 0) || !std::isfinite(obstacles[i].radius))
        return false;
    for (int i = 0; i < capacity(); ++i) items[static_cast<std::size_t>(i)] = i < n ? obstacles[i] : SphereObstacle{};
    count = n;
    return true;
  }
};

/// Writes node k's avoidance rows from row `row` on: one per agent pair (I < J),
/// then one per agent and obstacle slot (zero for unused slots).
template <class L>
void avoidance_rows(const AvoidanceSettings& avoidance, const ObstacleSet& obstacles, Workspace<L>& w, int k,
                    int row) {
  const double sw = std::sqrt(avoidance.weight);
  auto position = [&](auto I) { return agent_position<L, I>(w.x[k]); };
  L::Team::for_each_agent([&](auto I) {
    L::Team::for_each_agent([&](auto J) {
      if constexpr (J > I) {
        Vec3<double> grad;
        const double hinge = hinge_distance(position(I), position(J), avoidance.agent_distance, &grad);
        w.coupling_r(row) = sw * hinge;
        std::get<I>(w.agents).coupling_z.template block<1, 3>(row, 0) = sw * grad.transpose();
        std::get<J>(w.agents).coupling_z.template block<1, 3>(row, 0) = -sw * grad.transpose();
        ++row;
      }
    });
  });
  L::Team::for_each_agent([&](auto I) {
    for (int o = 0; o < obstacles.capacity(); ++o) {
      const SphereObstacle& obs = obstacles[o];
      Vec3<double> grad = Vec3<double>::Zero();
      const double hinge = o < obstacles.count
                               ? hinge_distance(position(I), obs.center, obs.radius + avoidance.obstacle_margin, &grad)
                               : 0.0;
      w.coupling_r(row) = sw * hinge;
      std::get<I>(w.agents).coupling_z.template block<1, 3>(row, 0) = sw * grad.transpose();
      ++row;
    }
  });
}

}  // namespace cotrack::tracking
