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

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "cotrack/estimate/kalman_bucy.hpp"
#include "cotrack/integrate/rk4.hpp"
#include "cotrack/math/fixed_cholesky.hpp"
#include "cotrack/math/fixed_lu.hpp"
#include "cotrack/math/symmetric_eigen3.hpp"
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

/// Information of `camera` on an agent at (p, q) looking at `target`, with dW/dz
/// (closed form, Camera::information_derivatives; zero for degenerate geometry).
inline InformationJacobian camera_information(const Camera& camera, const Vec3<double>& p,
                                              const Vec4<double>& q, const Vec3<double>& target) {
  const InformationDerivatives d = camera.information_derivatives(p, q, target);
  InformationJacobian out;
  out.W = d.value;
  for (int z = 0; z < 7; ++z)
    for (int e = 0; e < 6; ++e) out.dW_dz(e, z) = d.d[z](detail::kSym3Row[e], detail::kSym3Col[e]);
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

/// f_P(P, W) = A_c P + P A_cᵀ + Q_c - P Λ P with Λ = Hᵀ W H, as a full matrix.
template <TargetMotionModel Target>
Mat<double, Target::dim, Target::dim> covariance_rate_matrix(const KalmanBucy<Target>& kb,
                                                             const Mat<double, Target::dim, Target::dim>& P,
                                                             const Mat<double, Target::dim, Target::dim>& LP) {
  using MatD = Mat<double, Target::dim, Target::dim>;
  MatD AP;
  AP.noalias() = kb.target.A_c() * P;
  MatD f = AP + AP.transpose() + kb.target.Q_c();
  f.noalias() -= P * LP;
  return f;
}

/// ΛP = Hᵀ W H P: only the position rows are non-zero (H = [I 0 ...]).
template <int D>
Mat<double, D, D> information_times(const Mat3<double>& W, const Mat<double, D, D>& P) {
  Mat<double, D, D> LP = Mat<double, D, D>::Zero();
  LP.template topRows<3>().noalias() = W * P.template topRows<3>();
  return LP;
}

/// The packed value of f_P(p, W) alone (no Jacobians): what a chord iteration needs.
template <TargetMotionModel Target>
Vec<double, KalmanBucy<Target>::n> covariance_rate_value(const KalmanBucy<Target>& kb,
                                                         const Vec<double, KalmanBucy<Target>::n>& p,
                                                         const Mat3<double>& W) {
  using KB = KalmanBucy<Target>;
  const auto P = KB::template unpack<double>(p);
  return KB::template pack<double>(covariance_rate_matrix(kb, P, information_times(W, P)));
}

/// Evaluates f_P(P, W) and its Jacobians in closed form, column by column of the
/// packed basis:
///   ∂f/∂P [E] = S + Sᵀ with S = A_c E - E Λ P  (E symmetric),
///   ∂f/∂W [F] = -P Hᵀ F H P.
/// Cost O(n d²); forward AD of the same map costs about 20x more.
template <TargetMotionModel Target>
CovarianceRate<Target> covariance_rate(const KalmanBucy<Target>& kb, const Vec<double, KalmanBucy<Target>::n>& p,
                                       const Mat3<double>& W) {
  using KB = KalmanBucy<Target>;
  constexpr int d = KB::dim;
  using MatD = Mat<double, d, d>;
  const MatD P = KB::template unpack<double>(p);
  const MatD A = kb.target.A_c();
  const MatD LP = information_times(W, P);
  CovarianceRate<Target> out;
  out.f = KB::template pack<double>(covariance_rate_matrix(kb, P, LP));
  for (int i = 0; i < d; ++i) {
    for (int j = i; j < d; ++j) {
      MatD S = MatD::Zero();
      S.col(j) += A.col(i);
      S.row(i) -= LP.row(j);
      if (i != j) {
        S.col(i) += A.col(j);
        S.row(j) -= LP.row(i);
      }
      out.dp.col(KB::index(i, j)) = KB::template pack<double>((S + S.transpose()).eval());
    }
  }
  for (int e = 0; e < 6; ++e) {
    const int r = detail::kSym3Row[e], c = detail::kSym3Col[e];
    MatD D;
    D.noalias() = -P.col(r) * P.row(c);
    if (r != c) D.noalias() -= P.col(c) * P.row(r);
    out.dW.col(e) = KB::template pack<double>(D);
  }
  return out;
}

/// Backward-Euler step of the covariance ODE with the information W held at the
/// interval's end: solves X - p - h f_P(X, W) = 0.
///
/// For a target without drift observed in all its coordinates (A_c = 0, H = I,
/// dim = 3: ConstantPosition) the equation is X + h X W X = C with C = p + h Q_c,
/// which has a closed form: with C = R Rᵀ (Cholesky), X = R Y Rᵀ turns it into
/// Y + h Y M Y = I for M = RᵀWR, whose positive definite solution is the matrix
/// function Y = f(M) with
///   f(m) = 2 / (1 + s(m)),   s(m) = √(1 + 4hm),
/// the positive root of h m z² + z = 1 (the solution Newton-Kleinman converges to).
/// f(M) is its interpolating polynomial at M's eigenvalues (Newton's form):
///   f(M) = f(m₀) I + f[m₀, m₁] (M - m₀I) + f[m₀, m₁, m₂] (M - m₀I)(M - m₁I),
/// and f's divided differences have forms without cancellation, from
/// s(a) - s(b) = 4h (a - b) / (s(a) + s(b)):
///   f[a, b]    = -8h / ((1 + s_a)(1 + s_b)(s_a + s_b)),
///   f[a, b, c] = 32h² (1 + s_a + s_b + s_c) / ((1 + s_a)(1 + s_b)(1 + s_c)(s_a + s_b)(s_b + s_c)(s_a + s_c)),
/// so repeated or nearly repeated eigenvalues need no special case, and only the
/// eigenvalues are needed (symmetric_eigenvalues3, math/symmetric_eigen3.hpp),
/// not eigenvectors.
/// The nodes go middle, largest, smallest. Rounding in the polynomial is at most
/// about |f[m₀, m₁]| ρ₀ + f[m₀, m₁, m₂] ρ₀ ρ₁ units of ε (ρᵢ = ‖M - mᵢI‖; Y's
/// entries are at most 1). In the NMPC's benchmark loops this gain stays below
/// 0.6; eigenvalues 1e3, 1 and 1e-3 at h = 0.5 s give 267. Above
/// kMaxRoundingGain, Y = V diag(f(m)) Vᵀ from M's Jacobi eigen-decomposition
/// instead, which is backward stable at any spread.
///
/// The residual is at rounding level relative to the equation's terms (at most
/// 7e-14 over the cases of tests/covariance_step_test.cpp, with h up to 0.5 s,
/// information spread over 3.6e3 and repeated eigenvalues).
/// Its largest part is the absolute error ε‖M‖ of M's smallest eigenvalue, times
/// h: the accuracy to which rounding W's entries (at ε‖W‖) already fixes W's weak
/// direction. When derivatives are asked for, one Newton iteration from it
/// supplies the Jacobian (and confirms convergence).
///
/// Otherwise Newton's method runs from the guess; for this Riccati equation it is the
/// Newton-Kleinman iteration: from any symmetric positive definite guess the
/// iterates stay positive definite and converge (monotonically after the first)
/// when p is positive definite and W ⪰ 0. Once a step is below 1e-2 of ‖X‖ the
/// iteration keeps its Jacobian (a chord iteration, each step gaining about two
/// digits for the price of f_P alone) and refreshes it only if the steps stop
/// shrinking fast. With a constant-velocity target in the NMPC's benchmark loop
/// the re-simulation's solves take 1.2 Jacobians and 4.1 iterations each, against
/// 1.65 and 3.6 with a threshold of 1e-3.
///
/// With `derivatives`, the Jacobian of the last Newton iteration is kept for the
/// implicit function theorem when that iteration refreshed it: it was taken
/// within 1e-12 ‖X‖ of the solution. Else it is evaluated at the solution.
template <TargetMotionModel Target>
struct CovarianceStep {
  static constexpr int np = KalmanBucy<Target>::n;
  using Jacobian = Mat<double, np, np>;
  Vec<double, np> p_next;
  CovarianceRate<Target> rate;   ///< f_P and its Jacobians at p_next (if requested)
  FixedLu<np> lu;  ///< of I - h ∂f/∂X at p_next (if requested)
  bool converged = false;

  /// Iterations allowed; from a guess far above the solution the error first
  /// halves per iteration, then falls quadratically (1 → 1e-3 in ~15).
  static constexpr int kMaxNewton = 40;

  /// Solves the step from p. Newton starts from the closed form where it applies,
  /// else from the guess if finite, else from p. With `derivatives`, rate and lu
  /// are left at the solution for the implicit function theorem; without, only
  /// p_next is meaningful.
  void solve(const KalmanBucy<Target>& kb, const Vec<double, np>& p, const Mat3<double>& W, double h,
             const Vec<double, np>* guess, bool derivatives = true) {
    p_next = guess && guess->allFinite() ? *guess : p;
    converged = false;
    if constexpr (KalmanBucy<Target>::dim == 3) {
      if (closed_form(kb, p, W, h, p_next) && !derivatives) {
        converged = true;
        return;
      }
    }
    bool refresh = true, refreshed = false;
    double last_step = std::numeric_limits<double>::infinity();
    for (int it = 0; it < kMaxNewton; ++it) {
      Vec<double, np> G;
      refreshed = refresh;
      if (refresh) {
        rate = covariance_rate(kb, p_next, W);
        lu.compute(Jacobian::Identity() - h * rate.dp);
        G = p_next - p - h * rate.f;
      } else {
        G = p_next - p - h * covariance_rate_value(kb, p_next, W);
      }
      const Vec<double, np> dX = lu.solve(G);
      p_next -= dX;
      const double step = dX.norm(), scale = 1e-6 + p_next.norm();
      if (!std::isfinite(step)) break;
      if (!(step <= 1e-12 * scale)) {
        refresh = step > 1e-2 * scale || step > 0.05 * last_step;
        last_step = step;
        continue;
      }
      converged = p_next.allFinite();
      break;
    }
    if (converged && derivatives && !refreshed) {
      rate = covariance_rate(kb, p_next, W);
      lu.compute(Jacobian::Identity() - h * rate.dp);
    }
  }

  /// Largest rounding gain of the interpolating polynomial (above) that the closed
  /// form accepts before it decomposes M by Jacobi rotations instead.
  static constexpr double kMaxRoundingGain = 100.0;

  /// The closed form above into X, if A_c = 0 and H = I, C = p + h Q_c is
  /// positive definite and 1 + 4hm > 0 for every eigenvalue m of RᵀWR (true
  /// unless W is indefinite); else false and X unchanged.
  static bool closed_form(const KalmanBucy<Target>& kb, const Vec<double, np>& p, const Mat3<double>& W, double h,
                          Vec<double, np>& X) {
    using KB = KalmanBucy<Target>;
    if (!kb.target.A_c().isZero(0.0) || !Target::H().isIdentity(0.0)) return false;
    const Mat3<double> C = KB::template unpack<double>(p) + h * kb.target.Q_c();
    Mat3<double> R;  // C = R Rᵀ
    if (!fixed_cholesky(C, R)) return false;
    Mat3<double> M;
    M.noalias() = R.transpose() * W * R;
    Mat3<double> Y;
    if (!reduced_solution(M, h, Y)) return false;
    Mat3<double> RY;
    RY.noalias() = R * Y;
    Mat3<double> P_next;
    P_next.noalias() = RY * R.transpose();
    if (!P_next.allFinite()) return false;
    X = KB::template pack<double>(P_next);
    return true;
  }

 private:
  // Y = f(M), the solution of Y + hYMY = I: by interpolation at M's eigenvalues
  // while its rounding gain is at most kMaxRoundingGain, else from M's Jacobi
  // eigen-decomposition. False if 1 + 4hm ≤ 0 for an eigenvalue m (or NaN).
  static bool reduced_solution(const Mat3<double>& M, double h, Mat3<double>& Y) {
    const Vec3<double> m = symmetric_eigenvalues3(M);  // ascending
    const double m0 = m(1), m1 = m(2), m2 = m(0);      // the nodes: middle, largest, smallest
    const double d0 = 1.0 + 4.0 * h * m0, d1 = 1.0 + 4.0 * h * m1, d2 = 1.0 + 4.0 * h * m2;
    if (!(d0 > 0 && d1 > 0 && d2 > 0)) return false;  // also rejects NaN
    const double s0 = std::sqrt(d0), s1 = std::sqrt(d1), s2 = std::sqrt(d2);
    const double f0 = 2.0 / (1.0 + s0);
    const double f01 = -8.0 * h / ((1.0 + s0) * (1.0 + s1) * (s0 + s1));
    const double f012 = 32.0 * h * h * (1.0 + s0 + s1 + s2) /
                        ((1.0 + s0) * (1.0 + s1) * (1.0 + s2) * (s0 + s1) * (s1 + s2) * (s0 + s2));
    const double rho0 = std::max(m1 - m0, m0 - m2), rho1 = m1 - m2;
    if (-f01 * rho0 + f012 * rho0 * rho1 <= kMaxRoundingGain) {
      Mat3<double> M0 = M, M1 = M;
      M0.diagonal().array() -= m0;
      M1.diagonal().array() -= m1;
      Y = f01 * M0;
      Y.diagonal().array() += f0;
      Y.noalias() += f012 * (M0 * M1);
      return true;
    }
    const SymmetricEigen3 e = symmetric_eigen3(M);
    Vec3<double> z;
    for (int i = 0; i < 3; ++i) {
      const double discriminant = 1.0 + 4.0 * h * e.values(i);
      if (!(discriminant > 0)) return false;
      z(i) = 2.0 / (1.0 + std::sqrt(discriminant));
    }
    Y.noalias() = e.vectors * z.asDiagonal() * e.vectors.transpose();
    return true;
  }
};

/// Block sensitivities of one agent's share of a coupled step.
template <TrackingAgent A, int NP>
struct AgentStepBlocks {
  Vec<double, A::nx> x_next;
  Mat<double, A::nx, A::nx> A_x;   ///< ∂x_a+/∂x_a
  Mat<double, A::nx, A::nu> B_u;   ///< ∂x_a+/∂u_a
  Mat<double, NP, A::nu> P_u;      ///< ∂p+/∂u_a
  Mat<double, NP, 7> P_z;          ///< ∂p+/∂z_a+, z_a+ = (p, q) at the interval's end
  InformationJacobian end_information;  ///< this agent's W and dW/dz at the interval's end

  /// ∂p+/∂x_a = P_z ∂z_a+/∂x_a, formed on request: the NMPC needs only its
  /// products with vectors, P_z times the pose rows of A_x v.
  Mat<double, NP, A::nx> P_x() const {
    Mat<double, NP, A::nx> out;
    out.noalias() = P_z.template leftCols<3>() * A_x.template middleRows<3>(A::ip);
    out.noalias() += P_z.template rightCols<4>() * A_x.template middleRows<4>(A::iq);
    return out;
  }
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

  /// Steps x (stacked team state) and p (packed covariance) over h with the inputs
  /// u held; the camera information at the end uses target_end. `p_guess` starts
  /// the implicit solve (the previous plan's p at the interval's end is ideal).
  static void step(const TeamT& team, const KalmanBucy<Target>& kb, const Vec<double, TeamT::nx>& x,
                   const Vec<double, TeamT::nu>& u, const Vec<double, np>& p, const Vec3<double>& target_end,
                   double h, Result& out, const Vec<double, np>* p_guess = nullptr) {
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

    CovarianceStep<Target> cov;
    cov.solve(kb, p, W, h, p_guess);
    out.status = cov.converged ? CovarianceStepStatus::Converged : CovarianceStepStatus::NotConverged;
    // Implicit function theorem at the solution: (I - h ∂f/∂X) dX = dp + h ∂f/∂W dW.
    // Both right-hand sides, I and h ∂f/∂W, in one transposed solve.
    Mat<double, np + 6, np> rhs_t;
    rhs_t.template topRows<np>().setIdentity();
    rhs_t.template bottomRows<6>() = h * cov.rate.dW.transpose();
    cov.lu.solve_transposed_in_place(rhs_t);
    out.p_next = cov.p_next;
    out.P_p = rhs_t.template topRows<np>().transpose();
    const Mat<double, np, 6> dX_dW = rhs_t.template bottomRows<6>().transpose();
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      auto& b = std::get<I>(out.agents);
      b.P_z.noalias() = dX_dW.lazyProduct(b.end_information.dW_dz);
      b.P_u.noalias() = b.P_z.template leftCols<3>().lazyProduct(b.B_u.template middleRows<3>(A::ip));
      b.P_u.noalias() += b.P_z.template rightCols<4>().lazyProduct(b.B_u.template middleRows<4>(A::iq));
    });
  }
};

}  // namespace cotrack
