// Specification of estimate/kalman_bucy.hpp:
// - packing: round trip, index symmetry, diagonal positions, sizes 6/21/45;
// - the derivative equals an independent dense evaluation of
//   A P + P Aᵀ + Q - P Hᵀ W H P, and the fused form equals the prior plus the
//   sum of per-agent contributions;
// - with A = 0, H = I and constant Λ, RK4 on the ODE converges to the analytic
//   steady state P = Λ^{-1/2} (Λ^{1/2} Q Λ^{1/2})^{1/2} Λ^{-1/2} (also for an
//   anisotropic Q), and P stays symmetric positive definite along the way;
// - with Λ = 0: P(t) = P(0) + Q t exactly (constant position), and
//   P(t) = A(t) P(0) A(t)ᵀ + Q(t) for the constant-velocity/-acceleration
//   models, i.e. the same as the discrete filter's prediction;
// - the derivative's Dual Jacobian (w.r.t. p and W) matches central differences.
#include <cotrack/estimate/kalman_bucy.hpp>
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/math/jacobian.hpp>
#include <cotrack/model/target.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <random>

#include "check.hpp"
#include "derivative_check.hpp"

using namespace cotrack;

namespace {

// A = 0, H = I₃, anisotropic (non-diagonal) Q_c: a target model written here.
struct AnisotropicPosition {
  static constexpr int dim = 3;
  Mat3<double> Qc = (Mat3<double>() << 2.0, 0.3, -0.2, 0.3, 0.5, 0.1, -0.2, 0.1, 1.2).finished();
  Mat3<double> A(double) const { return Mat3<double>::Identity(); }
  Mat3<double> Q(double dt) const { return Qc * dt; }
  static Mat<double, 3, 3> H() { return Mat3<double>::Identity(); }
  Mat3<double> A_c() const { return Mat3<double>::Zero(); }
  Mat3<double> Q_c() const { return Qc; }
};
static_assert(TargetMotionModel<AnisotropicPosition>);

// The covariance ODE with a constant fused information W as a DynamicModel
// (nu = 0), so that Rk4 can integrate it.
template <class T>
struct CovarianceOde {
  static constexpr int nx = KalmanBucy<T>::n, nu = 0;
  KalmanBucy<T> kb;
  Mat3<double> W = Mat3<double>::Zero();
  template <class S>
  Vec<S, nx> dynamics(const Vec<S, nx>& p, const Vec<S, 0>&) const {
    return kb.template derivative<S>(p, W.cast<S>());
  }
};

// Camera-like information R⁻¹ = I/f_xy + (1/f_z - 1/f_xy) r rᵀ along unit ray r.
Mat3<double> ray_information(const Vec3<double>& ray, double f_xy, double f_z) {
  const Vec3<double> r = ray.normalized();
  return Mat3<double>::Identity() / f_xy + (1.0 / f_z - 1.0 / f_xy) * r * r.transpose();
}

template <int N>
Mat<double, N, N> spd_sqrt(const Mat<double, N, N>& M) {
  // Dynamic size: one solver instantiation for every N (compile time).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> e{Eigen::MatrixXd(M)};
  return Mat<double, N, N>(e.eigenvectors() * e.eigenvalues().cwiseSqrt().asDiagonal() * e.eigenvectors().transpose());
}

template <int N>
double min_eigenvalue(const Mat<double, N, N>& M) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Eigen::MatrixXd(M)).eigenvalues().minCoeff();
}

template <int N>
Mat<double, N, N> random_spd(std::mt19937& rng, double scale) {
  std::normal_distribution<double> n(0.0, 1.0);
  Mat<double, N, N> G;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) G(i, j) = n(rng);
  return scale * (G * G.transpose() / N + 0.2 * Mat<double, N, N>::Identity());
}

template <class T>
void test_packing() {
  using KB = KalmanBucy<T>;
  constexpr int d = KB::dim;
  static_assert(KB::n == d * (d + 1) / 2);
  static_assert(KB::index(0, 0) == 0 && KB::index(0, d - 1) == d - 1 && KB::index(d - 1, d - 1) == KB::n - 1);
  std::mt19937 rng(1);
  const Mat<double, d, d> P = random_spd<d>(rng, 1.0);
  const Vec<double, KB::n> p = KB::pack(P);
  CHECK_MATRIX_NEAR(KB::unpack(p), P, 0.0);
  bool ok = true;
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) ok = ok && KB::index(i, j) == KB::index(j, i) && p(KB::index(i, j)) == P(i, j);
  CHECK(ok);
  const auto diag = KB::diagonal_indices();
  for (int i = 0; i < d; ++i) CHECK(p(diag[i]) == P(i, i));
  CHECK_NEAR(KB::trace(p), P.trace(), 1e-14);
  const double position_trace = P.template topLeftCorner<3, 3>().trace();
  CHECK_NEAR(KB::position_trace(p), position_trace, 1e-14);
}

