#pragma once
// Cholesky factorisation A = L Lᵀ for small fixed-size symmetric matrices, with
// loops sized at compile time (no <Eigen/Cholesky> in every NMPC translation
// unit). Used to test covariances for positive definiteness and by the
// closed-form covariance step.

#include <cmath>

#include "cotrack/math/types.hpp"

namespace cotrack {

/// L lower triangular with A = L Lᵀ, reading A's lower triangle. False, with L
/// partly written, if A is not positive definite or not finite.
template <int D>
bool fixed_cholesky(const Mat<double, D, D>& A, Mat<double, D, D>& L) noexcept {
  L.setZero();
  for (int j = 0; j < D; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > 0) || !std::isfinite(d)) return false;
    L(j, j) = std::sqrt(d);
    for (int i = j + 1; i < D; ++i) {
      double s = A(i, j);
      for (int k = 0; k < j; ++k) s -= L(i, k) * L(j, k);
      L(i, j) = s / L(j, j);
    }
  }
  return true;
}

/// True if A's lower triangle is that of a positive definite matrix (its
/// Cholesky factorisation exists and is finite).
template <int D>
bool is_positive_definite(const Mat<double, D, D>& A) noexcept {
  Mat<double, D, D> L;
  return fixed_cholesky(A, L);
}

}  // namespace cotrack
