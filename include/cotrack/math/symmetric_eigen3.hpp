#pragma once
// Eigenvalue problems of a symmetric 3x3 matrix, for the closed-form
// backward-Euler covariance step (ocp/coupled_step.hpp), which needs one per
// shooting node. No heap, no exceptions, and no need for <Eigen/Eigenvalues> in
// every NMPC translation unit.
//
// symmetric_eigenvalues3: the eigenvalues alone, from the trigonometric solution
// of the characteristic cubic (no iteration). With q = tr M / 3,
// p² = ‖M - qI‖²_F / 6 and B = (M - qI) / p they are q + 2p cos(φ + 2πk/3),
// k = 0, 1, 2, where 3φ = acos(det B / 2). An eigenvalue at distance δ from the
// others comes out to about ε‖M‖ · ‖M‖/δ, never worse than about √ε‖M‖ (a
// double eigenvalue), as for any method that goes through the characteristic
// polynomial; the sum of a close pair stays accurate to ε‖M‖. The covariance
// step is insensitive to that: it interpolates a smooth function at the
// eigenvalues, and moving two nearly equal interpolation nodes apart changes
// the interpolant only to second order.
//
// symmetric_eigen3: eigenvalues and eigenvectors by cyclic Jacobi rotations,
// backward stable and accurate to rounding even for repeated or zero
// eigenvalues; it converges quadratically (two to four sweeps of three
// rotations reach machine precision). About twelve times the cost (374 against
// 32 ns for random SPD matrices, -O3 -march=native, best of 30 runs); the
// covariance step falls back to it where interpolation would amplify rounding.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "cotrack/math/types.hpp"

namespace cotrack {

/// Eigenvalues of the symmetric M in ascending order (only its upper triangle
/// is read). Non-finite input gives non-finite output.
inline Vec3<double> symmetric_eigenvalues3(const Mat3<double>& M) {
  const double q = (M(0, 0) + M(1, 1) + M(2, 2)) / 3.0;
  const double a = M(0, 0) - q, b = M(1, 1) - q, c = M(2, 2) - q;
  const double d = M(0, 1), e = M(0, 2), f = M(1, 2);
  const double p2 = (a * a + b * b + c * c + 2.0 * (d * d + e * e + f * f)) / 6.0;
  if (p2 == 0.0) return Vec3<double>::Constant(q);  // M = qI
  const double p = std::sqrt(p2);
  const double det = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e);  // det(M - qI)
  const double r = std::clamp(det / (2.0 * p2 * p), -1.0, 1.0);                    // det B / 2
  const double phi = std::acos(r) / 3.0;
  const double largest = q + 2.0 * p * std::cos(phi);
  const double smallest = q + 2.0 * p * std::cos(phi + 2.0 * std::numbers::pi / 3.0);
  return {smallest, 3.0 * q - largest - smallest, largest};
}

/// M = V diag(values) Vᵀ with V orthogonal (columns are eigenvectors); the
/// eigenvalues are not sorted.
struct SymmetricEigen3 {
  Vec3<double> values;
  Mat3<double> vectors;
};

/// Decomposes the symmetric M (only its upper triangle is read). Non-finite
/// input gives non-finite output.
inline SymmetricEigen3 symmetric_eigen3(const Mat3<double>& M) {
  Mat3<double> a = M.triangularView<Eigen::Upper>();
  a.triangularView<Eigen::StrictlyLower>() = a.transpose();
  Mat3<double> v = Mat3<double>::Identity();
  if (!a.allFinite()) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {Vec3<double>::Constant(nan), Mat3<double>::Constant(nan)};
  }
  constexpr int kMaxSweeps = 12;
  for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
    const double off = a(0, 1) * a(0, 1) + a(0, 2) * a(0, 2) + a(1, 2) * a(1, 2);
    const double diag = a(0, 0) * a(0, 0) + a(1, 1) * a(1, 1) + a(2, 2) * a(2, 2);
    if (!(off > 1e-36 * diag)) break;  // also stops on the zero matrix
    for (int p = 0; p < 2; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        const double apq = a(p, q);
        if (apq == 0.0) continue;
        // The rotation (c, s) that zeroes a(p, q): t = tan θ, the smaller root.
        const double theta = (a(q, q) - a(p, p)) / (2.0 * apq);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        // x ← x G for the rotation G in the (p, q) plane, on any 3x3 expression.
        auto rotate_columns = [&](auto&& x) {
          for (int k = 0; k < 3; ++k) {
            const double xkp = x(k, p), xkq = x(k, q);
            x(k, p) = c * xkp - s * xkq;
            x(k, q) = s * xkp + c * xkq;
          }
        };
        rotate_columns(a);              // a ← a G
        rotate_columns(a.transpose());  // a ← Gᵀ a
        rotate_columns(v);              // v ← v G
      }
    }
  }
  return {a.diagonal(), v};
}

}  // namespace cotrack
