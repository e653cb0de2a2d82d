#pragma once
// LU factorisation with partial pivoting for small fixed-size square systems.
//
// The embedded covariance step solves (I - h ∂f/∂X) dX = r with X the packed
// covariance (6, 21 or 45 unknowns) several times per shooting node. Eigen's
// PartialPivLU runs its general blocked code with run-time loop bounds even for
// fixed sizes; with the bounds known at compile time the loops below unroll and
// vectorise, which at n = 6 makes factorisation and solves several times cheaper.

#include <cmath>

#include "cotrack/math/types.hpp"

namespace cotrack {

/// P A = L U of an N x N matrix (L unit lower, U upper, stored together), with
/// row pivoting. Singular or non-finite input leaves non-finite solutions, and
/// compute() says so.
template <int N>
class FixedLu {
 public:
  using Matrix = Mat<double, N, N>;

  /// The factorisation of the identity.
  FixedLu() noexcept {
    for (int k = 0; k < N; ++k) pivot_[k] = k;
  }

  /// Factorises a. False if a pivot is zero or not finite.
  bool compute(const Matrix& a) noexcept {
    lu_ = a;
    bool regular = true;
    for (int k = 0; k < N; ++k) {
      int p = k;
      double largest = std::abs(lu_(k, k));
      for (int i = k + 1; i < N; ++i) {
        if (std::abs(lu_(i, k)) > largest) {
          largest = std::abs(lu_(i, k));
          p = i;
        }
      }
      pivot_[k] = p;
      if (p != k) lu_.row(k).swap(lu_.row(p));
      if (!(largest > 0.0) || !std::isfinite(largest)) regular = false;
      const double inverse = 1.0 / lu_(k, k);
      for (int i = k + 1; i < N; ++i) lu_(i, k) *= inverse;
      for (int j = k + 1; j < N; ++j) {
        const double u = lu_(k, j);
        for (int i = k + 1; i < N; ++i) lu_(i, j) -= lu_(i, k) * u;
      }
    }
    return regular;
  }

  /// Solves A X = B for X, overwriting B (any fixed number of columns).
  template <int C>
  void solve_in_place(Mat<double, N, C>& b) const noexcept {
    eliminate([&](int k) { return b.row(k); });
  }

  /// Solves A X = B with B, and X, stored transposed: C right-hand sides as the
  /// rows of `bt` (C x N), overwritten. Several right-hand sides are then
  /// eliminated together down contiguous columns, which vectorises, where
  /// solve_in_place works along strided rows.
  template <int C>
  void solve_transposed_in_place(Mat<double, C, N>& bt) const noexcept {
    eliminate([&](int k) { return bt.col(k); });
  }

  /// A⁻¹.
  Matrix inverse() const noexcept {
    Matrix x = Matrix::Identity();
    solve_in_place(x);
    return x;
  }

  /// X = A⁻¹ B.
  template <int C>
  Mat<double, N, C> solve(const Mat<double, N, C>& b) const noexcept {
    Mat<double, N, C> x = b;
    solve_in_place(x);
    return x;
  }

 private:
  // The row exchanges and the two triangular solves on the lines (rows of B,
  // or columns of Bᵀ) that line(k) returns.
  template <class Line>
  void eliminate(Line line) const noexcept {
    for (int k = 0; k < N; ++k)
      if (pivot_[k] != k) line(k).swap(line(pivot_[k]));
    for (int k = 0; k < N; ++k)
      for (int i = k + 1; i < N; ++i) line(i) -= lu_(i, k) * line(k);
    for (int k = N - 1; k >= 0; --k) {
      line(k) /= lu_(k, k);
      for (int i = 0; i < k; ++i) line(i) -= lu_(i, k) * line(k);
    }
  }

  Matrix lu_ = Matrix::Identity();
  int pivot_[N];
};

}  // namespace cotrack
