// Specification of solve/detail/fixed_rows_product.hpp, the register-blocked
// product behind condensing's per-agent recursions, against Eigen's product:
// - for the quadrotor's shapes (16 x 17, 17 x 13, 4 x 17, 6 x 6) and others
//   (13 x 17, 7 x 5, 1 x 3: every split of an odd row count into packets), every
//   column count from 0 to 2W + 3 and the horizon's 76, and the register blocks
//   W = 1, 3 and 8 (the three builds' choices) as well as this build's default:
//   C = A B to 1e-15 of ‖A‖‖B‖, and fixed_rows_product_add's C += A B to 1e-15
//   of ‖A‖‖B‖ + ‖C‖ from a random C;
// - with leading dimensions larger than the blocks: rows of C from R on and its
//   columns from `cols` on keep their contents (NaN sentinels stay NaN, and
//   NaN in A's or B's unused rows and columns does not leak in);
// - dynamic_rows_product, the run-time row count's switch, takes 1 to 16 rows
//   and refuses 0, 17 and 18 without writing; with K = kRunTimeDepth it takes
//   the depth at run time (1 to 40 here).
#include <cotrack/solve/detail/fixed_rows_product.hpp>

#include <cmath>
#include <limits>
#include <random>

#include "check.hpp"
#include "random_matrix.hpp"

using namespace cotrack;

namespace {
std::mt19937 rng(11);
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

Eigen::MatrixXd random_matrix(int rows, int cols) { return cotrack_test::random_normal_matrix(rng, rows, cols); }

/// A (R x K) and B (K x cols) inside larger NaN-filled arrays, C inside a
/// NaN-filled array (random in its R x cols block when accumulating): the
/// product over the blocks, the rest untouched.
template <int R, int K, int W, bool Accumulate>
void check_product(int cols) {
  constexpr int pad = 3;
  Eigen::MatrixXd A = Eigen::MatrixXd::Constant(R + pad, K + 1, kNan);
  Eigen::MatrixXd B = Eigen::MatrixXd::Constant(K + pad, cols + 1, kNan);
  Eigen::MatrixXd C = Eigen::MatrixXd::Constant(R + pad, cols + 2, kNan);
  A.topLeftCorner(R, K) = random_matrix(R, K);
  B.topLeftCorner(K, cols) = random_matrix(K, cols);
  const int lda = static_cast<int>(A.rows()), ldb = static_cast<int>(B.rows()), ldc = static_cast<int>(C.rows());
  Eigen::MatrixXd expected = A.topLeftCorner(R, K) * B.topLeftCorner(K, cols);
  double scale = std::max(1.0, A.topLeftCorner(R, K).norm() * B.topLeftCorner(K, cols).norm());
  if constexpr (Accumulate) {
    C.topLeftCorner(R, cols) = random_matrix(R, cols);
    expected += C.topLeftCorner(R, cols);
    scale += C.topLeftCorner(R, cols).norm();
    detail::fixed_rows_product_add<R, K, W>(A.data(), lda, B.data(), ldb, cols, C.data(), ldc);
  } else {
    detail::fixed_rows_product<R, K, W>(A.data(), lda, B.data(), ldb, cols, C.data(), ldc);
  }
  CHECK(C.topLeftCorner(R, cols).allFinite());
  CHECK((C.topLeftCorner(R, cols) - expected).norm() <= 1e-15 * scale);
  CHECK(C.bottomRows(pad).array().isNaN().all());
  CHECK(C.rightCols(2).array().isNaN().all());
}

template <int R, int K, int W>
void check_all_column_counts() {
  for (int cols = 0; cols <= 2 * W + 3; ++cols) {
    check_product<R, K, W, false>(cols);
    check_product<R, K, W, true>(cols);
  }
  check_product<R, K, W, false>(76);
  check_product<R, K, W, true>(76);
}

template <int R, int K>
void check_shape() {
  check_all_column_counts<R, K, 1>();
  check_all_column_counts<R, K, 3>();
  check_all_column_counts<R, K, 8>();
  check_all_column_counts<R, K, detail::kFixedRowsBlock>();
}
/// dynamic_rows_product<K> for every row count 0..18: rows 1..16 as the fixed
/// kernel (C = A B, or C += A B), any other count refused with C untouched.
template <int K, bool Accumulate>
void check_dynamic_rows() {
  constexpr int cols = 11, lda = 20;
  for (int rows = 0; rows <= 18; ++rows) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Constant(lda, K, kNan);
    A.topRows(rows) = random_matrix(rows, K);
    const Eigen::MatrixXd B = random_matrix(K, cols);
    Eigen::MatrixXd C = Eigen::MatrixXd::Constant(lda, cols, kNan);
    C.topRows(rows) = random_matrix(rows, cols);
    const Eigen::MatrixXd before = C;
    const bool done =
        detail::dynamic_rows_product<K, Accumulate>(rows, A.data(), lda, B.data(), K, cols, C.data(), lda);
    CHECK(done == (rows >= 1 && rows <= 16));
    if (!done) {
      CHECK(C.topRows(rows) == before.topRows(rows));
      continue;
    }
    Eigen::MatrixXd expected = A.topRows(rows) * B;
    if (Accumulate) expected += before.topRows(rows);
    const double scale = 1.0 + A.topRows(rows).norm() * B.norm() + before.topRows(rows).norm();
    CHECK((C.topRows(rows) - expected).norm() <= 1e-15 * scale);
    CHECK(C.bottomRows(lda - rows).array().isNaN().all());
  }
}
/// dynamic_rows_product<kRunTimeDepth> for depths 1..40: as Eigen's product.
template <bool Accumulate>
void check_run_time_depth() {
  constexpr int cols = 13, lda = 9;
  for (int depth : {1, 2, 5, 17, 40}) {
    for (int rows : {1, 3, 8, 9}) {
      const Eigen::MatrixXd A = random_matrix(lda, depth), B = random_matrix(depth, cols);
      Eigen::MatrixXd C = random_matrix(lda, cols);
      const Eigen::MatrixXd before = C;
      CHECK((detail::dynamic_rows_product<detail::kRunTimeDepth, Accumulate>(rows, A.data(), lda, B.data(), depth,
                                                                            cols, C.data(), lda, depth)));
      Eigen::MatrixXd expected = A.topRows(rows) * B;
      if (Accumulate) expected += before.topRows(rows);
      const double scale = 1.0 + A.topRows(rows).norm() * B.norm() + before.topRows(rows).norm();
      CHECK((C.topRows(rows) - expected).norm() <= 1e-15 * scale);
      CHECK(C.bottomRows(lda - rows) == before.bottomRows(lda - rows));
    }
  }
}
}  // namespace

int main() {
  check_shape<16, 17>();
  check_shape<13, 17>();
  check_shape<17, 13>();
  check_shape<4, 17>();
  check_shape<7, 5>();
  check_shape<6, 6>();
  check_shape<1, 3>();
  check_dynamic_rows<6, false>();
  check_dynamic_rows<3, true>();
  check_run_time_depth<false>();
  check_run_time_depth<true>();
  std::printf("register block of this build: %d columns\n", detail::kFixedRowsBlock);
  return cotrack_test::report("fixed_rows_product");
}
