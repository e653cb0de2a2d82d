#pragma once
// Hard minimum-distance constraints (thesis eq. 4.34) between agents and from
// the obstacles, linearised at the plan and condensed into QP rows after the
// rotor-force rows, every row softened by one slack s (cost ρs + ½ρs²).
// Row (k, c) is nᵀ Γ_a,p(k, ·) - nᵀ Γ_b,p(k, ·) for a pair, nᵀ Γ_a,p(k, ·) for
// an obstacle, with n the unit normal of the distance at the plan.

#include <algorithm>
#include <cstddef>
#include <limits>
#include <tuple>
#include <vector>

#include "cotrack/ocp/distance_constraints.hpp"
#include "cotrack/ocp/tracking/avoidance_cost.hpp"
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

  DistanceRows(bool enabled, int max_obstacles)
      : per_node_(rows_per_node(enabled, max_obstacles)),
        lin_(static_cast<std::size_t>(N * per_node_), DistanceLinearization{}) {}

  /// Rows per node (0: constraints off).
  int per_node() const { return per_node_; }
  /// Rows in all (N nodes).
  int rows() const { return N * per_node_; }

  /// Writes the rows (the bottom rows() rows of A, slack column num_variables)
  /// linearised at the plan of w.
  void build(const Workspace<L>& w, const ObstacleSet& obstacles, Eigen::MatrixXd& A) {
    auto rows = A.bottomRows(N * per_node_);
    rows.setZero();
    rows.col(L::num_variables).setOnes();  // every row softened by the one slack s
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
  /// current prediction"). Whatever remains infeasible goes into the slack.
  /// `first` is the rows' first index in A. Returns whether any row was relaxed.
  bool bounds(const DistanceConstraintSettings& dc, const Workspace<L>& w, const ObstacleSet& obstacles, double h,
              int first, const Eigen::MatrixXd& A, const Eigen::VectorXd& lb, const Eigen::VectorXd& ub,
              Eigen::VectorXd& lbA, Eigen::VectorXd& ubA) const {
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
    bool relaxed = false;
    for (int r = first; r < A.rows(); ++r) {
      ubA(r) = inf;
      if (!std::isfinite(lbA(r))) continue;
      // Range of the row over the box lb ≤ Δu ≤ ub (without the slack).
      const auto row = A.row(r).head(L::num_variables);
      const double reach_hi =
          row.cwiseMax(0.0).dot(ub.head(L::num_variables)) + row.cwiseMin(0.0).dot(lb.head(L::num_variables));
      if (lbA(r) > reach_hi) {
        lbA(r) = std::max(0.0, 0.5 * reach_hi);
        relaxed = true;
      }
    }
    return relaxed;
  }

  /// Drops every row (lower bounds to -inf): the last resort when the QP with
  /// them is infeasible even with the slack.
  void drop(Eigen::VectorXd& lbA) const {
    lbA.tail(N * per_node_).setConstant(-std::numeric_limits<double>::infinity());
  }

 private:
  int per_node_;
  std::vector<DistanceLinearization> lin_;  // per row, at the plan
};

}  // namespace cotrack::tracking
