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

/// Solves L X = X in place for lower-triangular L and a block of right-hand
/// sides; the bulk is matrix-matrix products over 32-column panels.
template <class M, class X>
void lower_solve_matrix_in_place(const Eigen::MatrixBase<M>& l, Eigen::MatrixBase<X>& x) noexcept {
  constexpr int kBlock = 32;
  const int n = static_cast<int>(l.rows());
  for (int j = 0; j < n; j += kBlock) {
    const int b = std::min(kBlock, n - j);
    auto xb = x.middleRows(j, b);
    l.block(j, j, b, b).template triangularView<Eigen::Lower>().solveInPlace(xb);
    if (j + b < n) x.middleRows(j + b, n - j - b).noalias() -= l.block(j + b, j, n - j - b, b) * x.middleRows(j, b);
  }
}

/// Solves Lᵀ X = X in place for lower-triangular L and a block of right-hand sides.
template <class M, class X>
void lower_transpose_solve_matrix_in_place(const Eigen::MatrixBase<M>& l, Eigen::MatrixBase<X>& x) noexcept {
  constexpr int kBlock = 32;
  const int n = static_cast<int>(l.rows());
  int j = n;
  while (j > 0) {
    const int b = std::min(kBlock, j), s = j - b;
    if (j < n) x.middleRows(s, b).noalias() -= l.block(j, s, n - j, b).transpose() * x.middleRows(j, n - j);
    auto xb = x.middleRows(s, b);
    l.block(s, s, b, b).template triangularView<Eigen::Lower>().transpose().solveInPlace(xb);
    j = s;
  }
}

}  // namespace cotrack::detail
