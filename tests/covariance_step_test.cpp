// Specification of the embedded filter's implicit covariance step
// (CovarianceStep in ocp/coupled_step.hpp) against the Kalman-Bucy ODE as
// KalmanBucy::derivative states it (estimate/kalman_bucy.hpp), not against the
// rate function the step's Newton iteration zeroes:
// - The step is backward Euler for dP/dt = derivative(P, W): X - p - h·derivative(X, W)
//   is at rounding level relative to the equation's terms. ConstantPosition
//   (A_c = 0, H = I) takes the closed form there, for covariances from 1e-6 to
//   1 m², no camera, one camera (information weak along its line of sight) or
//   several, repeated eigenvalues of RᵀWR, and steps from 1 ms to 0.5 s;
//   eigenvalue spreads of RᵀWR up to 1e7 (where it decomposes RᵀWR by Jacobi
//   rotations instead of interpolating); X is positive definite; with no camera
//   X = p + h Q_c exactly; a covariance that is not positive definite or an
//   indefinite W is left to Newton's method.
// - It integrates that ODE: n steps of h/n converge to a fine RK4 integration of
//   derivative() at first order, and their Richardson extrapolation agrees with
//   it to second order; the ODE's equilibrium, found by integrating it to steady
//   state, is kept by a step of any length.
// - The derivatives it leaves for the implicit function theorem match central
//   differences of the solution in p and in W.
// - A drifting 3-D target (A_c ≠ 0) and ConstantVelocity go through Newton's
//   method and reach the same residual; non-finite input is not converged.
#include <cotrack/math/quaternion.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/ocp/coupled_step.hpp>

#include <Eigen/Cholesky>

#include <limits>
#include <random>
#include <vector>

#include "check.hpp"
#include "derivative_check.hpp"

using namespace cotrack;

