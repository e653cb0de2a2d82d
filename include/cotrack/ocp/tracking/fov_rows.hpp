#pragma once
// Hard field-of-view rows (ocp/fov_constraints.hpp): for every selected agent
// at every node k = 1..N, cos α_k ≥ cos θ linearised at the plan and condensed
// into a QP row on Δu, softened by the rows' own slack s (cost ρs + ½ρs²;
// soft_rows.hpp). Row (k, agent, axis) is gᵀ Γ_pose(k, ·), g = ∇cos α with
// respect to the agent's pose (p, q) at the plan and Γ_pose its pose rows of
// the condensed sensitivities; α is measured from the optical axis, the level
// axis, or each (FovConstraintSettings::axis: two rows per agent and node).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <tuple>
#include <vector>

#include "cotrack/ocp/fov_constraints.hpp"
#include "cotrack/ocp/tracking/soft_rows.hpp"
#include "cotrack/ocp/tracking/workspace.hpp"

namespace cotrack::tracking {

/// The field-of-view rows of one linearisation (none when the constraints are off).
template <class L>
class FovRows {
 public:
  static constexpr int N = L::horizon, nu = L::nu, K = L::K;

  /// The rows of the agents `settings` selects (none if it is disabled), from
  /// QP row `first` on, softened by QP variable `slack`.
  FovRows(const FovConstraintSettings& settings, int first, int slack)
      : slot_(slots(settings)) {
    if (settings.axis == FovAxis::optical_and_level) {
      axes_ = {FovAxis::optical, FovAxis::level};
      num_axes_ = 2;
    } else {
      axes_ = {settings.axis, settings.axis};
      num_axes_ = 1;
    }
    per_node_ =
        num_axes_ * static_cast<int>(std::count_if(slot_.begin(), slot_.end(), [](int s) { return s >= 0; }));
    block_ = SoftRowBlock{first, N * per_node_, slack};
    lin_.assign(static_cast<std::size_t>(block_.count), FovLinearization{});
  }

  /// Rows per node: the selected agents times the axes (0: constraints off).
  int per_node() const { return per_node_; }
  /// Rows in all (N nodes).
  int rows() const { return block_.count; }
  /// Where the rows and their slack are in the QP.
  const SoftRowBlock& block() const { return block_; }

  /// Writes the rows linearised at the plan of w, for the team's cameras and
  /// the target predicted at the nodes (world [m]).
  void build(const Workspace<L>& w, const typename L::Team& team, const typename L::TargetPrediction& target,
             Eigen::MatrixXd& A) {
    block_.clear(A);
    auto rows = block_.rows(A);
    for_each_row([&](auto I, int k, int row, FovAxis axis) {
      using Ag = typename L::template Agent<decltype(I)::value>;
      constexpr int off = L::template u_offset<I>;
      FovLinearization& lin = lin_[static_cast<std::size_t>(row)];
      const auto xa = w.x[k].template segment<Ag::nx>(L::template x_offset<I>);
      lin = linearize_fov(team.cameras[I], Vec3<double>(xa.template segment<3>(Ag::ip)),
                          Vec4<double>(xa.template segment<4>(Ag::iq)), Vec3<double>(target.col(k)), axis);
      if (!lin.valid) return;
      const auto& a = std::get<I>(w.agents);
      for (int j = 0; j < k; ++j) {
        const auto& gamma = a.condensing.gamma(k, j);
        auto r = rows.template block<1, Ag::nu>(row, j * nu + off);
        r.noalias() = lin.gradient.template head<3>().transpose() * gamma.template middleRows<3>(Ag::ip);
        r.noalias() += lin.gradient.template tail<4>().transpose() * gamma.template middleRows<4>(Ag::iq);
      }
    });
  }

  /// Lower bounds of the rows for the measured state (along w's zero-input
  /// prediction z): cos α_req - cos α - gᵀ z_pose. α_req is the planned half
  /// angle, or for a target already outside it at node 0 the recovery ramp
  /// (FovConstraintSettings::recovery_rate), or for a plan outside it at node k
  /// the trust region (max_correction), whichever asks least. Rows out of reach of the rate
  /// bounds are relaxed (SoftRowBlock::relax_out_of_reach); a degenerate
  /// geometry leaves its row out. Returns whether any row was relaxed.
  bool bounds(const FovConstraintSettings& fc, const Workspace<L>& w, const typename L::Team& team,
              const typename L::TargetPrediction& target, double h, const Eigen::MatrixXd& A,
              const Eigen::VectorXd& lb, const Eigen::VectorXd& ub, Eigen::VectorXd& lbA,
              Eigen::VectorXd& ubA) const {
    const double planned = fc.planned_half_angle();
    for_each_row([&](auto I, int k, int row, FovAxis axis) {
      using Ag = typename L::template Agent<decltype(I)::value>;
      const FovLinearization& lin = lin_[static_cast<std::size_t>(row)];
      double& bound = lbA(block_.first + row);
      if (!lin.valid) {
        bound = -std::numeric_limits<double>::infinity();
        return;
      }
      // The measured angle (node 0 of the plan plus the prediction's change z_0).
      const auto& a = std::get<I>(w.agents);
      const auto x0 = w.x[0].template segment<Ag::nx>(L::template x_offset<I>);
      const Vec3<double> p0 = x0.template segment<3>(Ag::ip) + a.z[0].template segment<3>(Ag::ip);
      const Vec4<double> q0 = x0.template segment<4>(Ag::iq) + a.z[0].template segment<4>(Ag::iq);
      const Camera& camera = team.cameras[I];
      const Vec3<double> t0 = target.col(0);
      const double measured = std::acos(std::clamp(fov_cosine(camera, p0, q0, t0, axis), -1.0, 1.0));
      const double at_plan = std::acos(std::clamp(lin.cosine, -1.0, 1.0));
      const double required =
          std::max({planned, measured - fc.recovery_rate * k * h, at_plan - fc.max_correction});
      const Vec<double, Ag::nx>& z = a.z[k];
      bound = std::cos(required) - lin.cosine - lin.gradient.template head<3>().dot(z.template segment<3>(Ag::ip)) -
              lin.gradient.template tail<4>().dot(z.template segment<4>(Ag::iq));
    });
    return block_.relax_out_of_reach(L::num_variables, A, lb, ub, lbA, ubA);
  }

 private:
  /// Each agent's index among the selected agents, -1 for an agent not selected.
  static std::array<int, K> slots(const FovConstraintSettings& settings) {
    std::array<int, K> s{};
    int next = 0;
    for (int i = 0; i < K; ++i) s[static_cast<std::size_t>(i)] = settings.enabled && settings.selects(i) ? next++ : -1;
    return s;
  }

  /// Calls f(I, k, row, axis) for every row: selected agent I at node k = 1..N,
  /// the angle from `axis` (optical or level).
  template <class F>
  void for_each_row(F&& f) const {
    for (int k = 1; k <= N; ++k)
      L::Team::for_each_agent([&](auto I) {
        if (slot_[I] < 0) return;
        for (int a = 0; a < num_axes_; ++a)
          f(I, k, (k - 1) * per_node_ + num_axes_ * slot_[I] + a, axes_[static_cast<std::size_t>(a)]);
      });
  }

  std::array<int, K> slot_;
  std::array<FovAxis, 2> axes_{};  // the axes of an agent's rows, optical first
  int num_axes_ = 1;
  int per_node_ = 0;
  SoftRowBlock block_;
  std::vector<FovLinearization> lin_;  // per row, at the plan
};

}  // namespace cotrack::tracking
