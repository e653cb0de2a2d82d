// Specification of the embedded filter's implicit covariance step
// (CovarianceStep in ocp/coupled_step.hpp): X - p - h f_P(X, W) = 0.
// - ConstantPosition (A_c = 0, H = I) takes the closed form: its residual is at
//   rounding level and X is positive definite, for covariances from 1e-6 to 1 m²,
//   no camera, one camera (information weak along its line of sight) or several,
//   repeated eigenvalues of RᵀWR, and steps from 1 ms to 0.5 s;
//   eigenvalue spreads of RᵀWR up to 1e7 (where it decomposes RᵀWR by Jacobi
//   rotations instead of interpolating); with no camera X = p + h Q_c exactly; a
//   covariance that is not positive definite or an indefinite W is left to
//   Newton's method.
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

/// ‖X - p - h f_P(X, W)‖ relative to the size of the equation's terms
/// ‖X‖ + ‖p‖ + h ‖A_c X + X A_cᵀ‖ + h ‖Q_c‖ + h ‖XΛX‖ (full matrices): with strong
/// information hXΛX and p nearly cancel, so rounding is relative to them.
template <class Target>
double relative_residual(const KalmanBucy<Target>& kb, const Vec<double, KalmanBucy<Target>::n>& p,
                         const Mat3<double>& W, double h, const Vec<double, KalmanBucy<Target>::n>& X) {
  using KB = KalmanBucy<Target>;
  const auto G = (X - p - h * covariance_rate_value(kb, X, W)).eval();
  const auto Xm = KB::template unpack<double>(X);
  const auto AX = (kb.target.A_c() * Xm).eval();
  const auto XLX = (Xm * information_times(W, Xm)).eval();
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
}  // namespace

int main() {
  closed_form_solves_the_step();
  derivatives_match_finite_differences();
  newton_handles_the_rest();
  return cotrack_test::report("covariance_step");
}
