#pragma once
// In-place dense Cholesky factorisation H = L Lᵀ without heap allocation.

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

#include "cotrack/solve/detail/fixed_rows_product.hpp"

namespace cotrack::detail {

/// Largest run-time depth lower_outer_product_update takes.
inline constexpr int kMaxOuterProductDepth = 128;

/// C -= P Pᵀ (or += if Add) on the lower triangle of C (n × n, column-major,
/// leading dimension ldc) for P (n × K, leading dimension ldp), leaving C's
/// strict upper triangle untouched: a Cholesky panel's trailing update, or a
/// Gauss-Newton rank update. ∓Pᵀ is staged on the stack (16 KiB), as many
/// columns at a time as it holds, and C is swept in blocks of kRowPacket rows by
/// the register-blocked kernel (fixed_rows_product.hpp); the diagonal blocks go
/// through a small buffer, of which only the lower part is added. With it (and
/// panels of 16 instead of 32) a copy and factorisation below took 6.0 /
/// 30.5-31.6 / 243-250 µs at n = 80 / 160 / 320, against 7.3-7.4 / 37.2-38.0 /
/// 289-294 µs with Eigen's triangular product (-O3 -march=native, best of 30
/// runs of 50, three rounds). K = kRunTimeDepth takes the depth from `depth`;
/// returns false, changing nothing, if it exceeds kMaxOuterProductDepth.
template <int K, bool Add = false>
bool lower_outer_product_update(const double* P, int ldp, int n, double* C, int ldc, int depth = K) noexcept {
  constexpr int R = kRowPacket;
  constexpr int kStage = 2048;  // 16 KiB
  static_assert(kStage / kMaxOuterProductDepth >= R, "a stage holds at least one row block");
  if (K == kRunTimeDepth && (depth < 0 || depth > kMaxOuterProductDepth)) return false;
  if (depth == 0) return true;
  const int chunk = kStage / depth / R * R;  // columns per stage: whole row blocks
  const double sign = Add ? 1.0 : -1.0;
  double T[kStage];  // ∓Pᵀ for columns c0 .. c0 + chunk, depth × chunk
  double D[R * R];   // one diagonal block of ∓P Pᵀ
  for (int c0 = 0; c0 < n; c0 += chunk) {
    const int width = std::min(chunk, n - c0);
    for (int j = 0; j < width; ++j)
      for (int l = 0; l < depth; ++l) T[j * depth + l] = sign * P[l * ldp + c0 + j];
    for (int i0 = c0; i0 < n; i0 += R) {
      const int rows = std::min(R, n - i0);
      const int left = std::min(i0, c0 + width) - c0;  // stage columns left of the diagonal block
      if (left > 0)
        dynamic_rows_product<K, true, R>(rows, P + i0, ldp, T, depth, left, C + c0 * ldc + i0, ldc, depth);
      if (i0 >= c0 + width) continue;
      dynamic_rows_product<K, false, R>(rows, P + i0, ldp, T + (i0 - c0) * depth, depth, rows, D, R, depth);
      for (int j = 0; j < rows; ++j)
        for (int i = j; i < rows; ++i) C[(i0 + j) * ldc + i0 + i] += D[j * R + i];
    }
  }
  return true;
}

/// Overwrites the lower triangle of the symmetric matrix `a` with its Cholesky
/// factor L (a = L Lᵀ); the strict upper triangle is left untouched. Eigen's LLT
/// with its fixed small panels was slower at condensed-MPC sizes (n ≤ a few
/// hundred).
/// Returns -1 on success, else the index of the first pivot ≤ min_pivot (the
/// matrix is then not numerically positive definite and `a` is partly overwritten).
template <class Derived>
int cholesky_in_place(Eigen::MatrixBase<Derived>& a, double min_pivot) noexcept {
  // Right-looking over panels of kBlock columns: each panel is factored
  // column by column (left-looking within the panel), then the trailing lower
  // triangle is updated with one matrix-matrix product per panel (b = kBlock
  // whenever there is a trailing part).
  constexpr int kBlock = 16;
  const int n = static_cast<int>(a.rows());
  for (int p = 0; p < n; p += kBlock) {
    const int b = std::min(kBlock, n - p);
    for (int j = p; j < p + b; ++j) {
      if (j > p) a.col(j).tail(n - j).noalias() -= a.block(j, p, n - j, j - p) * a.row(j).segment(p, j - p).transpose();
      const double pivot = a(j, j);
      if (!(pivot > min_pivot)) return j;
      const double s = std::sqrt(pivot);
      a(j, j) = s;
      a.col(j).tail(n - j - 1) /= s;
    }
    const int r = n - p - b;
    if (r > 0) {
      const int ld = static_cast<int>(a.outerStride());
      lower_outer_product_update<kBlock>(&a.coeffRef(p + b, p), ld, r, &a.coeffRef(p + b, p + b), ld);
    }
  }
  return -1;
}

}  // namespace cotrack::detail

