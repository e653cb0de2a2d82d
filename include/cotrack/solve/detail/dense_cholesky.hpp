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

/// Panel width of the triangular solves with one right-hand side.
inline constexpr int kTriangularBlock = 16;

/// Inverts the kTriangularBlock-sized diagonal blocks of lower-triangular L:
/// dinv.block(j, 0, b, b) = L(j:j+b, j:j+b)⁻¹ (zero above the diagonal) for
/// j = 0, 16, 32, ... . Costs n·16²/6 multiply-adds; it turns the scalar
/// substitutions inside the triangular solves into small matrix-vector products.
template <class M, class D>
void invert_diagonal_blocks(const Eigen::MatrixBase<M>& l, Eigen::MatrixBase<D>& dinv) noexcept {
  constexpr int kB = kTriangularBlock;
  const int n = static_cast<int>(l.rows());
  for (int j = 0; j < n; j += kB) {
    const int b = std::min(kB, n - j);
    dinv.block(j, 0, b, dinv.cols()).setZero();
    for (int c = 0; c < b; ++c) {  // column c of the inverse: L_b z = e_c
      for (int r = c; r < b; ++r) {
        double sum = r == c ? 1.0 : 0.0;
        for (int k = c; k < r; ++k) sum -= l(j + r, j + k) * dinv(j + k, c);
        dinv(j + r, c) = sum / l(j + r, j + r);
      }
    }
  }
}

/// Solves L[s:, s:] x[s:] = x[s:] in place for lower-triangular L with its
/// inverted diagonal blocks `dinv` (entries of x before s must be zero, as for
/// L⁻¹ e_s). Per 16-row panel: x_b = L_bb⁻¹ x_b, then one matrix-vector product
/// updates the rows below.
template <class M, class D, class V>
void lower_solve_in_place(const Eigen::MatrixBase<M>& l, const Eigen::MatrixBase<D>& dinv,
                          Eigen::MatrixBase<V>& x, int s = 0) noexcept {
  constexpr int kB = kTriangularBlock;
  const int n = static_cast<int>(l.rows());
  Eigen::Matrix<double, kB, 1> t;
  for (int j = (s / kB) * kB; j < n; j += kB) {
    const int b = std::min(kB, n - j);
    t.head(b).noalias() = dinv.block(j, 0, b, b) * x.segment(j, b);
    x.segment(j, b) = t.head(b);
    if (j + b < n) x.segment(j + b, n - j - b).noalias() -= l.block(j + b, j, n - j - b, b) * t.head(b);
  }
}

/// Solves Lᵀ x = x in place (backward substitution with the transpose, panels
/// as in lower_solve_in_place).
template <class M, class D, class V>
void lower_transpose_solve_in_place(const Eigen::MatrixBase<M>& l, const Eigen::MatrixBase<D>& dinv,
                                    Eigen::MatrixBase<V>& x) noexcept {
  constexpr int kB = kTriangularBlock;
  const int n = static_cast<int>(l.rows());
  Eigen::Matrix<double, kB, 1> t;
  for (int j = ((n - 1) / kB) * kB; j >= 0; j -= kB) {
    const int b = std::min(kB, n - j);
    if (j + b < n) x.segment(j, b).noalias() -= l.block(j + b, j, n - j - b, b).transpose() * x.segment(j + b, n - j - b);
    t.head(b).noalias() = dinv.block(j, 0, b, b).transpose() * x.segment(j, b);
    x.segment(j, b) = t.head(b);
  }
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
