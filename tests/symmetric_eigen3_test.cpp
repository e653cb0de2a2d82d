// Specification of math/symmetric_eigen3.hpp.
// symmetric_eigen3 (Jacobi): for symmetric 3x3 matrices of every kind (random,
// repeated and zero eigenvalues, rank one, diagonal, wide dynamic range)
// V diag(λ) Vᵀ reproduces M and V is orthogonal, both to rounding; non-finite
// input gives non-finite output.
// symmetric_eigenvalues3 (trigonometric), against Eigen's SelfAdjointEigenSolver
// (Householder tridiagonalisation and QR):
// - random symmetric matrices from 1e-6 to 1e3 in scale, definite or not, and
//   well separated spectra over eight decades or with one eigenvalue near zero:
//   every eigenvalue to 1e-14 ‖M‖, in ascending order; two eigenvalues δ apart:
//   to 10 ε‖M‖²/δ;
// - equal eigenvalues (M = qI exactly: exact; a random rotation of qI, a double
//   eigenvalue, a rank-one matrix): the simple eigenvalue and the sum of the
//   pair to 1e-14 ‖M‖, each of the pair to the √ε level the header states
//   (1e-7 ‖M‖);
// - only the upper triangle is read; non-finite input gives non-finite output.
#include <cotrack/math/symmetric_eigen3.hpp>

#include <cotrack/math/quaternion.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include "check.hpp"

using namespace cotrack;

namespace {
std::mt19937 rng(5);

/// ‖V diag(λ) Vᵀ - M‖ and ‖VᵀV - I‖ at rounding level, relative to ‖M‖.
void check_decomposition(const Mat3<double>& M) {
  const SymmetricEigen3 e = symmetric_eigen3(M);
  const Mat3<double> rebuilt = e.vectors * e.values.asDiagonal() * e.vectors.transpose();
  CHECK((rebuilt - M).norm() <= 1e-14 * std::max(M.norm(), 1e-300));
  CHECK((e.vectors.transpose() * e.vectors - Mat3<double>::Identity()).norm() <= 1e-14);
}

Mat3<double> random_symmetric(double scale) {
  std::normal_distribution<double> n;
  Mat3<double> a;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) a(i, j) = n(rng);
  return scale * (a + a.transpose());
}

/// Q diag(d) Qᵀ with a random rotation Q: prescribed (possibly repeated) eigenvalues.
Mat3<double> with_eigenvalues(const Vec3<double>& d) {
  std::normal_distribution<double> n;
  const Vec4<double> q = Vec4<double>(n(rng), n(rng), n(rng), n(rng)).normalized();
  const Mat3<double> Q = quat_to_rotation<double>(q);
  return Q * d.asDiagonal() * Q.transpose();
}
Vec3<double> reference_eigenvalues(const Mat3<double>& M) {
  return Eigen::SelfAdjointEigenSolver<Mat3<double>>(M, Eigen::EigenvaluesOnly).eigenvalues();  // ascending
}

/// Largest error of the eigenvalues relative to ‖M‖ (absolute for M = 0).
double worst_error(const Mat3<double>& M) {
  const Vec3<double> got = symmetric_eigenvalues3(M);
  CHECK(got(0) <= got(1) + 1e-15 * M.norm() && got(1) <= got(2) + 1e-15 * M.norm());
  return (got - reference_eigenvalues(M)).cwiseAbs().maxCoeff() / std::max(M.norm(), 1e-300);
}

void random_and_wide_spectra() {
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial)
    worst = std::max(worst, worst_error(random_symmetric(std::pow(10.0, -6.0 + 9.0 * (trial % 10) / 9.0))));
  for (const Vec3<double>& d : {Vec3<double>(4, -1, 0.5), Vec3<double>(1e8, -3e7, 2e7), Vec3<double>(-2, 7, 1e-9)})
    for (int trial = 0; trial < 20; ++trial) worst = std::max(worst, worst_error(with_eigenvalues(d)));
  std::printf("distinct eigenvalues: worst error %.2e of ||M||\n", worst);
  CHECK(worst <= 1e-14);
  CHECK_MATRIX_NEAR(symmetric_eigenvalues3(Vec3<double>(3, -1, 2).asDiagonal()), Vec3<double>(-1, 2, 3), 1e-15);
  // Two eigenvalues δ = 1 apart at ‖M‖ ≈ 5e4: the ε‖M‖²/δ the header states.
  double worst_close = 0;
  for (int trial = 0; trial < 20; ++trial)
    worst_close = std::max(worst_close, worst_error(with_eigenvalues(Vec3<double>(3.6e4, 3.6e4 - 1, 10))));
  std::printf("eigenvalues 1 apart at 3.6e4: worst error %.2e of ||M||\n", worst_close);
  CHECK(worst_close <= 10 * std::numeric_limits<double>::epsilon() * 5.1e4);
}

