// Specification of math/fixed_lu.hpp: solutions of random systems have
// residuals at rounding level, pivoting handles a zero leading entry, the
// inverse times the matrix is the identity, the transposed solve (right-hand
// sides as rows) agrees with the plain one, and singular or non-finite input is
// reported and yields non-finite solutions rather than plausible ones.
#include <cotrack/math/fixed_lu.hpp>

#include <limits>
#include <random>

#include "check.hpp"

using namespace cotrack;

namespace {
std::mt19937 rng(11);

template <int N, int C>
Mat<double, N, C> random_matrix() {
  std::normal_distribution<double> n;
  Mat<double, N, C> m;
  for (int j = 0; j < C; ++j)
    for (int i = 0; i < N; ++i) m(i, j) = n(rng);
  return m;
}

/// Random systems of size N: relative residual ‖AX - B‖ / (‖A‖‖X‖) at rounding level.
template <int N>
void random_systems() {
  for (int trial = 0; trial < 100; ++trial) {
    const Mat<double, N, N> a = random_matrix<N, N>();
    const Mat<double, N, 3> b = random_matrix<N, 3>();
    FixedLu<N> lu;
    CHECK(lu.compute(a));
    const Mat<double, N, 3> x = lu.solve(b);
    CHECK((a * x - b).norm() <= 1e-12 * a.norm() * x.norm());
    const Vec<double, N> y = lu.solve(Vec<double, N>(b.col(1)));
    CHECK((y - x.col(1)).norm() <= 1e-12 * x.col(1).norm());
    CHECK((lu.inverse() * a - Mat<double, N, N>::Identity()).norm() <= 1e-11 * a.norm() * lu.inverse().norm());
    // The transposed solve: right-hand sides as rows, the same eliminations.
    Mat<double, N + 3, N> bt;
    bt.template topRows<3>() = b.transpose();
    bt.template bottomRows<N>().setIdentity();
    lu.solve_transposed_in_place(bt);
    CHECK((a * bt.template topRows<3>().transpose() - b).norm() <= 1e-12 * a.norm() * x.norm());
    CHECK_MATRIX_NEAR(bt.template topRows<3>().transpose(), x, 1e-13 * x.norm());
    CHECK_MATRIX_NEAR(bt.template bottomRows<N>().transpose(), lu.inverse(), 1e-13 * lu.inverse().norm());
  }
}
}  // namespace

int main() {
  random_systems<2>();
  random_systems<6>();
  random_systems<21>();

  // A zero leading pivot needs row exchanges; without them the first step divides by zero.
  Mat3<double> a;
  a << 0, 2, 1,  //
      1, 1, 0,   //
      3, 0, 1;
  FixedLu<3> lu;
  CHECK(lu.compute(a));
  const Vec3<double> b(1, 2, 3);
  CHECK_MATRIX_NEAR(a * lu.solve(b), b, 1e-14);

  // Default state: the factorisation of the identity.
  const FixedLu<3> identity;
  CHECK_MATRIX_NEAR(identity.solve(b), b, 0.0);

  // Singular and non-finite matrices are reported; their solutions are not finite.
  // This singular matrix eliminates exactly (small integers), so its last
  // pivot is exactly zero: compute() must say so, and solve() must not return a
  // plausible answer to the system it cannot solve.
  Mat3<double> singular = a;
  singular.row(2) = singular.row(0) + singular.row(1);
  const Vec3<double> outside_range(1, 2, 4);  // row 2 of the system contradicts rows 0 + 1
  CHECK(!lu.compute(singular));
  CHECK(!lu.solve(outside_range).allFinite());
  Mat3<double> zero = Mat3<double>::Zero();
  CHECK(!lu.compute(zero));
  CHECK(!lu.solve(b).allFinite());
  Mat3<double> nan = a;
  nan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(!lu.compute(nan));
  CHECK(!lu.solve(b).allFinite());
  return cotrack_test::report("fixed_lu");
}
