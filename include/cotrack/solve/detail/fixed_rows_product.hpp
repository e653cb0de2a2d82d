#pragma once
// C = A B (or C += A B) for a small compile-time number of rows R and depth K
// and a run-time number of columns, on raw column-major storage: the per-agent
// products of condensing (solve/condense.hpp), such as Γ(k+1, ·) = A_k Γ(k, ·),
// 16 x 17 times 17 x 4k for a quadrotor, or the cost-to-go's 17 x 13 times
// 13 x 13. Eigen sends these shapes to its general GEMM, whose packing costs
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

/// Columns of C per register block for this build's SIMD registers, and the
/// doubles in one of those registers.
#if defined(EIGEN_VECTORIZE_AVX512)
inline constexpr int kFixedRowsBlock = 8;
inline constexpr int kRowPacket = 8;
#elif defined(EIGEN_VECTORIZE_AVX)
inline constexpr int kFixedRowsBlock = 3;
inline constexpr int kRowPacket = 4;
#else
inline constexpr int kFixedRowsBlock = 1;
inline constexpr int kRowPacket = 2;
#endif

/// Rows Offset .. Offset + Rows of a register block of W columns of C. Eigen
/// vectorises a fixed-size column only when a packet size divides its length,
/// so a block of R rows is split into whole packets and the binary digits of
/// the remainder (17 = 16 + 1, 13 = 8 + 4 + 1): every piece runs in full
/// registers, none in scalar code.
template <int Rows, int Offset, int W>
struct RowPiece {
  Mat<double, Rows, W> acc;
  void zero() { acc.setZero(); }
  void load(const double* C, int ldc) {
    for (int w = 0; w < W; ++w) acc.col(w) = Eigen::Map<const Vec<double, Rows>>(C + w * ldc + Offset);
  }
  // acc += A(rows, l) B(l, 0:W), with a_col = A(0, l).
  void add(const double* a_col, const double* B, int ldb, int l) {
    const Eigen::Map<const Vec<double, Rows>> a(a_col + Offset);
    // Unrolled so that every column of acc gets its own registers, also at -O2.
#pragma GCC unroll 16
    for (int w = 0; w < W; ++w) acc.col(w) += a * B[w * ldb + l];
  }
  void store(double* C, int ldc) const {
    for (int w = 0; w < W; ++w) Eigen::Map<Vec<double, Rows>>(C + w * ldc + Offset) = acc.col(w);
  }
};

/// An empty piece (the remainder has no such digit).
template <int Offset, int W>
struct RowPiece<0, Offset, W> {
  void zero() {}
  void load(const double*, int) {}
  void add(const double*, const double*, int, int) {}
  void store(double*, int) const {}
};

/// A depth K of 0 stands for a depth known only at run time (the `depth` argument).
inline constexpr int kRunTimeDepth = 0;

/// C(0:R, 0:W) = A(0:R, 0:K) B(0:K, 0:W), or += if Accumulate; the block in registers.
template <int R, int K, int W, bool Accumulate>
inline void fixed_rows_product_block(const double* A, int lda, const double* B, int ldb, double* C, int ldc,
                                     int depth) noexcept {
  constexpr int R0 = R / kRowPacket * kRowPacket, rest = R % kRowPacket;
  constexpr int R1 = rest & 4, R2 = rest & 2, R3 = rest & 1;
  RowPiece<R0, 0, W> p0;
  RowPiece<R1, R0, W> p1;
  RowPiece<R2, R0 + R1, W> p2;
  RowPiece<R3, R0 + R1 + R2, W> p3;
  if constexpr (Accumulate) {
    p0.load(C, ldc), p1.load(C, ldc), p2.load(C, ldc), p3.load(C, ldc);
  } else {
    p0.zero(), p1.zero(), p2.zero(), p3.zero();
  }
  const int k_end = K == kRunTimeDepth ? depth : K;
  for (int l = 0; l < k_end; ++l) {
    const double* a = A + l * lda;
    p0.add(a, B, ldb, l), p1.add(a, B, ldb, l), p2.add(a, B, ldb, l), p3.add(a, B, ldb, l);
  }
  p0.store(C, ldc), p1.store(C, ldc), p2.store(C, ldc), p3.store(C, ldc);
}

/// The column loop of both entry points: full register blocks, then single columns.
template <int R, int K, int W, bool Accumulate>
inline void fixed_rows_product_columns(const double* A, int lda, const double* B, int ldb, int cols, double* C,
                                       int ldc, int depth = K) noexcept {
  static_assert(R > 0 && K >= 0 && W > 0, "fixed_rows_product: R and W must be positive, K not negative");
  int j = 0;
  for (; j + W <= cols; j += W)
    fixed_rows_product_block<R, K, W, Accumulate>(A, lda, B + j * ldb, ldb, C + j * ldc, ldc, depth);
  for (; j < cols; ++j)
    fixed_rows_product_block<R, K, 1, Accumulate>(A, lda, B + j * ldb, ldb, C + j * ldc, ldc, depth);
}

/// C(0:R, j) = A(0:R, 0:K) B(0:K, j) for 0 ≤ j < cols, all column-major with
/// leading dimensions lda ≥ R, ldb ≥ K and ldc ≥ R. C must not overlap A or B;
/// its rows from R on and its columns from cols on are left untouched.
template <int R, int K, int W = kFixedRowsBlock>
inline void fixed_rows_product(const double* A, int lda, const double* B, int ldb, int cols, double* C,
                               int ldc) noexcept {
  fixed_rows_product_columns<R, K, W, false>(A, lda, B, ldb, cols, C, ldc);
}

/// C(0:R, j) += A(0:R, 0:K) B(0:K, j) for 0 ≤ j < cols; otherwise as
/// fixed_rows_product.
template <int R, int K, int W = kFixedRowsBlock>
inline void fixed_rows_product_add(const double* A, int lda, const double* B, int ldb, int cols, double* C,
                                   int ldc) noexcept {
  fixed_rows_product_columns<R, K, W, true>(A, lda, B, ldb, cols, C, ldc);
}

/// fixed_rows_product (or _add if Accumulate) for a row count known only at run
/// time, 1 ≤ rows ≤ MaxR: one instantiation per count. Returns false, writing
/// nothing, for any other count (the caller falls back to a general product).
/// K = kRunTimeDepth takes the depth from `depth`.
template <int K, bool Accumulate, int MaxR = 16, int R = 1>
inline bool dynamic_rows_product(int rows, const double* A, int lda, const double* B, int ldb, int cols, double* C,
                                 int ldc, int depth = K) noexcept {
  if (rows == R) {
    fixed_rows_product_columns<R, K, kFixedRowsBlock, Accumulate>(A, lda, B, ldb, cols, C, ldc, depth);
    return true;
  }
  if constexpr (R < MaxR) {
    return dynamic_rows_product<K, Accumulate, MaxR, R + 1>(rows, A, lda, B, ldb, cols, C, ldc, depth);
  } else {
    return false;
  }
}

}  // namespace cotrack::detail
