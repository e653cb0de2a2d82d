#pragma once
// Hard minimum-distance constraints (thesis eq. 4.34) between agents and from
// the obstacles, linearised at the plan and condensed into QP rows after the
// rotor-force rows, every row softened by one slack s (cost ρs + ½ρs²;
// soft_rows.hpp).
// Row (k, c) is nᵀ Γ_a,p(k, ·) - nᵀ Γ_b,p(k, ·) for a pair, nᵀ Γ_a,p(k, ·) for
// an obstacle, with n the unit normal of the distance at the plan.

#include <algorithm>
#include <cstddef>
#include <limits>
#include <tuple>
#include <vector>

#include "cotrack/ocp/distance_constraints.hpp"
#include "cotrack/ocp/tracking/avoidance_cost.hpp"
#include "cotrack/ocp/tracking/soft_rows.hpp"
#include "cotrack/ocp/tracking/workspace.hpp"

namespace cotrack::tracking {

/// The distance rows of one linearisation (none when the constraints are off).
template <class L>
class DistanceRows {
 public:
  static constexpr int N = L::horizon, nu = L::nu;

  /// Rows per node: every agent pair and every agent-obstacle slot, or 0 if disabled.
  static int rows_per_node(bool enabled, int max_obstacles) {
    return enabled ? L::K * (L::K - 1) / 2 + L::K * max_obstacles : 0;
  }

  /// The rows from QP row `first` on, softened by QP variable `slack`.
  DistanceRows(bool enabled, int max_obstacles, int first, int slack)
      : per_node_(rows_per_node(enabled, max_obstacles)), block_{first, N * per_node_, slack},
        lin_(static_cast<std::size_t>(N * per_node_), DistanceLinearization{}) {}

  /// Rows per node (0: constraints off).
  int per_node() const { return per_node_; }
  /// Rows in all (N nodes).
  int rows() const { return N * per_node_; }
  /// Where the rows and their slack are in the QP.
  const SoftRowBlock& block() const { return block_; }

  /// Writes the rows linearised at the plan of w.
  void build(const Workspace<L>& w, const ObstacleSet& obstacles, Eigen::MatrixXd& A) {
    block_.clear(A);
    auto rows = block_.rows(A);
    for (int k = 1; k <= N; ++k) {
      const int row0 = (k - 1) * per_node_;
      int c = 0;
      auto add_agent = [&](auto I, int row, const Vec3<double>& n) {
        using A = typename L::template Agent<decltype(I)::value>;
        constexpr int off = L::template u_offset<I>;
        const auto& a = std::get<I>(w.agents);
        for (int j = 0; j < k; ++j)
          rows.template block<1, A::nu>(row, j * nu + off).noalias() +=
              n.transpose() * a.condensing.gamma(k, j).template middleRows<3>(A::ip);
      };
      L::Team::for_each_agent([&](auto I) {
        L::Team::for_each_agent([&](auto J) {
          if constexpr (J > I) {
            DistanceLinearization& lin = lin_[static_cast<std::size_t>(row0 + c)];
            lin = linearize_distance(agent_position<L, I>(w.x[k]), agent_position<L, J>(w.x[k]));
            add_agent(I, row0 + c, lin.normal);
            add_agent(J, row0 + c, Vec3<double>(-lin.normal));
            ++c;
          }
        });
      });
      L::Team::for_each_agent([&](auto I) {
        for (int o = 0; o < obstacles.capacity(); ++o, ++c) {
          DistanceLinearization& lin = lin_[static_cast<std::size_t>(row0 + c)];
          lin = linearize_distance(agent_position<L, I>(w.x[k]), obstacles[o].center);
          if (o < obstacles.count) add_agent(I, row0 + c, lin.normal);
        }
      });
    }
  }