namespace cotrack::detail {

/// Doubles of the stack buffer in which the blocked triangular solves stage one
/// operand of their updates (16 KiB, as lower_outer_product_update's).
inline constexpr int kSolveStage = 2048;

/// Solves L X = X in place for lower-triangular L (n × n, column-major, leading
/// dimension ldl) and `cols` right-hand sides X (leading dimension ldx), in
/// panels of 32 rows: substitution on each diagonal block, then the rows below
/// updated by the register-blocked kernel (fixed_rows_product.hpp) with the
/// panel's solution staged, negated, on the stack. Neither Eigen's triangular
/// solve nor its GEMM, whose blocking buffers go to the heap for large right-hand
/// sides (eight agents' QPs): this allocates nothing at any size.
inline void lower_solve_in_place(const double* L, int ldl, int n, double* X, int ldx, int cols) noexcept {
  constexpr int kBlock = 32, R = kRowPacket;
  static_assert(kSolveStage / kBlock >= 1, "a stage holds one column of a panel");
  double T[kSolveStage];
  for (int j = 0; j < n; j += kBlock) {
    const int b = std::min(kBlock, n - j);
    for (int c = 0; c < cols; ++c) {  // forward substitution on the diagonal block, column by column
      double* x = X + static_cast<std::ptrdiff_t>(c) * ldx + j;
      for (int p = 0; p < b; ++p) {
        const double* l = L + static_cast<std::ptrdiff_t>(j + p) * ldl + j;
        x[p] /= l[p];
        for (int i = p + 1; i < b; ++i) x[i] -= l[i] * x[p];
      }
    }
    if (j + b >= n) continue;
    const int chunk = kSolveStage / b;  // right-hand sides per stage
    for (int c0 = 0; c0 < cols; c0 += chunk) {
      const int width = std::min(chunk, cols - c0);
      for (int c = 0; c < width; ++c)
        for (int p = 0; p < b; ++p) T[c * b + p] = -X[static_cast<std::ptrdiff_t>(c0 + c) * ldx + j + p];
      for (int i0 = j + b; i0 < n; i0 += R)
        dynamic_rows_product<kRunTimeDepth, true, R>(std::min(R, n - i0), L + static_cast<std::ptrdiff_t>(j) * ldl + i0,
                                                     ldl, T, b, width, X + static_cast<std::ptrdiff_t>(c0) * ldx + i0,
                                                     ldx, b);
    }
  }
}

/// Solves Lᵀ X = X in place, otherwise as lower_solve_in_place: panels of 32
/// rows from the bottom, each first updated with the rows below it (Lᵀ's panel
/// staged, negated and transposed, on the stack), then solved by back
/// substitution.
inline void lower_transpose_solve_in_place(const double* L, int ldl, int n, double* X, int ldx, int cols) noexcept {
  constexpr int kBlock = 32, R = kRowPacket;
  double T[kSolveStage];
  for (int j = n; j > 0;) {
    const int b = std::min(kBlock, j), s = j - b;
    const int chunk = kSolveStage / b;  // rows below the panel per stage
    for (int d0 = j; d0 < n; d0 += chunk) {
      const int depth = std::min(chunk, n - d0);
      // T = -L(d0 : d0 + depth, s : s + b)ᵀ, b × depth, column-major.
      for (int l = 0; l < depth; ++l)
        for (int r = 0; r < b; ++r) T[l * b + r] = -L[static_cast<std::ptrdiff_t>(s + r) * ldl + d0 + l];
      for (int r0 = 0; r0 < b; r0 += R)
        dynamic_rows_product<kRunTimeDepth, true, R>(std::min(R, b - r0), T + r0, b, X + d0, ldx, cols,
                                                     X + s + r0, ldx, depth);
    }
    for (int c = 0; c < cols; ++c) {  // back substitution on the diagonal block
      double* x = X + static_cast<std::ptrdiff_t>(c) * ldx + s;
      for (int p = b - 1; p >= 0; --p) {
        const double* l = L + static_cast<std::ptrdiff_t>(s + p) * ldl + s;
        double v = x[p];
        for (int q = p + 1; q < b; ++q) v -= l[q] * x[q];
        x[p] = v / l[p];
      }
    }
    j = s;
  }
}

/// lower_solve_in_place on Eigen storage (column-major, unit inner stride).
template <class M, class X>
void lower_solve_matrix_in_place(const Eigen::MatrixBase<M>& l, Eigen::MatrixBase<X>& x) noexcept {
  lower_solve_in_place(l.derived().data(), static_cast<int>(l.outerStride()), static_cast<int>(l.rows()),
                       x.derived().data(), static_cast<int>(x.outerStride()), static_cast<int>(x.cols()));
}

/// lower_transpose_solve_in_place on Eigen storage (column-major, unit inner stride).
template <class M, class X>
void lower_transpose_solve_matrix_in_place(const Eigen::MatrixBase<M>& l, Eigen::MatrixBase<X>& x) noexcept {
  lower_transpose_solve_in_place(l.derived().data(), static_cast<int>(l.outerStride()), static_cast<int>(l.rows()),
                                 x.derived().data(), static_cast<int>(x.outerStride()), static_cast<int>(x.cols()));
}

}  // namespace cotrack::detail
