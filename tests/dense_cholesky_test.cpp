// Specification of solve/detail/dense_cholesky.hpp, the dense QP's factorisation
// and the Gauss-Newton rank update of the condensed Hessian, against Eigen:
// - lower_outer_product_update: C -= P Pᵀ (or +=) on C's lower triangle, to
//   1e-15 of ‖P‖² + ‖C‖, for a compile-time depth (16, the Cholesky panel) and
//   run-time depths 1 to 40, sizes 1 to 161 (every remainder of the row blocks
//   and of the stage's column chunks), inside larger arrays: C's strict upper
//   triangle and everything outside the n × n block keep their contents (NaN
//   sentinels stay NaN); a run-time depth above kMaxOuterProductDepth is
//   refused with C untouched, and depth 0 changes nothing;
// - cholesky_in_place: L Lᵀ = H to 1e-14 ‖H‖ and L equal to Eigen's LLT factor
//   to 1e-12, for sizes 1 to 161 (partial panels, one panel, several), the
//   strict upper triangle untouched; the index of the first failing pivot of
//   an indefinite matrix;
// - lower_solve_in_place and lower_transpose_solve_in_place: L X = B and
//   Lᵀ X = B against Eigen's triangular solves, to 1e-12 relative, for sizes 1
//   to 641 (the eight-agent QP) and 1 to 300 right-hand sides (every remainder
//   of the panels and of the stage's chunks), inside a larger array whose other
//   entries keep their contents; neither allocates (malloc-level count).
#include "alloc_counter.hpp"

#include <cotrack/solve/detail/dense_cholesky.hpp>

#include <Eigen/Cholesky>

#include <cmath>
#include <limits>
#include <random>

#include "check.hpp"
#include "random_matrix.hpp"

using namespace cotrack;