namespace {
std::mt19937 rng(17);

/// A 3-D target that relaxes towards the origin: A_c = -0.5 I, so no closed form.
struct DriftingTarget {
  static constexpr int dim = 3;
  Mat3<double> A_c() const { return -0.5 * Mat3<double>::Identity(); }
  Mat3<double> Q_c() const { return Mat3<double>::Identity(); }
  static Mat<double, 3, 3> H() { return Mat3<double>::Identity(); }
  Mat3<double> A(double dt) const { return std::exp(-0.5 * dt) * Mat3<double>::Identity(); }
  Mat3<double> Q(double dt) const { return (1 - std::exp(-dt)) * Mat3<double>::Identity(); }
};

template <int D>
Mat<double, D, D> random_spd(double scale) {
  std::normal_distribution<double> n;
  Mat<double, D, D> a;
  for (int j = 0; j < D; ++j)
    for (int i = 0; i < D; ++i) a(i, j) = n(rng);
  return scale * (a * a.transpose() / D + 0.1 * Mat<double, D, D>::Identity());
}

/// Information of `cameras` random cameras, each like a camera's v R⁻¹: strong
/// across its line of sight d (pixels), weak along it (depth).
Mat3<double> random_information(int cameras) {
  std::normal_distribution<double> n;
  Mat3<double> W = Mat3<double>::Zero();
  for (int c = 0; c < cameras; ++c) {
    const Vec3<double> d = Vec3<double>(n(rng), n(rng), n(rng)).normalized();
    W += 3.6e4 * (Mat3<double>::Identity() - d * d.transpose()) + 10.0 * d * d.transpose();
  }
  return W;
}

/// ‖X - p - h·derivative(X, W)‖ relative to the size of the equation's terms
/// ‖X‖ + ‖p‖ + h ‖A_c X + X A_cᵀ‖ + h ‖Q_c‖ + h ‖X HᵀWH X‖ (full matrices): with
/// strong information hXΛX and p nearly cancel, so rounding is relative to them.
template <class Target>
double relative_residual(const KalmanBucy<Target>& kb, const Vec<double, KalmanBucy<Target>::n>& p,
                         const Mat3<double>& W, double h, const Vec<double, KalmanBucy<Target>::n>& X) {
  using KB = KalmanBucy<Target>;
  using MatD = Mat<double, KB::dim, KB::dim>;
  const auto G = (X - p - h * kb.template derivative<double>(X, W)).eval();
  const MatD Xm = KB::template unpack<double>(X);
  const MatD AX = kb.target.A_c() * Xm;
  const MatD XLX = Xm * Target::H().transpose() * W * Target::H() * Xm;
  const double terms = Xm.norm() + KB::template unpack<double>(p).norm() +
                       h * ((AX + AX.transpose()).norm() + kb.target.Q_c().norm() + XLX.norm());
  return G.norm() / terms;
}

template <class Target>
bool positive_definite(const Vec<double, KalmanBucy<Target>::n>& X) {
  const auto P = KalmanBucy<Target>::template unpack<double>(X);
  return Eigen::LLT<std::decay_t<decltype(P)>>(P).info() == Eigen::Success;
}

void closed_form_solves_the_step() {
  using KB = KalmanBucy<ConstantPosition>;
  const KB kb{ConstantPosition{}};
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const double scale = std::pow(10.0, -6.0 + 6.0 * (trial % 7) / 6.0);
    const double h = std::vector<double>{1e-3, 0.01, 0.05, 0.5}[trial % 4];
    const Vec<double, 6> p = KB::pack<double>(random_spd<3>(scale));
    const Mat3<double> W = random_information(trial % 4);
    Vec<double, 6> X = Vec<double, 6>::Zero();
    CHECK(CovarianceStep<ConstantPosition>::closed_form(kb, p, W, h, X));
    worst = std::max(worst, relative_residual(kb, p, W, h, X));
    CHECK(positive_definite<ConstantPosition>(X));
    CovarianceStep<ConstantPosition> step;
    step.solve(kb, p, W, h, nullptr, trial % 2 == 0);
    CHECK(step.converged);
    CHECK(relative_residual(kb, p, W, h, step.p_next) <= 1e-13);
  }
  // Repeated eigenvalues of M = RᵀWR, where the closed form interpolates at
  // equal nodes: P = σ²I with W = cI (a triple eigenvalue) or one camera's W (a
  // double one), and no camera (M = 0).
  for (const double sigma2 : {1e-6, 1e-2, 1.0})
    for (const double h : {1e-3, 0.05, 0.5})
      for (const Mat3<double>& W : {Mat3<double>(3.6e4 * Mat3<double>::Identity()), random_information(1),
                                    Mat3<double>(Mat3<double>::Zero())}) {
        const Vec<double, 6> p = KB::pack<double>((sigma2 * Mat3<double>::Identity()).eval());
        Vec<double, 6> X = Vec<double, 6>::Zero();
        CHECK(CovarianceStep<ConstantPosition>::closed_form(kb, p, W, h, X));
        worst = std::max(worst, relative_residual(kb, p, W, h, X));
        CHECK(positive_definite<ConstantPosition>(X));
      }
  std::printf("closed form: worst relative residual %.2e\n", worst);
  CHECK(worst <= 1e-13);
  // No camera: X = p + h Q_c.
  const Vec<double, 6> p = KB::pack<double>(random_spd<3>(1e-2));
  CovarianceStep<ConstantPosition> step;
  step.solve(kb, p, Mat3<double>::Zero(), 0.05, nullptr, false);
  CHECK_MATRIX_NEAR(step.p_next, (p + 0.05 * KB::pack<double>(kb.target.Q_c())).eval(), 1e-17);
  // C = p + h Q_c not positive definite: no closed form.
  Vec<double, 6> X = Vec<double, 6>::Zero();
  CHECK(!CovarianceStep<ConstantPosition>::closed_form(kb, -p, random_information(1), 1e-3, X));
  CHECK(X.isZero(0.0));
  // Eigenvalue spreads of RᵀWR so wide that interpolation would amplify rounding
  // beyond kMaxRoundingGain go through M's Jacobi eigen-decomposition: at
  // 1e3 : 1 : 1e-3 and 1e4 : 1 : 1e-3 with P = I and h = 0.5 s that leaves
  // residuals of 1.4e-14 and 1.4e-13, where interpolating would leave 1.4e-13
  // and 2e-11.
  for (const double top : {1e3, 1e4}) {
    const Mat3<double> Q = quat_to_rotation<double>(Vec4<double>(0.9, 0.1, -0.3, 0.3).normalized());
    const Mat3<double> W_wide = Q * Vec3<double>(top, 1.0, 1e-3).asDiagonal() * Q.transpose();
    const Vec<double, 6> p_unit = KB::pack<double>(Mat3<double>::Identity());
    Vec<double, 6> X_wide;
    CHECK(CovarianceStep<ConstantPosition>::closed_form(kb, p_unit, W_wide, 0.5, X_wide));
    CHECK(relative_residual(kb, p_unit, W_wide, 0.5, X_wide) <= 1e-12);
    CHECK(positive_definite<ConstantPosition>(X_wide));
  }
  // Nor an indefinite W (no real root), which no camera produces.
  CHECK(!CovarianceStep<ConstantPosition>::closed_form(kb, p, (-random_information(1)).eval(), 0.5, X));
  CHECK(X.isZero(0.0));
}

