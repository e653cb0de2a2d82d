#pragma once
// One shooting interval of the tracking NMPC, for every agent and the embedded
// Kalman-Bucy covariance together, with the exact derivatives of the discrete
// map kept in blocks. The agents' dynamics are decoupled; only the covariance
// sees all of them (through each camera's information), so its sensitivities are
// the only dense coupling:
//
//   x_a+ = Φ_a(x_a, u_a)        RK4           ∂x_a+/∂x_a = A_a, ∂x_a+/∂u_a = B_a
//   p+   = Ψ(p, W(z_1+..z_K+))  backward Euler ∂p+/∂p = A_PP, ∂p+/∂x_a = A_Pa, ∂p+/∂u_a = B_Pa
//
// where z_a+ is agent a's pose (p, q) at the end of the interval.
//
// Why backward Euler for P: the Riccati ODE dP/dt = AP + PAᵀ + Q - PΛP is stiff.
// Its relaxation rate near the steady state is 2√(qλ): with the default camera
// (λ = 1/f_xy ≈ 3.6e4 m⁻²) and q = 1 m²/s it is ≈ 380 s⁻¹, so with h = 50 ms
// explicit RK4 (stable for h·rate < 2.8) diverges. Backward Euler is L-stable,
// keeps P symmetric positive definite, preserves the ODE's equilibria exactly
// (the quasi-steady state P(Λ) that the perception cost really sees, since the
// filter settles within milliseconds), is exact for Λ = 0 and A = 0 (P + Qh),
// and its derivatives follow from the implicit function theorem. It is first
// order in h during slow transients; the agents keep fourth-order RK4.

#include <array>

#include <Eigen/LU>

#include "cotrack/estimate/kalman_bucy.hpp"
#include "cotrack/integrate/rk4.hpp"
#include "cotrack/math/dual.hpp"
#include "cotrack/ocp/team.hpp"

