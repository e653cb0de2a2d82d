#pragma once
// The perception cost: where the target estimate's uncertainty enters the QP.
//
// Residual rows at node k (NmpcSettings::perception, weight w):
//   TraceP        √w √P_ii, i < dim        on the embedded covariance p_k
//   DeterminantP  √w √(det P)^(1/dim)      on p_k
//   TraceR        √w √R_ii, i < 3          R = (Σ_a W_a + εI)⁻¹, W_a the camera
//                                          information of agent a: on the poses
// (√ continued linearly below variance_guard, ocp/costs.hpp's guarded_sqrt). Their
// values go to Workspace::coupling_r, their Jacobians to coupling_p (wrt p) and
// each agent's coupling_z (wrt its pose); ocp/tracking/coupling_rows.hpp condenses
// them into the QP.

#include <cmath>
#include <tuple>

#include "cotrack/math/dual.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/nmpc/settings.hpp"
#include "cotrack/ocp/costs.hpp"
#include "cotrack/ocp/tracking/workspace.hpp"

namespace cotrack::tracking {

/// (det P)^(1/dim) by a Cholesky factorisation on any scalar.
template <class S, int dim>
S geometric_mean_eigenvalue(const Mat<S, dim, dim>& P) {
  using std::log, std::exp, std::sqrt;
  Mat<S, dim, dim> L = Mat<S, dim, dim>::Zero();
  S log_det(0);
  for (int j = 0; j < dim; ++j) {
    S d = P(j, j);
    for (int k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > S(0))) d = S(1e-300);
    L(j, j) = sqrt(d);
    log_det += S(2) * log(L(j, j));
    for (int i = j + 1; i < dim; ++i) {
      S s = P(i, j);
      for (int k = 0; k < j; ++k) s -= L(i, k) * L(j, k);
      L(i, j) = s / L(j, j);
    }
  }
  return exp(log_det / S(dim));
}

/// Inverse of a symmetric positive definite 3x3 by its adjugate.
template <class S>
Mat3<S> inverse3(const Mat3<S>& M) {
  Mat3<S> adj;
  adj(0, 0) = M(1, 1) * M(2, 2) - M(1, 2) * M(2, 1);
  adj(0, 1) = M(0, 2) * M(2, 1) - M(0, 1) * M(2, 2);
  adj(0, 2) = M(0, 1) * M(1, 2) - M(0, 2) * M(1, 1);
  adj(1, 0) = M(1, 2) * M(2, 0) - M(1, 0) * M(2, 2);
  adj(1, 1) = M(0, 0) * M(2, 2) - M(0, 2) * M(2, 0);
  adj(1, 2) = M(0, 2) * M(1, 0) - M(0, 0) * M(1, 2);
  adj(2, 0) = M(1, 0) * M(2, 1) - M(1, 1) * M(2, 0);
  adj(2, 1) = M(0, 1) * M(2, 0) - M(0, 0) * M(2, 1);
  adj(2, 2) = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
  const S det = M(0, 0) * adj(0, 0) + M(0, 1) * adj(1, 0) + M(0, 2) * adj(2, 0);
  return adj / det;
}

/// The weight of node k's perception rows for a plan whose covariance at node 0
/// is p0: NmpcSettings::perception_weight w, or, for TraceP and DeterminantP,
/// w (limit / tr P₀)² once tr P₀, the trace of p0's position block, exceeds
/// NmpcSettings::perception_trace_limit. p0 does not depend on the inputs, so the
/// objective stays a smooth function of them; computed once per linearisation.
template <class L>
double perception_weight_at(const NmpcSettings& settings, const typename L::Packed& p0) {
  const double w = settings.perception_weight;
  const double limit = settings.perception_trace_limit;
  if (settings.perception == PerceptionObjective::TraceR || !(limit > 0)) return w;
  double trace = 0;
  for (int i = 0; i < 3; ++i) trace += p0(L::Covariance::diagonal_index(i));
  if (!(trace > limit)) return w;
  const double ratio = limit / trace;
  return w * ratio * ratio;
}

/// Writes node k's perception rows with weight `weight` (perception_weight_at),
/// starting at row row0 of the coupling storage. TraceR needs each agent's
/// camera information at the node (AgentWork::info).
template <class L>
void perception_rows(const NmpcSettings& settings, double weight, Workspace<L>& w, int k, int row0) {
  using Covariance = typename L::Covariance;
  constexpr int dim = L::dim, np = L::np;
  const double sw = std::sqrt(weight);
  switch (settings.perception) {
    case PerceptionObjective::None: break;
    case PerceptionObjective::TraceP: {
      for (int i = 0; i < dim; ++i) {
        const int e = Covariance::diagonal_index(i);
        using D1 = Dual<double, 1>;
        const D1 s = guarded_sqrt(D1::variable(w.p[k](e), 0), settings.variance_guard);
        w.coupling_r(row0 + i) = sw * s.a;
        w.coupling_p(row0 + i, e) = sw * s.d(0);
      }
      break;
    }
    case PerceptionObjective::DeterminantP: {
      using D = Dual<double, np>;
      Vec<D, np> pd;
      for (int i = 0; i < np; ++i) pd(i) = D::variable(w.p[k](i), i);
      const D value = geometric_mean_eigenvalue<D, dim>(Covariance::template unpack<D>(pd));
      const D s = guarded_sqrt(value, settings.variance_guard);
      w.coupling_r(row0) = sw * s.a;
      w.coupling_p.row(row0) = sw * s.d.transpose();
      break;
    }
    case PerceptionObjective::TraceR: {
      using D = Dual<double, 6>;
      Mat3<D> Wd;
      Mat3<double> W = Mat3<double>::Zero();
      L::Team::for_each_agent([&](auto I) { W += std::get<I>(w.agents).info[k].W; });
      for (int e = 0; e < 6; ++e) {
        const D v = D::variable(W(cotrack::detail::kSym3Row[e], cotrack::detail::kSym3Col[e]), e);
        Wd(cotrack::detail::kSym3Row[e], cotrack::detail::kSym3Col[e]) = v;
        Wd(cotrack::detail::kSym3Col[e], cotrack::detail::kSym3Row[e]) = v;
      }
      for (int i = 0; i < 3; ++i) Wd(i, i) += D(settings.information_floor);
      const Mat3<D> R = inverse3<D>(Wd);
      for (int i = 0; i < 3; ++i) {
        const D s = guarded_sqrt(R(i, i), settings.variance_guard);
        w.coupling_r(row0 + i) = sw * s.a;
        L::Team::for_each_agent([&](auto I) {
          auto& a = std::get<I>(w.agents);
          a.coupling_z.row(row0 + i).noalias() = sw * s.d.transpose() * a.info[k].dW_dz;
        });
      }
      break;
    }
  }
}

}  // namespace cotrack::tracking
