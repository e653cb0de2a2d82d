#pragma once
// What our camera model makes optimal, computed independently of the NMPC: the
// steady state of the embedded covariance ODE for a constant-position target
// with Q_c = q I is P = √q Λ^{-1/2}, Λ = Σ v_i R_i⁻¹ (docs/decisions.md, decision 8), so
// the best static placement minimises tr Λ^{-1/2}. For two level agents at
// height h above the target on opposite sides at horizontal radius r, a
// one-dimensional search over r gives the configuration the NMPC should settle in.

#include <Eigen/Eigenvalues>

#include <cmath>

#include <cotrack/math/quaternion.hpp>
#include <cotrack/model/camera.hpp>

namespace cotrack_examples {

/// tr Λ^{-1/2} [m · s^½ per unit √q] for a fused information Λ [1/m²].
inline double trace_inverse_sqrt(const cotrack::Mat3<double>& L) {
  const Eigen::SelfAdjointEigenSolver<cotrack::Mat3<double>> es(L);
  double t = 0;
  for (int i = 0; i < 3; ++i) t += 1 / std::sqrt(std::max(es.eigenvalues()(i), 1e-300));
  return t;
}

/// The best opposite-sides placement of two level cameras at height h above a
/// target at the origin, and what it achieves.
struct PairOptimum {
  double radius = 0;    ///< horizontal distance of each agent from the target [m]
  double ray_dot = 0;   ///< normalised dot product of the two camera-to-target rays
  double trace = 0;     ///< tr Λ^{-1/2} there
  double single_trace = 0;  ///< tr Λ^{-1/2} of one camera straight above at h
};

/// Grid search (1 mm) over r ∈ (0, 4 h] for cameras `a` and `b` at height h.
inline PairOptimum best_pair(const cotrack::Camera& a, const cotrack::Camera& b, double h) {
  using cotrack::Vec3;
  const cotrack::Vec4<double> level = cotrack::quat_identity<double>();
  const Vec3<double> target = Vec3<double>::Zero();
  PairOptimum best;
  best.trace = INFINITY;
  for (double r = 1e-3; r <= 4 * h; r += 1e-3) {
    const cotrack::Mat3<double> L = a.information(Vec3<double>(r, 0, h), level, target) +
                                    b.information(Vec3<double>(-r, 0, h), level, target);
    const double t = trace_inverse_sqrt(L);
    if (t < best.trace) {
      best.trace = t;
      best.radius = r;
    }
  }
  best.ray_dot = (h * h - best.radius * best.radius) / (h * h + best.radius * best.radius);
  best.single_trace = trace_inverse_sqrt(a.information(Vec3<double>(0, 0, h), level, target));
  return best;
}

}  // namespace cotrack_examples