namespace cotrack {
/// A camera's information W = v R⁻¹ (3x3) at an agent pose and its derivative with
/// respect to that pose z = (p, q) (7 numbers), as the 6 unique entries of W.
struct InformationJacobian {
  Mat3<double> W = Mat3<double>::Zero();
  Mat<double, 6, 7> dW_dz = Mat<double, 6, 7>::Zero();
};

namespace detail {
/// Unique entries of a symmetric 3x3 matrix in the order (00, 01, 02, 11, 12, 22).
inline constexpr int kSym3Row[6] = {0, 0, 0, 1, 1, 2};
inline constexpr int kSym3Col[6] = {0, 1, 2, 1, 2, 2};
}  // namespace detail

/// Information of `camera` on an agent at (p, q) looking at `target`, with dW/dz.
inline InformationJacobian camera_information(const Camera& camera, const Vec3<double>& p,
                                              const Vec4<double>& q, const Vec3<double>& target) {
  using D = Dual<double, 7>;
  Vec3<D> pd;
  Vec4<D> qd;
  for (int i = 0; i < 3; ++i) pd(i) = D::variable(p(i), i);
  for (int i = 0; i < 4; ++i) qd(i) = D::variable(q(i), 3 + i);
  const Mat3<D> W = camera.information<D>(pd, qd, target.cast<D>());
  InformationJacobian out;
  for (int e = 0; e < 6; ++e) {
    const D& w = W(detail::kSym3Row[e], detail::kSym3Col[e]);
    out.dW_dz.row(e) = w.d.transpose();
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.W(r, c) = W(r, c).a;
  return out;
}

/// Value and Jacobians of the covariance ODE ṗ = f_P(p, W) with respect to the
/// packed covariance p and the 6 unique entries of the fused information W.
template <TargetMotionModel Target>
struct CovarianceRate {
  static constexpr int np = KalmanBucy<Target>::n;
  Vec<double, np> f;
  Mat<double, np, np> dp;
  Mat<double, np, 6> dW;
};

/// Evaluates f_P and its Jacobians with one forward-mode pass (np + 6 directions).
template <TargetMotionModel Target>
CovarianceRate<Target> covariance_rate(const KalmanBucy<Target>& kb, const Vec<double, KalmanBucy<Target>::n>& p,
                                       const Mat3<double>& W) {
  constexpr int np = KalmanBucy<Target>::n;
  using D = Dual<double, np + 6>;
  Vec<D, np> pd;
  for (int i = 0; i < np; ++i) pd(i) = D::variable(p(i), i);
  Mat3<D> Wd;
  for (int e = 0; e < 6; ++e) {
    const D w = D::variable(W(detail::kSym3Row[e], detail::kSym3Col[e]), np + e);
    Wd(detail::kSym3Row[e], detail::kSym3Col[e]) = w;
    Wd(detail::kSym3Col[e], detail::kSym3Row[e]) = w;
  }
  const Vec<D, np> fd = kb.template derivative<D>(pd, Wd);
  CovarianceRate<Target> out;
  for (int i = 0; i < np; ++i) {
    out.f(i) = fd(i).a;
    out.dp.row(i) = fd(i).d.template head<np>().transpose();
    out.dW.row(i) = fd(i).d.template tail<6>().transpose();
  }
  return out;
}

/// Block sensitivities of one agent's share of a coupled step.
template <TrackingAgent A, int NP>
struct AgentStepBlocks {
  Vec<double, A::nx> x_next;
  Mat<double, A::nx, A::nx> A_x;   ///< ∂x_a+/∂x_a
  Mat<double, A::nx, A::nu> B_u;   ///< ∂x_a+/∂u_a
  Mat<double, NP, A::nx> P_x;      ///< ∂p+/∂x_a
  Mat<double, NP, A::nu> P_u;      ///< ∂p+/∂u_a
  InformationJacobian end_information;  ///< this agent's W and dW/dz at the interval's end
};

/// Outcome of the implicit covariance step.
enum class CovarianceStepStatus { Converged, NotConverged };

/// One coupled step of length h for a team and its embedded covariance.
template <class TeamT, TargetMotionModel Target>
class CoupledStep {
 public:
  static constexpr int np = KalmanBucy<Target>::n;
  static constexpr int K = TeamT::size;
  template <int I>
  using Agent = typename TeamT::template Agent<I>;
  template <int I>
  using Blocks = AgentStepBlocks<Agent<I>, np>;

  /// Per-agent blocks, as a tuple indexed like the team.
  using BlockTuple = decltype([]<int... I>(std::integer_sequence<int, I...>) {
    return std::tuple<Blocks<I>...>{};
  }(std::make_integer_sequence<int, K>{}));

  struct Result {
    BlockTuple agents;
    Vec<double, np> p_next;
    Mat<double, np, np> P_p;  ///< ∂p+/∂p
    CovarianceStepStatus status = CovarianceStepStatus::Converged;
  };

  /// Newton iterations allowed for the implicit covariance step.
  static constexpr int kMaxNewton = 12;

  /// Steps x (stacked team state) and p (packed covariance) over h with the inputs
  /// u held; the camera information at the end uses target_end.
  static void step(const TeamT& team, const KalmanBucy<Target>& kb, const Vec<double, TeamT::nx>& x,
                   const Vec<double, TeamT::nu>& u, const Vec<double, np>& p, const Vec3<double>& target_end,
                   double h, Result& out) {
    Mat3<double> W = Mat3<double>::Zero();
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      auto& b = std::get<I>(out.agents);
      const Rk4<A> rk4(team.template agent<I>());
      b.x_next = rk4.step(x.template segment<A::nx>(TeamT::template x_offset<I>),
                          u.template segment<A::nu>(TeamT::template u_offset<I>), h, b.A_x, b.B_u);
      b.end_information = camera_information(team.cameras[I], b.x_next.template segment<3>(A::ip),
                                             b.x_next.template segment<4>(A::iq), target_end);
      W += b.end_information.W;
    });

    // Backward Euler: solve G(X) = X - p - h f_P(X, W) = 0 by Newton from X = p.
    Vec<double, np> X = p;
    CovarianceRate<Target> rate = covariance_rate(kb, X, W);
    Mat<double, np, np> J;
    out.status = CovarianceStepStatus::NotConverged;
    for (int it = 0; it < kMaxNewton; ++it) {
      const Vec<double, np> G = X - p - h * rate.f;
      J = Mat<double, np, np>::Identity() - h * rate.dp;
      const Vec<double, np> dX = J.partialPivLu().solve(G);
      X -= dX;
      rate = covariance_rate(kb, X, W);
      if (dX.norm() <= 1e-13 * (1.0 + X.norm())) {
        out.status = CovarianceStepStatus::Converged;
        break;
      }
    }
    // Implicit function theorem at the solution: (I - h ∂f/∂X) dX = dp + h ∂f/∂W dW.
    J = Mat<double, np, np>::Identity() - h * rate.dp;
    const auto lu = J.partialPivLu();
    out.p_next = X;
    out.P_p = lu.solve(Mat<double, np, np>::Identity());
    const Mat<double, np, 6> dX_dW = lu.solve((h * rate.dW).eval());
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      auto& b = std::get<I>(out.agents);
      const Mat<double, np, 7> dX_dz = dX_dW * b.end_information.dW_dz;
      b.P_x.noalias() = dX_dz.template leftCols<3>() * b.A_x.template middleRows<3>(A::ip);
      b.P_x.noalias() += dX_dz.template rightCols<4>() * b.A_x.template middleRows<4>(A::iq);
      b.P_u.noalias() = dX_dz.template leftCols<3>() * b.B_u.template middleRows<3>(A::ip);
      b.P_u.noalias() += dX_dz.template rightCols<4>() * b.B_u.template middleRows<4>(A::iq);
    });
  }
};

}  // namespace cotrack
