#pragma once
// Rotor force and force-rate limits in the QP. The rates are the inputs (γ̇ = u),
// so their limits are simple bounds on Δu; the forces γ_k are state, and since
// γ̇ = u exactly (TrackingAgent) each force is a linear row
//   γ_a,k = γ_a,k(plan) + Δγ_a,k,   Δγ_a,k = h Σ_{j<k} Δu_a,j,   k = 1..N,
// the same at every linearisation point: the rows are built once. Their bounds
// are relaxed to what the rate bounds can reach, so that the QP stays feasible
// from a state outside the force bounds.

#include <algorithm>
#include <tuple>

#include "cotrack/ocp/tracking/workspace.hpp"

namespace cotrack::tracking {

/// The team's rotor limits stacked like its input (agent I at u_offset<I>):
/// forces γ [N], rates γ̇ [N/s], and the hover forces.
template <class TeamT>
struct RotorLimits {
  using Input = Vec<double, TeamT::nu>;
  Input hover, gamma_min, gamma_max, rate_min, rate_max;

  explicit RotorLimits(const TeamT& team) {
    TeamT::for_each_agent([&](auto I) {
      constexpr int off = TeamT::template u_offset<I>;
      constexpr int au = TeamT::template Agent<decltype(I)::value>::nu;
      const auto& agent = team.template agent<I>();
      hover.template segment<au>(off) = agent.hover_forces();
      gamma_min.template segment<au>(off) = agent.params.gamma_min;
      gamma_max.template segment<au>(off) = agent.params.gamma_max;
      rate_min.template segment<au>(off) = agent.params.rate_min;
      rate_max.template segment<au>(off) = agent.params.rate_max;
    });
  }
};

/// Writes the rotor-force rows (the first N·nu rows of A, node-major) from the
/// per-agent sensitivities Γ(k, j) of w's condensing.
template <class L>
void build_force_rows(const Workspace<L>& w, Eigen::MatrixXd& A) {
  constexpr int N = L::horizon, nu = L::nu;
  L::Team::for_each_agent([&](auto I) {
    using Agent = typename L::template Agent<decltype(I)::value>;
    constexpr int au = Agent::nu;
    constexpr int off = L::template u_offset<I>;
    const auto& a = std::get<I>(w.agents);
    for (int k = 1; k <= N; ++k)
      for (int j = 0; j < k; ++j)
        A.template block<au, au>((k - 1) * nu + off, j * nu + off) =
            a.condensing.gamma(k, j).template middleRows<au>(Agent::ig);
  });
}

/// Simple bounds on Δu from the rate limits around the plan's inputs, and the
/// force rows' bounds for the zero-input prediction of w, each relaxed to the
/// band the rate bounds can reach. Returns whether any row was relaxed.
template <class L>
bool force_bounds(const Workspace<L>& w, const RotorLimits<typename L::Team>& limits, double h,
                  Eigen::VectorXd& lb, Eigen::VectorXd& ub, Eigen::VectorXd& lbA, Eigen::VectorXd& ubA) {
  constexpr int N = L::horizon, nu = L::nu;
  bool relaxed = false;
  L::Team::for_each_agent([&](auto I) {
    using Agent = typename L::template Agent<decltype(I)::value>;
    constexpr int au = Agent::nu;
    constexpr int off = L::template u_offset<I>;
    const auto& a = std::get<I>(w.agents);
    const auto rate_min = limits.rate_min.template segment<au>(off);
    const auto rate_max = limits.rate_max.template segment<au>(off);
    for (int j = 0; j < N; ++j) {
      lb.template segment<au>(j * nu + off) = rate_min - w.u[j].template segment<au>(off);
      ub.template segment<au>(j * nu + off) = rate_max - w.u[j].template segment<au>(off);
    }
    Vec<double, au> reach_lo = Vec<double, au>::Zero(), reach_hi = Vec<double, au>::Zero();
    for (int k = 1; k <= N; ++k) {
      reach_lo += h * lb.template segment<au>((k - 1) * nu + off);
      reach_hi += h * ub.template segment<au>((k - 1) * nu + off);
      const Vec<double, au> gamma = w.x[k].template segment<au>(L::template x_offset<I> + Agent::ig) +
                                    a.z[k].template segment<au>(Agent::ig);
      for (int r = 0; r < au; ++r) {
        // γ_k = gamma + Δγ_k with Δγ_k ∈ h Σ_{j<k} [lb_j, ub_j]; keep the row feasible.
        double lo = limits.gamma_min(off + r) - gamma(r);
        double hi = limits.gamma_max(off + r) - gamma(r);
        // An unreachable side moves to 5 % inside the reachable band, not onto its
        // edge, which would make the row coincide with all rate bounds at once.
        const double margin = 0.05 * (reach_hi(r) - reach_lo(r));
        if (lo > reach_hi(r)) {
          lo = reach_hi(r) - margin;
          relaxed = true;
        }
        if (hi < reach_lo(r)) {
          hi = reach_lo(r) + margin;
          relaxed = true;
        }
        hi = std::max(hi, lo);
        lbA((k - 1) * nu + off + r) = lo;
        ubA((k - 1) * nu + off + r) = hi;
      }
    }
  });
  return relaxed;
}

/// True if the step du meets every rotor-force row to `tolerance` [N]. Row
/// (k, agent, r) is Σ_{j<k} h Δu_j,r: its non-zeros are the agent's column r of
/// the earlier nodes, so this costs N²·nu/2 multiply-adds, not a pass over A.
template <class L>
bool force_rows_hold(const Eigen::MatrixXd& A, const Eigen::VectorXd& du, const Eigen::VectorXd& lbA,
                     const Eigen::VectorXd& ubA, double tolerance) {
  constexpr int N = L::horizon, nu = L::nu;
  bool hold = true;
  L::Team::for_each_agent([&](auto I) {
    constexpr int off = L::template u_offset<I>;
    for (int k = 1; k <= N; ++k) {
      for (int r = 0; r < L::template Agent<decltype(I)::value>::nu; ++r) {
        const int row = (k - 1) * nu + off + r;
        double value = 0;
        for (int j = 0; j < k; ++j) value += A(row, j * nu + off + r) * du(j * nu + off + r);
        hold = hold && value >= lbA(row) - tolerance && value <= ubA(row) + tolerance;
      }
    }
  });
  return hold;
}

}  // namespace cotrack::tracking