/// ∂X/∂p = (I - h ∂f/∂X)⁻¹ and ∂X/∂W = (I - h ∂f/∂X)⁻¹ h ∂f/∂W from the step's
/// rate and LU, against central differences of the solution.
void derivatives_match_finite_differences() {
  using KB = KalmanBucy<ConstantPosition>;
  const KB kb{ConstantPosition{}};
  const double h = 0.05;
  for (int trial = 0; trial < 10; ++trial) {
    const Vec<double, 6> p = KB::pack<double>(random_spd<3>(1e-2));
    const Mat3<double> W = random_information(1 + trial % 3);
    CovarianceStep<ConstantPosition> step;
    step.solve(kb, p, W, h, nullptr, true);
    CHECK(step.converged);
    const Mat<double, 6, 6> dX_dp = step.lu.inverse();
    const Mat<double, 6, 6> dX_dW = step.lu.solve((h * step.rate.dW).eval());
    auto in_p = [&](const Vec<double, 6>& q) {
      CovarianceStep<ConstantPosition> s;
      s.solve(kb, q, W, h, nullptr, false);
      return s.p_next;
    };
    // W's unique entries (00, 01, 02, 11, 12, 22), scaled to O(1) for differencing,
    // with steps of 1e-5: at 1e-6 the solution's rounding (a few 1e-15 of X) makes
    // one case of the ten miss the tolerance (2.5e-5; 3e-6 at 1e-5).
    Vec<double, 6> w;
    for (int e = 0; e < 6; ++e) w(e) = W(detail::kSym3Row[e], detail::kSym3Col[e]) / 1e4;
    auto in_w = [&](const Vec<double, 6>& v) {
      Mat3<double> Wv;
      for (int e = 0; e < 6; ++e) {
        Wv(detail::kSym3Row[e], detail::kSym3Col[e]) = 1e4 * v(e);
        Wv(detail::kSym3Col[e], detail::kSym3Row[e]) = 1e4 * v(e);
      }
      CovarianceStep<ConstantPosition> s;
      s.solve(kb, p, Wv, h, nullptr, false);
      return (s.p_next * 1e6).eval();  // X ~ 1e-5..1e-3: scale to O(1) entries
    };
    CHECK(cotrack_test::max_fd_error(in_p, p, dX_dp, 1e-7) <= 1e-6);
    CHECK(cotrack_test::max_fd_error(in_w, w, (dX_dW * 1e10).eval(), 1e-5) <= 1e-5);
  }
}