namespace {
std::mt19937 rng(23);
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

Eigen::MatrixXd random_matrix(int rows, int cols) { return cotrack_test::random_normal_matrix(rng, rows, cols); }

/// C (n x n, random lower triangle, NaN above and around) ∓= P Pᵀ, with P and C
/// inside larger arrays.
template <int K, bool Add>
void check_outer_product(int n, int depth) {
  constexpr int pad = 5;
  Eigen::MatrixXd P = Eigen::MatrixXd::Constant(n + pad, depth + 1, kNan);
  P.topLeftCorner(n, depth) = random_matrix(n, depth);
  Eigen::MatrixXd C = Eigen::MatrixXd::Constant(n + pad, n + 2, kNan);
  C.topLeftCorner(n, n).triangularView<Eigen::Lower>() = random_matrix(n, n);
  const Eigen::MatrixXd before = C;
  const Eigen::MatrixXd before_lower = before.topLeftCorner(n, n).triangularView<Eigen::Lower>();
  const Eigen::MatrixXd outer = P.topLeftCorner(n, depth) * P.topLeftCorner(n, depth).transpose();
  const bool done = detail::lower_outer_product_update<K, Add>(P.data(), static_cast<int>(P.rows()), n, C.data(),
                                                              static_cast<int>(C.rows()), depth);
  CHECK(done);
  const Eigen::MatrixXd expected = before_lower + (Add ? 1.0 : -1.0) * outer;
  const double scale = 1.0 + P.topLeftCorner(n, depth).squaredNorm() + before_lower.norm();
  Eigen::MatrixXd lower_error = Eigen::MatrixXd::Zero(n, n);
  lower_error.triangularView<Eigen::Lower>() = C.topLeftCorner(n, n) - expected;
  CHECK(lower_error.allFinite());
  CHECK(lower_error.norm() <= 1e-15 * scale);
  bool upper_untouched = true;
  for (int j = 1; j < n; ++j)
    for (int i = 0; i < j; ++i) upper_untouched = upper_untouched && std::isnan(C(i, j));
  CHECK(upper_untouched);
  CHECK(C.bottomRows(pad).array().isNaN().all());
  CHECK(C.rightCols(2).array().isNaN().all());
}

void check_outer_product_limits() {
  const int n = 9, too_deep = detail::kMaxOuterProductDepth + 1;
  const Eigen::MatrixXd P = random_matrix(n, too_deep);
  Eigen::MatrixXd C = random_matrix(n, n);
  const Eigen::MatrixXd before = C;
  CHECK(!(detail::lower_outer_product_update<detail::kRunTimeDepth, true>(P.data(), n, n, C.data(), n, too_deep)));
  CHECK(C == before);
  CHECK((detail::lower_outer_product_update<detail::kRunTimeDepth, true>(P.data(), n, n, C.data(), n, 0)));
  CHECK(C == before);
}

/// A symmetric positive definite n x n matrix with condition number about 1e3.
Eigen::MatrixXd random_spd(int n) {
  const Eigen::MatrixXd M = random_matrix(n, n);
  return M * M.transpose() / n + 1e-3 * Eigen::MatrixXd::Identity(n, n) + Eigen::MatrixXd::Identity(n, n) * 0.5;
}

void check_cholesky(int n) {
  const Eigen::MatrixXd H = random_spd(n);
  Eigen::MatrixXd a = H;
  a.triangularView<Eigen::StrictlyUpper>().setConstant(kNan);
  CHECK(detail::cholesky_in_place(a, 1e-12) == -1);
  const Eigen::MatrixXd L = a.triangularView<Eigen::Lower>();
  CHECK((L * L.transpose() - H).norm() <= 1e-14 * H.norm() * n);
  const Eigen::MatrixXd reference = H.llt().matrixL();
  CHECK((L - reference).norm() <= 1e-12 * reference.norm());
  bool upper_untouched = true;
  for (int j = 1; j < n; ++j)
    for (int i = 0; i < j; ++i) upper_untouched = upper_untouched && std::isnan(a(i, j));
  CHECK(upper_untouched);
}

/// Positive definite except for one direction: the first pivot that fails is
/// the one of that row.
void check_indefinite(int n, int bad) {
  const Eigen::MatrixXd L = random_spd(n).llt().matrixL();
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  d(bad) = -1.0;
  Eigen::MatrixXd a = L * d.asDiagonal() * L.transpose();
  CHECK_NEAR(detail::cholesky_in_place(a, 1e-12), bad, 0);
}
void check_triangular_solves(int n, int cols) {
  const Eigen::MatrixXd L = random_spd(n).llt().matrixL();
  const Eigen::MatrixXd B = cotrack_test::random_normal_matrix(rng, n, cols);
  // X inside a larger array (leading dimension n + 3, a NaN column either side).
  Eigen::MatrixXd storage = Eigen::MatrixXd::Constant(n + 3, cols + 2, kNan);
  auto X = storage.block(1, 1, n, cols);
  X = B;
  long allocations = 0;
  {
    cotrack_test::AllocationCounter count;
    detail::lower_solve_in_place(L.data(), n, n, X.data(), static_cast<int>(storage.outerStride()), cols);
    allocations += count.allocations();
  }
  const Eigen::MatrixXd expected = L.triangularView<Eigen::Lower>().solve(B);
  CHECK(((X - expected).norm() <= 1e-12 * (1 + expected.norm())));
  X = B;
  {
    cotrack_test::AllocationCounter count;
    detail::lower_transpose_solve_in_place(L.data(), n, n, X.data(), static_cast<int>(storage.outerStride()), cols);
    allocations += count.allocations();
  }
  const Eigen::MatrixXd expected_t = L.transpose().triangularView<Eigen::Upper>().solve(B);
  CHECK(((X - expected_t).norm() <= 1e-12 * (1 + expected_t.norm())));
  CHECK(allocations == 0);
  // Nothing outside X was written.
  CHECK(storage.row(0).array().isNaN().all());
  CHECK(storage.bottomRows(2).array().isNaN().all());
  CHECK(storage.col(0).array().isNaN().all() && storage.col(cols + 1).array().isNaN().all());
}
}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());
  for (int n : {1, 2, 7, 8, 9, 15, 16, 17, 33, 63, 64, 65, 80, 129, 161}) {
    check_outer_product<16, false>(n, 16);
    check_outer_product<16, true>(n, 16);
    for (int depth : {1, 3, 15, 20, 40}) {
      check_outer_product<detail::kRunTimeDepth, true>(n, depth);
      check_outer_product<detail::kRunTimeDepth, false>(n, depth);
    }
    check_cholesky(n);
  }
  check_outer_product_limits();
  check_indefinite(40, 0);
  check_indefinite(40, 17);
  check_indefinite(40, 39);
  for (int n : {1, 7, 31, 32, 33, 65, 100, 641})
    for (int cols : {1, 5, 64, 65, 300}) check_triangular_solves(n, cols);
  return cotrack_test::report("dense_cholesky");
}
