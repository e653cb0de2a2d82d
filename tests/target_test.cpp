// Specification of model/target.hpp: the three kinematic target models satisfy
// TargetMotionModel; A(dt) is the matrix exponential of A_c (checked against
// its power series) and a semigroup; Q(dt) is the exact Van Loan integral
// (checked against Gauss-Legendre quadrature), symmetric positive definite, and
// composes like the covariance ODE; the continuous and discrete forms agree to
// first order in dt, where Q(dt) is table 4.2.
#include <cotrack/model/concepts.hpp>
#include <cotrack/model/target.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>

#include "check.hpp"

using namespace cotrack;

template struct cotrack::KinematicTarget<0>;
template struct cotrack::KinematicTarget<1>;
template struct cotrack::KinematicTarget<2>;
template struct cotrack::KinematicTarget<3>;

static_assert(TargetMotionModel<ConstantPosition>);
static_assert(TargetMotionModel<ConstantVelocity>);
static_assert(TargetMotionModel<ConstantAcceleration>);
static_assert(ConstantPosition::dim == 3 && ConstantVelocity::dim == 6 && ConstantAcceleration::dim == 9);

namespace {

// exp(M) by its power series; exact after dim terms for nilpotent M.
template <int N>
Mat<double, N, N> series_exp(const Mat<double, N, N>& M) {
  Mat<double, N, N> sum = Mat<double, N, N>::Identity(), term = Mat<double, N, N>::Identity();
  for (int k = 1; k <= N + 1; ++k) {
    term = term * M / double(k);
    sum += term;
  }
  return sum;
}

// ∫₀^dt e^{A τ} Q e^{Aᵀ τ} dτ by 5-point Gauss-Legendre (exact for the
// polynomial integrands of degree ≤ 9 that these models have).
template <int N>
Mat<double, N, N> quadrature_q(const Mat<double, N, N>& Ac, const Mat<double, N, N>& Qc, double dt) {
  const double x[5] = {0.0, -0.5384693101056831, 0.5384693101056831, -0.9061798459386640, 0.9061798459386640};
  const double w[5] = {0.5688888888888889, 0.4786286704993665, 0.4786286704993665, 0.2369268850561891,
                       0.2369268850561891};
  Mat<double, N, N> sum = Mat<double, N, N>::Zero();
  for (int i = 0; i < 5; ++i) {
    const double tau = 0.5 * dt * (x[i] + 1.0);
    const Mat<double, N, N> F = series_exp<N>(Ac * tau);
    sum += 0.5 * dt * w[i] * F * Qc * F.transpose();
  }
  return sum;
}

template <class T>
void check_model(const T& model, const char* name) {
  constexpr int n = T::dim;
  using M = Mat<double, n, n>;
  std::printf("  model %s (dim %d, noise_scale %.2f)\n", name, n, model.noise_scale);
  const M Ac = model.A_c(), Qc = model.Q_c();

  // Continuous-time pair: chain of integrators, table 4.2 scaling.
  for (int i = 0; i < n / 3; ++i) {
    const Mat3<double> block = Qc.template block<3, 3>(3 * i, 3 * i);
    const Mat3<double> expected = model.noise_scale * std::pow(10.0, i) * Mat3<double>::Identity();
    CHECK_MATRIX_NEAR(block, expected, 1e-12);
  }
  CHECK_NEAR((Qc - Qc.diagonal().asDiagonal().toDenseMatrix()).norm(), 0.0, 0.0);

  // H selects the position.
  const Mat<double, 3, n> H = T::H();
  CHECK_MATRIX_NEAR(H.template leftCols<3>(), Mat3<double>::Identity(), 0.0);
  CHECK_NEAR(H.template rightCols<n - 3>().norm(), 0.0, 0.0);

  for (double dt : {0.001, 0.05, 0.3, 1.7}) {
    const M A = model.A(dt), Q = model.Q(dt);
    // A(dt) = exp(A_c dt).
    const M A_series = series_exp<n>(Ac * dt);
    CHECK_MATRIX_NEAR(A, A_series, 1e-13);
    // Q(dt) = Van Loan integral.
    const M Q_quad = quadrature_q<n>(Ac, Qc, dt);
    CHECK_MATRIX_NEAR(Q, Q_quad, 1e-11 * (1.0 + Q.norm()));
    // Q symmetric positive definite for dt > 0 (Q_c is).
    CHECK_MATRIX_NEAR(Q, Q.transpose(), 0.0);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig{Eigen::MatrixXd(Q)};  // one instantiation for every size
    CHECK(eig.eigenvalues().minCoeff() > 0.0);
    // Semigroups: A(t1) A(t2) = A(t1 + t2); Q(t1 + t2) = A(t2) Q(t1) A(t2)ᵀ + Q(t2),
    // which is the covariance ODE's flow with no information.
    for (double dt2 : {0.02, 0.4}) {
      const M lhs = A * model.A(dt2);
      CHECK_MATRIX_NEAR(lhs, model.A(dt + dt2), 1e-13);
      const M composed = model.A(dt2) * Q * model.A(dt2).transpose() + model.Q(dt2);
      CHECK_MATRIX_NEAR(composed, model.Q(dt + dt2), 1e-12 * (1.0 + composed.norm()));
    }
  }
  CHECK_MATRIX_NEAR(model.A(0.0), M::Identity(), 0.0);
  CHECK_NEAR(model.Q(0.0).norm(), 0.0, 0.0);

  // Consistency for small dt: (A(dt) - I)/dt → A_c and Q(dt)/dt → Q_c (table
  // 4.2 literally), with first-order errors.
  for (double dt : {1e-3, 1e-4}) {
    const M dA = (model.A(dt) - M::Identity()) / dt - Ac;
    const M dQ = model.Q(dt) / dt - Qc;
    CHECK(dA.norm() <= 2.0 * dt * (1.0 + Ac.norm()));
    CHECK(dQ.norm() <= 2.0 * dt * 100.0 * (1.0 + Qc.norm()));
  }
}

}  // namespace