template <class T>
void test_derivative_forms(const T& target) {
  using KB = KalmanBucy<T>;
  constexpr int d = KB::dim;
  const KB kb{target};
  std::mt19937 rng(2);
  const Mat<double, d, d> P = random_spd<d>(rng, 0.5);
  const Mat3<double> W1 = ray_information(Vec3<double>(0.3, 0.1, -1.0), 0.02, 2.0);
  const Mat3<double> W2 = 0.7 * ray_information(Vec3<double>(-0.8, 0.2, -0.6), 0.02, 2.0);
  const Mat3<double> W = W1 + W2;
  const Vec<double, KB::n> p = KB::pack(P);

  // Independent dense evaluation.
  const Mat<double, d, d> A = target.A_c();
  const Mat<double, 3, d> H = T::H();
  const Mat<double, d, d> dense = A * P + P * A.transpose() + target.Q_c() - P * H.transpose() * W * H * P;
  const Vec<double, KB::n> dp = kb.derivative(p, W);
  CHECK_MATRIX_NEAR(KB::unpack(dp), dense, 1e-12 * (1 + dense.norm()));
  const Mat<double, d, d> Lambda = KB::information_matrix(W);
  const Mat<double, d, d> Lambda_dense = H.transpose() * W * H;
  CHECK_MATRIX_NEAR(Lambda, Lambda_dense, 0.0);

  // Fused information = prior + Σ per-agent contributions.
  const Vec<double, KB::n> summed = kb.prior_derivative(p) + KB::information_derivative(p, W1) + KB::information_derivative(p, W2);
  CHECK_MATRIX_NEAR(dp, summed, 1e-12 * (1 + dp.norm()));
  const Mat<double, d, d> prior_dense = A * P + P * A.transpose() + target.Q_c();
  CHECK_MATRIX_NEAR(KB::unpack(kb.prior_derivative(p)), prior_dense, 1e-13);

  // Derivatives through the ODE right-hand side: Dual vs central differences.
  const auto f_p = [&](const auto& pp) {
    using S = typename std::decay_t<decltype(pp)>::Scalar;
    return kb.template derivative<S>(pp, W.cast<S>());
  };
  const Mat<double, KB::n, KB::n> Jp = ad_jacobian<KB::n, KB::n>(f_p, p);
  CHECK(cotrack_test::max_fd_error(f_p, p, Jp, 1e-6) < 1e-7);
  Vec<double, 9> w = Eigen::Map<const Vec<double, 9>>(W.data());
  const auto f_w = [&](const auto& ww) {
    using S = typename std::decay_t<decltype(ww)>::Scalar;
    const Mat3<S> Ws = Eigen::Map<const Mat3<S>>(ww.data());
    return kb.template derivative<S>(p.template cast<S>().eval(), Ws);
  };
  const Mat<double, KB::n, 9> Jw = ad_jacobian<KB::n, 9>(f_w, w);
  CHECK(cotrack_test::max_fd_error(f_w, w, Jw, 1e-6) < 1e-7);
}

// A = 0, H = I, constant Λ: P(t) → Λ^{-1/2} (Λ^{1/2} Q Λ^{1/2})^{1/2} Λ^{-1/2}.
template <class T>
void test_steady_state(const T& target, const char* name) {
  using KB = KalmanBucy<T>;
  CovarianceOde<T> ode{KB{target}, Mat3<double>::Zero()};
  ode.W = ray_information(Vec3<double>(0.5, 0.0, -1.0), 0.05, 0.5) + 0.8 * ray_information(Vec3<double>(-0.3, 0.6, -1.0), 0.05, 0.5);
  const Rk4<CovarianceOde<T>> rk(ode);
  const Mat3<double> Q = target.Q_c();
  const Mat3<double> Ls = spd_sqrt<3>(ode.W), Lis = Ls.inverse();
  const Mat3<double> P_ss = Lis * spd_sqrt<3>((Ls * Q * Ls).eval()) * Lis;
  // The steady state solves the algebraic Riccati equation Q = P Λ P.
  CHECK_MATRIX_NEAR((P_ss * ode.W * P_ss), Q, 1e-10);

  Vec<double, 6> p = KB::pack(Mat3<double>(4.0 * Mat3<double>::Identity()));
  double worst_min_eig = 1e300, worst_asym = 0;
  for (int k = 0; k < 2000; ++k) {
    p = rk.step(p, Vec<double, 0>(), 0.01);
    const Mat3<double> P = KB::unpack(p);
    worst_min_eig = std::min(worst_min_eig, min_eigenvalue<3>(P));
    worst_asym = std::max(worst_asym, (P - P.transpose()).norm());
  }
  const Mat3<double> P = KB::unpack(p);
  std::printf("  steady state %s: |P - P_ss| = %.2e, min eigenvalue along the way %.3e\n", name, (P - P_ss).norm(), worst_min_eig);
  CHECK_MATRIX_NEAR(P, P_ss, 1e-9);
  CHECK(worst_min_eig > 0.0);
  CHECK(worst_asym == 0.0);
}

