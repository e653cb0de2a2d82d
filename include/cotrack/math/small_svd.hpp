#pragma once
// Singular value decomposition of a small dense matrix by one-sided Jacobi
// rotations (Hestenes), for set-up-time questions about allocation matrices:
// their rank and least-norm solutions (model/rotors.hpp).
//
// Why not Eigen::JacobiSVD: a fixed-size JacobiSVD<Mat<double, 6, NR>> is
// instantiated anew for every rotor count and costs about 10 s of g++ time in
// each translation unit that builds a multirotor (it was a fifth of the Eigen
// types a one-quadrotor NMPC instantiated). This is plain, non-template code
// on run-time sizes, compiled once per translation unit whatever the rotor count.
//
// Method: the columns of a copy of A are rotated in pairs until they are
// mutually orthogonal (A V = Ũ); the singular values are the column norms of Ũ
// and V collects the rotations. It is backward stable and finds small singular
// values to high relative accuracy. Allocates (std::vector): set-up time only.

#include <algorithm>
#include <cmath>
#include <vector>

namespace cotrack {

/// A = U diag(σ) Vᵀ of an m x n matrix, kept as Ũ = U diag(σ) (m x n,
/// column-major) and V (n x n, column-major). σ is not sorted.
struct SmallSvd {
  int rows = 0, cols = 0;
  std::vector<double> scaled_u;   ///< Ũ = A V, column j has norm σ_j
  std::vector<double> v;          ///< V, orthogonal
  std::vector<double> singular;   ///< σ_j = ‖Ũ_j‖ ≥ 0

  /// Largest singular value (0 for an empty or zero matrix).
  double max_singular_value() const {
    return singular.empty() ? 0.0 : *std::max_element(singular.begin(), singular.end());
  }

  /// Number of singular values above tol · σ_max (0 for a zero matrix).
  int rank(double tol) const {
    const double smax = max_singular_value();
    if (!(smax > 0)) return 0;
    return static_cast<int>(std::count_if(singular.begin(), singular.end(), [&](double s) { return s > tol * smax; }));
  }

  /// x = A⁺ b (b has `rows` entries, x gets `cols`): the least-norm
  /// least-squares solution, with singular values at or below tol · σ_max
  /// taken as zero.
  void solve(const double* b, double* x, double tol) const {
    std::fill(x, x + cols, 0.0);
    const double smax = max_singular_value();
    for (int j = 0; j < cols; ++j) {
      const double s = singular[static_cast<std::size_t>(j)];
      if (!(s > tol * smax)) continue;
      const double* u = scaled_u.data() + static_cast<std::ptrdiff_t>(j) * rows;
      double ub = 0;
      for (int i = 0; i < rows; ++i) ub += u[i] * b[i];
      const double coefficient = ub / (s * s);  // (Ũ_jᵀ b) / σ_j² = (U_jᵀ b) / σ_j
      const double* vj = v.data() + static_cast<std::ptrdiff_t>(j) * cols;
      for (int i = 0; i < cols; ++i) x[i] += coefficient * vj[i];
    }
  }
};

/// The SVD of the m x n column-major matrix at `a` (leading dimension lda ≥ m).
/// Sweeps until no pair of columns has a cosine above 1e-15 (at most 60 sweeps;
/// a few suffice at these sizes).
inline SmallSvd small_svd(const double* a, int m, int n, int lda) {
  SmallSvd out;
  out.rows = m;
  out.cols = n;
  out.scaled_u.assign(static_cast<std::size_t>(m) * static_cast<std::size_t>(n), 0.0);
  out.v.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), 0.0);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < m; ++i) out.scaled_u[static_cast<std::size_t>(j * m + i)] = a[j * lda + i];
    out.v[static_cast<std::size_t>(j * n + j)] = 1.0;
  }
  double* U = out.scaled_u.data();
  double* V = out.v.data();
  const auto rotate = [](double* x, double* y, int len, double c, double s) {
    for (int i = 0; i < len; ++i) {
      const double xi = x[i], yi = y[i];
      x[i] = c * xi - s * yi;
      y[i] = s * xi + c * yi;
    }
  };
  constexpr double kCosineTolerance = 1e-15;
  for (int sweep = 0; sweep < 60; ++sweep) {
    bool rotated = false;
    for (int p = 0; p < n - 1; ++p) {
      for (int q = p + 1; q < n; ++q) {
        double* up = U + p * m;
        double* uq = U + q * m;
        double alpha = 0, beta = 0, gamma = 0;
        for (int i = 0; i < m; ++i) {
          alpha += up[i] * up[i];
          beta += uq[i] * uq[i];
          gamma += up[i] * uq[i];
        }
        if (!(std::abs(gamma) > kCosineTolerance * std::sqrt(alpha * beta))) continue;
        // The rotation that zeroes the pair's inner product (Rutishauser's form).
        const double zeta = (beta - alpha) / (2 * gamma);
        const double t = std::copysign(1.0, zeta) / (std::abs(zeta) + std::sqrt(1 + zeta * zeta));
        const double c = 1 / std::sqrt(1 + t * t), s = c * t;
        rotate(up, uq, m, c, s);
        rotate(V + p * n, V + q * n, n, c, s);
        rotated = true;
      }
    }
    if (!rotated) break;
  }
  out.singular.resize(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) {
    double norm2 = 0;
    for (int i = 0; i < m; ++i) norm2 += U[j * m + i] * U[j * m + i];
    out.singular[static_cast<std::size_t>(j)] = std::sqrt(norm2);
  }
  return out;
}

}  // namespace cotrack