  /// Lower bounds of the rows for the measured state (along w's zero-input
  /// prediction z): d_req - d - nᵀ(z_a - z_b), with d_req = d_min plus the
  /// tightening for the measured closing speed (DistanceConstraintSettings), or for agents
  /// already closer the recovery ramp (DistanceConstraintSettings): demanding
  /// d_min at once from inside makes the QP plan bang-bang separations that
  /// overshoot by metres. A row that asks more than the rate bounds can give is
  /// relaxed to half the most they can give (never below 0, "no closer than the
  /// current prediction", SoftRowBlock::relax_out_of_reach). Whatever remains
  /// infeasible goes into the slack. Returns whether any row was relaxed.
  bool bounds(const DistanceConstraintSettings& dc, const Workspace<L>& w, const ObstacleSet& obstacles, double h,
              const Eigen::MatrixXd& A, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub, Eigen::VectorXd& lbA,
              Eigen::VectorXd& ubA) const {
    const int first = block_.first;
    constexpr double inf = std::numeric_limits<double>::infinity();
    auto z_position = [&](auto I, int k) {
      return Vec3<double>(std::get<I>(w.agents).z[k].template segment<3>(L::template Agent<decltype(I)::value>::ip));
    };
    auto measured = [&](auto I) { return Vec3<double>(agent_position<L, I>(w.x[0]) + z_position(I, 0)); };
    auto measured_velocity = [&](auto I) {
      using A = typename L::template Agent<decltype(I)::value>;
      return Vec3<double>(w.x[0].template segment<3>(L::template x_offset<I> + A::iv) +
                          std::get<I>(w.agents).z[0].template segment<3>(A::iv));
    };
    // The speed at which a point at `from` with velocity v closes on `to` [m/s].
    auto closing_speed = [](const Vec3<double>& from, const Vec3<double>& to, const Vec3<double>& v) {
      const Vec3<double> d = to - from;
      const double n = d.norm();
      return n > 0 ? d.dot(v) / n : 0.0;
    };
    // What node k may ask: the full distance, or from inside it the current gap
    // opened from rest with the recovery acceleration up to the recovery speed.
    const double ramp_time = dc.recovery_speed / dc.recovery_acceleration;
    auto required = [&](double full, double now, int k) {
      const double t = k * h;
      const double opened = t < ramp_time ? 0.5 * dc.recovery_acceleration * t * t
                                          : dc.recovery_speed * (t - 0.5 * ramp_time);
      return now >= full ? full : std::min(full, now + opened);
    };
    for (int k = 1; k <= N; ++k) {
      const int row0 = (k - 1) * per_node_;
      int c = 0;
      L::Team::for_each_agent([&](auto I) {
        L::Team::for_each_agent([&](auto J) {
          if constexpr (J > I) {
            const DistanceLinearization& lin = lin_[static_cast<std::size_t>(row0 + c)];
            const double closing = closing_speed(measured(I), measured(J), measured_velocity(I) - measured_velocity(J));
            const double gap = required(dc.planned_agent_distance(closing), (measured(I) - measured(J)).norm(), k);
            lbA(first + row0 + c) = gap - lin.distance - lin.normal.dot(z_position(I, k) - z_position(J, k));
            ++c;
          }
        });
      });
      L::Team::for_each_agent([&](auto I) {
        for (int o = 0; o < obstacles.capacity(); ++o, ++c) {
          const DistanceLinearization& lin = lin_[static_cast<std::size_t>(row0 + c)];
          if (o >= obstacles.count) {
            lbA(first + row0 + c) = -inf;
            continue;
          }
          const SphereObstacle& obstacle = obstacles[o];
          const double closing = closing_speed(measured(I), obstacle.center, measured_velocity(I));
          const double gap =
              required(obstacle.radius + dc.planned_obstacle_margin(closing), (measured(I) - obstacle.center).norm(), k);
          lbA(first + row0 + c) = gap - lin.distance - lin.normal.dot(z_position(I, k));
        }
      });
    }
    return block_.relax_out_of_reach(L::num_variables, A, lb, ub, lbA, ubA);
  }

 private:
  int per_node_;
  SoftRowBlock block_;
  std::vector<DistanceLinearization> lin_;  // per row, at the plan
};

}  // namespace cotrack::tracking