int main() {
  check_model(ConstantPosition{}, "ConstantPosition");
  check_model(ConstantVelocity{}, "ConstantVelocity");
  check_model(ConstantAcceleration{}, "ConstantAcceleration");
  check_model(ConstantVelocity{.noise_scale = 0.25}, "ConstantVelocity");
  check_model(ConstantAcceleration{.noise_scale = 3.0}, "ConstantAcceleration");
  check_model(KinematicTarget<3>{.noise_scale = 0.1}, "KinematicTarget<3>");

  // Hand-derived closed forms (per axis) as an independent spot check.
  {
    const double dt = 0.5, q = 2.0;
    const ConstantVelocity cv{.noise_scale = q};
    const Mat<double, 6, 6> Q = cv.Q(dt);
    CHECK_NEAR(Q(0, 0), q * dt + 10 * q * dt * dt * dt / 3, 1e-14);
    CHECK_NEAR(Q(0, 3), 10 * q * dt * dt / 2, 1e-14);
    CHECK_NEAR(Q(3, 3), 10 * q * dt, 1e-14);
    CHECK_NEAR(Q(0, 1), 0.0, 0.0);  // axes uncoupled
    const ConstantAcceleration ca{.noise_scale = q};
    const Mat<double, 9, 9> Qa = ca.Q(dt), Aa = ca.A(dt);
    const double t2 = dt * dt, t3 = t2 * dt, t4 = t3 * dt, t5 = t4 * dt;
    CHECK_NEAR(Qa(1, 1), q * dt + 10 * q * t3 / 3 + 100 * q * t5 / 20, 1e-13);
    CHECK_NEAR(Qa(1, 4), 10 * q * t2 / 2 + 100 * q * t4 / 8, 1e-13);
    CHECK_NEAR(Qa(1, 7), 100 * q * t3 / 6, 1e-13);
    CHECK_NEAR(Qa(4, 4), 10 * q * dt + 100 * q * t3 / 3, 1e-13);
    CHECK_NEAR(Qa(4, 7), 100 * q * t2 / 2, 1e-13);
    CHECK_NEAR(Qa(7, 7), 100 * q * dt, 1e-13);
    // Table 4.1 prints dt² in the position-acceleration block; kinematics says dt²/2.
    CHECK_NEAR(Aa(2, 8), t2 / 2, 0.0);
    CHECK_NEAR(Aa(2, 5), dt, 0.0);
    CHECK_NEAR(Aa(5, 8), dt, 0.0);
    // Constant position: table 4.2 exactly.
    const ConstantPosition cp{.noise_scale = q};
    CHECK_MATRIX_NEAR(cp.Q(dt), (q * dt * Mat3<double>::Identity()), 1e-15);
    CHECK_MATRIX_NEAR(cp.A(dt), Mat3<double>::Identity(), 0.0);
  }
  return cotrack_test::report("target");
}