/// Newton's method from the starting point: converged, residual at rounding
/// level, positive definite.
template <class Target>
void newton_converges() {
  using KB = KalmanBucy<Target>;
  const KB kb{Target{}};
  const Vec<double, KB::n> p = KB::template pack<double>(random_spd<KB::dim>(1e-2));
  const Mat3<double> W = random_information(2);
  CovarianceStep<Target> step;
  step.solve(kb, p, W, 0.05, nullptr, true);
  CHECK(step.converged);
  CHECK(relative_residual(kb, p, W, 0.05, step.p_next) <= 1e-13);
  CHECK(positive_definite<Target>(step.p_next));
}

void newton_handles_the_rest() {
  {
    const KalmanBucy<DriftingTarget> kb{DriftingTarget{}};
    Vec<double, 6> X = Vec<double, 6>::Zero();
    const Vec<double, 6> p = KalmanBucy<DriftingTarget>::pack<double>(random_spd<3>(1e-2));
    CHECK(!CovarianceStep<DriftingTarget>::closed_form(kb, p, random_information(2), 0.05, X));  // A_c ≠ 0
  }
  newton_converges<DriftingTarget>();
  newton_converges<ConstantVelocity>();
  {
    const KalmanBucy<ConstantPosition> kb{ConstantPosition{}};
    Vec<double, 6> p = KalmanBucy<ConstantPosition>::pack<double>(random_spd<3>(1e-2));
    p(1) = std::numeric_limits<double>::quiet_NaN();
    CovarianceStep<ConstantPosition> step;
    step.solve(kb, p, random_information(1), 0.05, nullptr, true);
    CHECK(!step.converged);
  }
}