void repeated_eigenvalues() {
  CHECK(symmetric_eigenvalues3(Mat3<double>::Zero()) == Vec3<double>::Zero());
  CHECK(symmetric_eigenvalues3(2.5 * Mat3<double>::Identity()) == Vec3<double>::Constant(2.5));
  double worst_pair = 0, worst_rest = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const double pair = std::vector<double>{2, 0.5, -3, 1e-3, 0}[trial % 5];
    const double single = std::vector<double>{2, 7, 2 + 1e-9, -1, 1e8, 5}[(trial / 5) % 6];  // 2 with 2: triple
    const Mat3<double> M = with_eigenvalues(Vec3<double>(pair, pair, single));
    const Vec3<double> got = symmetric_eigenvalues3(M);
    const Vec3<double> want = reference_eigenvalues(M);
    const double norm = M.norm();
    // Which eigenvalue is the simple one: the one farther from the pair.
    const int simple = std::abs(want(0) - pair) > std::abs(want(2) - pair) ? 0 : 2;
    worst_rest = std::max(worst_rest, std::abs(got(simple) - want(simple)) / norm);
    worst_rest = std::max(worst_rest, std::abs(got.sum() - want.sum()) / norm);
    worst_pair = std::max(worst_pair, (got - want).cwiseAbs().maxCoeff() / norm);
  }
  std::printf("repeated eigenvalues: each %.2e, simple one and sum %.2e of ||M||\n", worst_pair, worst_rest);
  CHECK(worst_rest <= 1e-14);
  CHECK(worst_pair <= 1e-7);
}

void reads_upper_triangle_and_propagates_nan() {
  Mat3<double> upper = with_eigenvalues(Vec3<double>(1, 2, 3));
  const Mat3<double> full = upper;
  upper.triangularView<Eigen::StrictlyLower>().setConstant(99);
  CHECK(symmetric_eigenvalues3(upper) == symmetric_eigenvalues3(full));
  for (int entry = 0; entry < 9; ++entry) {
    if (entry % 3 > entry / 3) continue;  // lower triangle: not read
    Mat3<double> bad = Mat3<double>::Identity();
    bad(entry % 3, entry / 3) = std::numeric_limits<double>::quiet_NaN();
    CHECK(!symmetric_eigenvalues3(bad).allFinite());
    bad(entry % 3, entry / 3) = std::numeric_limits<double>::infinity();
    CHECK(!symmetric_eigenvalues3(bad).allFinite());
  }
}
}  // namespace

int main() {
  for (int trial = 0; trial < 200; ++trial) check_decomposition(random_symmetric(trial % 2 ? 1e-6 : 1e3));
  check_decomposition(Mat3<double>::Zero());
  check_decomposition(Mat3<double>::Identity());
  check_decomposition(Vec3<double>(3, -1, 2).asDiagonal());
  check_decomposition(with_eigenvalues(Vec3<double>(2, 2, 2)));        // all equal
  check_decomposition(with_eigenvalues(Vec3<double>(1, 1, 1 + 1e-12)));  // nearly equal
  check_decomposition(with_eigenvalues(Vec3<double>(5, 0, 0)));        // rank one
  check_decomposition(with_eigenvalues(Vec3<double>(1e8, 1e-4, 0)));   // wide dynamic range
  // The eigenvalues themselves, for a prescribed spectrum.
  const SymmetricEigen3 e = symmetric_eigen3(with_eigenvalues(Vec3<double>(4, -1, 0.5)));
  Vec3<double> sorted = e.values;
  std::sort(sorted.data(), sorted.data() + 3);
  CHECK_MATRIX_NEAR(sorted, Vec3<double>(-1, 0.5, 4), 1e-14);
  // Only the upper triangle is read.
  Mat3<double> upper = with_eigenvalues(Vec3<double>(1, 2, 3));
  const Mat3<double> full = upper;
  upper.triangularView<Eigen::StrictlyLower>().setConstant(99);
  CHECK_MATRIX_NEAR(symmetric_eigen3(upper).values, symmetric_eigen3(full).values, 1e-15);
  Mat3<double> bad = Mat3<double>::Identity();
  bad(0, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(!symmetric_eigen3(bad).values.allFinite() || !symmetric_eigen3(bad).vectors.allFinite());
  random_and_wide_spectra();
  repeated_eigenvalues();
  reads_upper_triangle_and_propagates_nan();
  return cotrack_test::report("symmetric_eigen3");
}
