// Specification of math/symmetric_eigen3.hpp: for symmetric 3x3 matrices of
// every kind (random, repeated and zero eigenvalues, rank one, diagonal, wide
// dynamic range) V diag(λ) Vᵀ reproduces M and V is orthogonal, both to
// rounding; non-finite input gives non-finite output.
#include <cotrack/math/symmetric_eigen3.hpp>

#include <cotrack/math/quaternion.hpp>

#include <algorithm>
#include <limits>
#include <random>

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
  return cotrack_test::report("symmetric_eigen3");
}