/// dP/dt = derivative(P, W) over [0, t] by classical RK4 in m equal steps.
template <class Target>
Vec<double, KalmanBucy<Target>::n> rk4_flow(const KalmanBucy<Target>& kb, Vec<double, KalmanBucy<Target>::n> p,
                                            const Mat3<double>& W, double t, int m) {
  using V = Vec<double, KalmanBucy<Target>::n>;
  const double dt = t / m;
  for (int i = 0; i < m; ++i) {
    const V k1 = kb.template derivative<double>(p, W);
    const V k2 = kb.template derivative<double>(V(p + 0.5 * dt * k1), W);
    const V k3 = kb.template derivative<double>(V(p + 0.5 * dt * k2), W);
    const V k4 = kb.template derivative<double>(V(p + dt * k3), W);
    p += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return p;
}

/// n steps of length h/n, each solved by CovarianceStep.
template <class Target>
Vec<double, KalmanBucy<Target>::n> implicit_steps(const KalmanBucy<Target>& kb, Vec<double, KalmanBucy<Target>::n> p,
                                                  const Mat3<double>& W, double h, int n, bool& converged) {
  CovarianceStep<Target> step;
  for (int i = 0; i < n; ++i) {
    step.solve(kb, p, W, h / n, nullptr, false);
    converged = converged && step.converged;
    p = step.p_next;
  }
  return p;
}

/// The step integrates the Kalman-Bucy ODE: over h = 50 ms with strong
/// information (relaxation rates of several 100 s⁻¹, so one step is far from
/// the flow), n = 1000 and 2000 steps of h/n (h/n·rate < 0.04) approach the fine
/// RK4 flow P(h) with error ~ c/n, and the Richardson extrapolation
/// 2 X_2n - X_n removes that first-order term.
template <class Target>
void steps_converge_to_the_flow(int cameras) {
  using KB = KalmanBucy<Target>;
  const KB kb{Target{}};
  const double h = 0.05;
  const Vec<double, KB::n> p = KB::template pack<double>(random_spd<KB::dim>(1e-2));
  const Mat3<double> W = random_information(cameras);
  // The reference: 4000 RK4 steps (h·rate ≈ 5e-3 each), confirmed by 2000.
  const Vec<double, KB::n> flow = rk4_flow(kb, p, W, h, 4000);
  const double flow_error = (rk4_flow(kb, p, W, h, 2000) - flow).norm() / flow.norm();
  bool converged = true;
  const Vec<double, KB::n> X1 = implicit_steps(kb, p, W, h, 1, converged);
  const Vec<double, KB::n> Xn = implicit_steps(kb, p, W, h, 1000, converged);
  const Vec<double, KB::n> X2n = implicit_steps(kb, p, W, h, 2000, converged);
  CHECK(converged);
  const double e1 = (X1 - flow).norm() / flow.norm(), en = (Xn - flow).norm() / flow.norm(),
               e2n = (X2n - flow).norm() / flow.norm();
  const double extrapolated = (2 * X2n - Xn - flow).norm() / flow.norm();
  std::printf("flow (%d cameras, dim %d): RK4 2000 vs 4000 steps %.1e; implicit steps 1: %.2e, 1000: %.2e, "
              "2000: %.2e (ratio %.3f), extrapolated %.2e\n",
              cameras, KB::dim, flow_error, e1, en, e2n, en / e2n, extrapolated);
  // Observed over these cases: RK4 agreement ≤ 1.1e-12, e1/en ≥ 340, ratio
  // within 0.017 of 2, extrapolated ≤ 0.017 e2n and ≤ 1.9e-7 (its remainder is
  // O(1/n²), so it shrinks against e2n as 1/n).
  CHECK(flow_error <= 1e-11);
  CHECK(e1 > 100 * en);                      // one step of 50 ms is not the flow: this is not trivial
  CHECK(std::abs(en / e2n - 2.0) <= 0.05);   // first order
  CHECK(extrapolated <= 0.05 * e2n);         // the first-order term is all there is to leading order
  CHECK(extrapolated <= 1e-6);
}

/// The ODE's equilibrium P∞ (derivative(P∞, W) = 0), found by integrating it to
/// steady state with RK4, is a fixed point of the step at every step length:
/// backward Euler keeps equilibria exactly, which the NMPC's quasi-steady
/// perception cost relies on (file comment of ocp/coupled_step.hpp).
template <class Target>
void equilibrium_is_kept() {
  using KB = KalmanBucy<Target>;
  const KB kb{Target{}};
  const Mat3<double> W = random_information(3);  // every direction observed: P∞ exists
  // Slowest relaxation for 3 random cameras is 2√(qλ_min) with λ_min ≥ ~10 m⁻²,
  // so 10 s of flow is 60+ time constants.
  const Vec<double, KB::n> P_inf = rk4_flow(kb, KB::template pack<double>(random_spd<KB::dim>(1e-2)), W, 10.0, 100000);
  const double stationarity = kb.template derivative<double>(P_inf, W).norm() / kb.target.Q_c().norm();
  CHECK(stationarity <= 1e-11);
  for (const double h : {1e-3, 0.05, 0.5}) {
    CovarianceStep<Target> step;
    step.solve(kb, P_inf, W, h, nullptr, false);
    CHECK(step.converged);
    const double moved = (step.p_next - P_inf).norm() / P_inf.norm();
    std::printf("equilibrium (dim %d, h = %g s): |derivative(P_inf)|/|Q_c| %.1e, step moved it by %.1e\n", KB::dim, h,
                stationarity, moved);
    CHECK(moved <= 1e-12);
  }
}
}  // namespace

int main() {
  closed_form_solves_the_step();
  derivatives_match_finite_differences();
  newton_handles_the_rest();
  steps_converge_to_the_flow<ConstantPosition>(1);
  steps_converge_to_the_flow<ConstantPosition>(3);
  steps_converge_to_the_flow<DriftingTarget>(2);
  steps_converge_to_the_flow<ConstantVelocity>(2);
  equilibrium_is_kept<ConstantPosition>();
  equilibrium_is_kept<DriftingTarget>();
  equilibrium_is_kept<ConstantVelocity>();
  return cotrack_test::report("covariance_step");
}
