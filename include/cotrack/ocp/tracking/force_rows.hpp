#pragma once
// Rotor force and force-rate limits in the QP. The rates are the inputs (γ̇ = u),
// so their limits are simple bounds on Δu; the forces γ_k are state, and since
// γ̇ = u exactly (TrackingAgent) each force is a linear row
//   γ_a,k = γ_a,k(plan) + Δγ_a,k,   Δγ_a,k = h Σ_{j<k} Δu_a,j,   k = 1..N,
// the same at every linearisation point: the rows are built once. Their bounds
// are relaxed to what the rate bounds can reach, so that the QP stays feasible
// from a state outside the force bounds; a step that misses them (a capped
// QP's dual iterate) is moved onto them before it is applied.

#include <algorithm>
#include <array>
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
/// band the rate bounds can reach from the rows before it. Reach is taken
/// jointly, not row by row: Δγ_k is confined to row k's band, so row k+1 can
/// reach only that band plus h [lb_k, ub_k]; relaxing each row against the
/// reach from Δγ_0 = 0 alone left bands that no Δu meets together (an
/// infeasible QP). Returns whether any row was relaxed.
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
    // [reach_lo, reach_hi]: the Δγ_k that Δu within its bounds reaches while
    // meeting rows 1..k-1.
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
        reach_lo(r) = std::max(reach_lo(r), lo);
        reach_hi(r) = std::min(reach_hi(r), hi);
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

/// Moves a step du that misses force rows onto them (lb ≤ du ≤ ub given): a
/// capped QP returns its last dual iterate, which meets only the constraints
/// in its working set, and applied as it is, it planned rotor forces newtons
/// outside their bounds, from which the plan diverged. Per agent and rotor,
/// a backward pass finds the Δγ_k from which the later rows stay reachable
/// (row k's band ∩ (next set - h [lb_k, ub_k])); a forward pass then moves each
/// Δγ_k = Δγ_k-1 + h du_k-1 to the nearest such value and re-derives du_k-1,
/// so du changes only where it has to and stays within its bounds. The bands
/// of force_bounds are jointly feasible, so the result meets every row.
template <class L>
void move_onto_force_rows(const Eigen::VectorXd& lb, const Eigen::VectorXd& ub, const Eigen::VectorXd& lbA,
                          const Eigen::VectorXd& ubA, double h, Eigen::VectorXd& du) {
  constexpr int N = L::horizon, nu = L::nu;
  L::Team::for_each_agent([&](auto I) {
    constexpr int off = L::template u_offset<I>;
    for (int r = 0; r < L::template Agent<decltype(I)::value>::nu; ++r) {
      auto row = [&](int k) { return (k - 1) * nu + off + r; };  // row of Δγ_k, k = 1..N
      auto col = [&](int j) { return j * nu + off + r; };        // column of du_j
      std::array<double, N + 1> lo{}, hi{};                       // the sets, by k
      lo[N] = lbA(row(N));
      hi[N] = ubA(row(N));
      for (int k = N - 1; k >= 1; --k) {
        lo[k] = std::max(lbA(row(k)), lo[k + 1] - h * ub(col(k)));
        hi[k] = std::min(ubA(row(k)), hi[k + 1] - h * lb(col(k)));
      }
      double gamma = 0;  // Δγ_k-1
      for (int k = 1; k <= N; ++k) {
        const double reach_lo = gamma + h * lb(col(k - 1)), reach_hi = gamma + h * ub(col(k - 1));
        const double want = gamma + h * du(col(k - 1));
        const double lower = std::max(reach_lo, lo[k]), upper = std::min(reach_hi, hi[k]);
        // Empty only for bands that are not jointly feasible: then the reachable end nearest them.
        const double next = lower <= upper ? std::min(std::max(want, lower), upper) : lo[k] > reach_hi ? reach_hi : reach_lo;
        du(col(k - 1)) = (next - gamma) / h;
        gamma = next;
      }
    }
  });
}

}  // namespace cotrack::tracking