// Λ = 0: the ODE's solution is the exact discretisation of the target model.
template <class T>
void test_no_information(const T& target, double tol, const char* name) {
  using KB = KalmanBucy<T>;
  constexpr int d = KB::dim;
  const CovarianceOde<T> ode{KB{target}, Mat3<double>::Zero()};
  const Rk4<CovarianceOde<T>> rk(ode);
  std::mt19937 rng(5);
  const Mat<double, d, d> P0 = random_spd<d>(rng, 0.3);
  Vec<double, KB::n> p = KB::pack(P0);
  const double h = 0.01;
  const int steps = 150;
  for (int k = 0; k < steps; ++k) p = rk.step(p, Vec<double, 0>(), h);
  const double t = h * steps;
  const Mat<double, d, d> A = target.A(t);
  const Mat<double, d, d> expected = A * P0 * A.transpose() + target.Q(t);
  const double err = (KB::unpack(p) - expected).norm() / expected.norm();
  std::printf("  no information %s: relative error after %.2f s = %.2e\n", name, t, err);
  CHECK(err <= tol);
}

}  // namespace

template struct cotrack::KalmanBucy<ConstantPosition>;
template struct cotrack::KalmanBucy<ConstantVelocity>;
template struct cotrack::KalmanBucy<ConstantAcceleration>;
template struct cotrack::KalmanBucy<AnisotropicPosition>;

int main() {
  static_assert(KalmanBucy<ConstantPosition>::n == 6);
  static_assert(KalmanBucy<ConstantVelocity>::n == 21);
  static_assert(KalmanBucy<ConstantAcceleration>::n == 45);
  test_packing<ConstantPosition>();
  test_packing<ConstantVelocity>();
  test_packing<ConstantAcceleration>();

  test_derivative_forms(ConstantPosition{.noise_scale = 0.5});
  test_derivative_forms(ConstantVelocity{.noise_scale = 0.2});
  test_derivative_forms(ConstantAcceleration{.noise_scale = 0.1});
  test_derivative_forms(AnisotropicPosition{});

  test_steady_state(ConstantPosition{.noise_scale = 0.8}, "ConstantPosition");
  test_steady_state(AnisotropicPosition{}, "anisotropic Q");
  {
    // docs/decisions.md, decision 8: for Q = q I the steady state is √q Λ^{-1/2}.
    const double q = 0.8;
    const Mat3<double> W = ray_information(Vec3<double>(0.5, 0.0, -1.0), 0.05, 0.5) +
                           0.8 * ray_information(Vec3<double>(-0.3, 0.6, -1.0), 0.05, 0.5);
    const Mat3<double> P = std::sqrt(q) * spd_sqrt<3>(W).inverse();
    CHECK_MATRIX_NEAR((P * W * P), (q * Mat3<double>::Identity()), 1e-12);
  }

  // Constant position, Λ = 0: P(t) = P(0) + Q t, exactly (RK4 is exact here).
  test_no_information(ConstantPosition{.noise_scale = 0.7}, 1e-14, "ConstantPosition");
  // Constant velocity: the Lyapunov operator is nilpotent of order 3, so RK4 is exact too.
  test_no_information(ConstantVelocity{.noise_scale = 0.7}, 1e-13, "ConstantVelocity");
  // Constant acceleration: RK4 misses only the h⁵ term.
  test_no_information(ConstantAcceleration{.noise_scale = 0.7}, 1e-9, "ConstantAcceleration");
  return cotrack_test::report("kalman_bucy");
}
