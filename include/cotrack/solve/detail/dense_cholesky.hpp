#pragma once
// In-place dense Cholesky factorisation H = L Lᵀ without heap allocation.

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

namespace cotrack::detail {

/// Overwrites the lower triangle of the symmetric matrix `a` with its Cholesky
/// factor L (a = L Lᵀ); the strict upper triangle is left untouched. Left-looking
/// column form: column j is a(j:n, j) - L(j:n, 0:j) L(j, 0:j)ᵀ, one matrix-vector
/// product per column. For the sizes of condensed MPC (n ≤ a few hundred) this
/// runs as fast as Eigen's blocked LLT here and never allocates.
/// Returns -1 on success, else the index of the first pivot ≤ min_pivot (the
/// matrix is then not numerically positive definite and `a` is partly overwritten).
template <class Derived>
int cholesky_in_place(Eigen::MatrixBase<Derived>& a, double min_pivot) noexcept {
  const int n = static_cast<int>(a.rows());
  for (int j = 0; j < n; ++j) {
    if (j > 0) a.col(j).tail(n - j).noalias() -= a.block(j, 0, n - j, j) * a.row(j).head(j).transpose();
    const double pivot = a(j, j);
    if (!(pivot > min_pivot)) return j;
    const double s = std::sqrt(pivot);
    a(j, j) = s;
    a.col(j).tail(n - j - 1) /= s;
  }
  return -1;
}

}  // namespace cotrack::detail

namespace cotrack::detail {

/// Solves L[s:, s:] x[s:] = x[s:] in place for lower-triangular L (entries of x
/// before s are left alone and must be zero for x to equal L⁻¹ b). Blocked by
/// eight columns so the bulk is one matrix-vector product per block, which runs
/// several times faster than a column-by-column substitution.
template <class M, class V>
void lower_solve_in_place(const Eigen::MatrixBase<M>& l, Eigen::MatrixBase<V>& x, int s = 0) noexcept {
  constexpr int kBlock = 8;
  const int n = static_cast<int>(l.rows());
  for (int j = s; j < n; j += kBlock) {
    const int b = std::min(kBlock, n - j);
    for (int c = j; c < j + b; ++c) {
      x(c) /= l(c, c);
      for (int r = c + 1; r < j + b; ++r) x(r) -= l(r, c) * x(c);
    }
    if (j + b < n) x.segment(j + b, n - j - b).noalias() -= l.block(j + b, j, n - j - b, b) * x.segment(j, b);
  }
}

/// Solves Lᵀ x = x in place for lower-triangular L (backward substitution with
/// the transpose, blocked like lower_solve_in_place).
template <class M, class V>
void lower_transpose_solve_in_place(const Eigen::MatrixBase<M>& l, Eigen::MatrixBase<V>& x) noexcept {
  constexpr int kBlock = 8;
  const int n = static_cast<int>(l.rows());
  int j = n;
  while (j > 0) {
    const int b = std::min(kBlock, j), s = j - b;
    if (j < n) x.segment(s, b).noalias() -= l.block(j, s, n - j, b).transpose() * x.segment(j, n - j);
    for (int c = j - 1; c >= s; --c) {
      double t = x(c);
      for (int r = c + 1; r < j; ++r) t -= l(r, c) * x(r);
      x(c) = t / l(c, c);
    }
    j = s;
  }
}

}  // namespace cotrack::detail
