#pragma once
// The plan at the nodes (agent states, embedded covariance, inputs) and how it
// moves: forward simulation (the first guess, and the nonlinear cost's
// oracle), the shift by one control period, and the re-simulation of the
// embedded covariance along a new agent trajectory.

#include <algorithm>
#include <cmath>
#include <tuple>

#include "cotrack/ocp/tracking/workspace.hpp"

namespace cotrack::tracking {

/// Writes the nodes 1..N of w by forward simulation from w.x[0], w.p[0] with the
/// inputs w.u (the RK4 map with the coupled covariance step): no gaps.
template <class L>
void forward_simulate(const typename L::Team& team, const typename L::Covariance& covariance,
                      const typename L::TargetPrediction& target, double h, Workspace<L>& w) {
  for (int k = 0; k < L::horizon; ++k) {
    L::Step::step(team, covariance, w.x[k], w.u[k], w.p[k], target.col(k + 1), h, w.step);
    L::Team::for_each_agent([&](auto I) {
      w.x[k + 1].template segment<L::template Agent<decltype(I)::value>::nx>(L::template x_offset<I>) =
          std::get<I>(w.step.agents).x_next;
    });
    w.p[k + 1] = w.step.p_next;
  }
}

/// Normalises every agent's quaternion at every node of the plan.
template <class L>
void normalize_quaternions(Workspace<L>& w) {
  for (auto& x : w.x) {
    L::Team::for_each_agent([&](auto I) {
      auto q = x.template segment<4>(L::template x_offset<I> + L::template Agent<decltype(I)::value>::iq);
      const double n = q.norm();
      if (n > 0) q /= n;
    });
  }
}

/// Moves the plan forward by τ: node k takes the plan's value at t_k + τ
/// (linear interpolation of states, quaternions renormalised; inputs piecewise
/// constant). The tail beyond the old horizon repeats the last input and is
/// re-simulated.
template <class L>
void shift_plan(const typename L::Team& team, const typename L::Covariance& covariance,
                const typename L::TargetPrediction& target, double h, double tau, Workspace<L>& w) {
  constexpr int N = L::horizon;
  const double s = tau / h;
  const int whole = static_cast<int>(std::floor(s + 1e-9));
  const double frac = std::max(0.0, s - whole);
  for (int k = 0; k <= N; ++k) {
    const int i = k + whole;
    if (i + 1 <= N) {
      w.x[k] = (1.0 - frac) * w.x[i] + frac * w.x[i + 1];
      w.p[k] = (1.0 - frac) * w.p[i] + frac * w.p[i + 1];
    } else if (i <= N) {
      w.x[k] = w.x[i];
      w.p[k] = w.p[i];
    }
    if (k < N) w.u[k] = w.u[std::min(N - 1, static_cast<int>(std::floor(k + s + 1e-9)))];
  }
  const int first_tail = std::max(1, N - whole + (frac > 0 ? 0 : 1));
  for (int k = first_tail; k <= N; ++k) {
    L::Step::step(team, covariance, w.x[k - 1], w.u[k - 1], w.p[k - 1], target.col(k), h, w.step);
    L::Team::for_each_agent([&](auto I) {
      w.x[k].template segment<L::template Agent<decltype(I)::value>::nx>(L::template x_offset<I>) = std::get<I>(w.step.agents).x_next;
    });
    w.p[k] = w.step.p_next;
  }
  normalize_quaternions(w);
}

/// p_0 = p0, p_k+1 = backward-Euler step of the embedded filter with the
/// information at the planned x_k+1, so the covariance nodes stay positive
/// definite and gap-free. False if a step's Newton solve did not converge.
template <class L>
bool resimulate_covariance(const typename L::Team& team, const typename L::Covariance& covariance,
                           const typename L::TargetPrediction& target, double h, const typename L::Packed& p0,
                           Workspace<L>& w) {
  w.p[0] = p0;
  CovarianceStep<typename L::TargetModel> cov;
  for (int k = 0; k < L::horizon; ++k) {
    Mat3<double> W = Mat3<double>::Zero();
    L::Team::for_each_agent([&](auto I) {
      using A = typename L::template Agent<decltype(I)::value>;
      const auto xa = w.x[k + 1].template segment<A::nx>(L::template x_offset<I>);
      W += team.cameras[I].template information<double>(xa.template segment<3>(A::ip), xa.template segment<4>(A::iq),
                                                          target.col(k + 1));
    });
    cov.solve(covariance, w.p[k], W, h, &w.p[k + 1], /*derivatives=*/false);
    if (!cov.converged) return false;
    w.p[k + 1] = cov.p_next;
  }
  return true;
}

}  // namespace cotrack::tracking
