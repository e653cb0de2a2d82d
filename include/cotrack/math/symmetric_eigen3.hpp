#pragma once
// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations.
//
// The closed-form backward-Euler covariance step (ocp/coupled_step.hpp) needs
// one per shooting node. Jacobi is backward stable and accurate to rounding
// even for repeated or zero eigenvalues (where the closed-form cubic loses
// digits), and converges quadratically: two to four sweeps of three rotations
// reach machine precision (two in the NMPC's benchmark loop). No heap, no
// exceptions, and no need for <Eigen/Eigenvalues> in every NMPC translation unit.

#include <cmath>
#include <limits>

#include "cotrack/math/types.hpp"

namespace cotrack {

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
