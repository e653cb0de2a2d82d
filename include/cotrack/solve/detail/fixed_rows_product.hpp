#pragma once
// C = A B for a small compile-time number of rows R and depth K and a run-time
// number of columns, on raw column-major storage: the recursion Γ(k+1, ·) =
// A_k Γ(k, ·) of condensing (solve/condense.hpp), 16 x 17 times 17 x 4k for a
// quadrotor. Eigen sends these shapes to its general GEMM, whose packing costs
// about as much as the multiply-adds at this size. Here a block of W columns of
// C stays in vector registers while A's columns stream from L1, so each load of
// A serves W multiply-adds.
//
// W follows the registers the build has (32 x 512 bit with AVX-512, 16 x 256 bit
// with AVX, 16 x 128 bit otherwise). Measured for R = 16, K = 17 against Eigen's
// product (best of 50 runs of 2000, on this repository's 2-core AVX-512 machine):
// 8, 40 and 76 columns took 42 / 212 / 451 against 192 / 611 / 1126 ns with
// -O3 -march=native (W = 8); 96 / 426 / 824 against 152 / 598 / 1141 ns with
// -O3 -mavx2 -mfma (W = 3); 220 / 1098 / 2115 against 300 / 1291 / 2450 ns with
// -O2 for plain x86-64 (W = 1).

#include "cotrack/math/types.hpp"

namespace cotrack::detail {

/// Columns of C per register block for this build's SIMD registers.
#if defined(EIGEN_VECTORIZE_AVX512)
inline constexpr int kFixedRowsBlock = 8;
#elif defined(EIGEN_VECTORIZE_AVX)
inline constexpr int kFixedRowsBlock = 3;
#else
inline constexpr int kFixedRowsBlock = 1;
#endif

/// C(0:R, 0:W) = A(0:R, 0:K) B(0:K, 0:W), the block in registers.
template <int R, int K, int W>
inline void fixed_rows_product_block(const double* A, int lda, const double* B, int ldb, double* C,
                                     int ldc) noexcept {
  Mat<double, R, W> acc = Mat<double, R, W>::Zero();
  for (int l = 0; l < K; ++l) {
    const Eigen::Map<const Vec<double, R>> a(A + l * lda);
    // Unrolled so that every column of acc gets its own registers, also at -O2.
#pragma GCC unroll 16
    for (int w = 0; w < W; ++w) acc.col(w) += a * B[w * ldb + l];
  }
  for (int w = 0; w < W; ++w) Eigen::Map<Vec<double, R>>(C + w * ldc) = acc.col(w);
}

/// C(0:R, j) = A(0:R, 0:K) B(0:K, j) for 0 ≤ j < cols, all column-major with
/// leading dimensions lda ≥ R, ldb ≥ K and ldc ≥ R. C must not overlap A or B;
/// its rows from R on and its columns from cols on are left untouched.
template <int R, int K, int W = kFixedRowsBlock>
inline void fixed_rows_product(const double* A, int lda, const double* B, int ldb, int cols, double* C,
                               int ldc) noexcept {
  static_assert(R > 0 && K > 0 && W > 0, "fixed_rows_product: R, K and W must be positive");
  int j = 0;
  for (; j + W <= cols; j += W) fixed_rows_product_block<R, K, W>(A, lda, B + j * ldb, ldb, C + j * ldc, ldc);
  for (; j < cols; ++j) fixed_rows_product_block<R, K, 1>(A, lda, B + j * ldb, ldb, C + j * ldc, ldc);
}

}  // namespace cotrack::detail
