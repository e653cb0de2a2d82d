// Specification of math/fixed_cholesky.hpp: for random positive definite
// matrices L is lower triangular and L Lᵀ reproduces A to rounding; only A's
// lower triangle is read; indefinite, singular and non-finite matrices are
// refused.
#include <cotrack/math/fixed_cholesky.hpp>

#include <limits>
#include <random>

#include "check.hpp"

using namespace cotrack;

namespace {
std::mt19937 rng(23);

template <int D>
Mat<double, D, D> random_spd() {
  std::normal_distribution<double> n;
  Mat<double, D, D> a;
  for (int j = 0; j < D; ++j)
    for (int i = 0; i < D; ++i) a(i, j) = n(rng);
  return a * a.transpose() + 1e-3 * Mat<double, D, D>::Identity();
}

template <int D>
void factorises() {
  for (int trial = 0; trial < 100; ++trial) {
    Mat<double, D, D> A = random_spd<D>();
    Mat<double, D, D> L;
    CHECK(fixed_cholesky(A, L));
    CHECK(L.template triangularView<Eigen::StrictlyUpper>().toDenseMatrix().isZero(0.0));
    CHECK((L * L.transpose() - A).norm() <= 1e-13 * A.norm());
    A.template triangularView<Eigen::StrictlyUpper>().setConstant(99);  // ignored
    Mat<double, D, D> L2;
    CHECK(fixed_cholesky(A, L2) && L2 == L);
  }
}
}  // namespace

int main() {
  factorises<3>();
  factorises<6>();
  factorises<9>();
  Mat3<double> L;
  CHECK(!fixed_cholesky(Vec3<double>(1, -1, 1).asDiagonal().toDenseMatrix(), L));  // indefinite
  CHECK(!fixed_cholesky(Vec3<double>(1, 0, 1).asDiagonal().toDenseMatrix(), L));   // singular
  Mat3<double> bad = Mat3<double>::Identity();
  bad(2, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(!fixed_cholesky(bad, L));
  bad(2, 1) = 0;
  bad(0, 0) = std::numeric_limits<double>::infinity();
  CHECK(!fixed_cholesky(bad, L));
  return cotrack_test::report("fixed_cholesky");
}
