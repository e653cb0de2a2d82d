#pragma once
// In-place dense Cholesky factorisation H = L Lᵀ without heap allocation.

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

namespace cotrack::detail {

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
  // triangle is updated with one matrix-matrix product per panel.
  constexpr int kBlock = 32;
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
      const auto panel = a.block(p + b, p, r, b);
      a.block(p + b, p + b, r, r).template triangularView<Eigen::Lower>() -= panel * panel.transpose();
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
