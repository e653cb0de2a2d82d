#pragma once
// The lost-target pull (NmpcSettings::lost_target_pull; the rule is
// LostTargetPull's, ocp/costs.hpp): a residual on one agent's horizontal
// position at one node, added to that agent's Gauss-Newton pieces Q = JᵀJ and
// q = Jᵀr beside its reference term, so it needs no coupling rows.

#include <cmath>

#include "cotrack/math/types.hpp"
#include "cotrack/model/camera.hpp"
#include "cotrack/ocp/costs.hpp"

namespace cotrack::tracking {

/// The gate g of LostTargetPull for `camera` on a body at (p, q) and the
/// predicted target at `target` (world [m]); 0 while the pull is off.
inline double lost_target_gate(const LostTargetPull& pull, const Camera& camera, const Vec3<double>& p,
                               const Vec4<double>& q, const Vec3<double>& target) {
  if (!(pull.weight > 0)) return 0;
  const double half_angle = pull.half_angle > 0 ? pull.half_angle : camera.fov_half_angle;
  return 1 - camera.level_visibility(p, q, target, half_angle);
}

/// Adds the pull's JᵀJ and Jᵀr to the position block (from index ip) of an
/// agent's Q and q, for gate g, body position p and predicted target `target`;
/// returns ‖r‖².
template <int ip, int ax>
double add_lost_target_pull(const LostTargetPull& pull, double gate, const Vec3<double>& p, const Vec3<double>& target,
                            Mat<double, ax, ax>& Q, Vec<double, ax>& q) {
  const double wg = pull.weight * gate;
  if (!(wg > 0)) return 0;
  const Vec<double, 2> e = (p - target).head<2>();
  const double inv_scale2 = 1 / (pull.scale * pull.scale);
  const double s = 1 + e.squaredNorm() * inv_scale2;
  const double c = std::sqrt(wg) / std::sqrt(std::sqrt(s));  // √(wg) s^(-1/4)
  const Vec<double, 2> r = c * e;
  // ∂r/∂e = c (I - ½ e eᵀ / (δ² s)).
  Mat<double, 2, 2> J = -(0.5 * c * inv_scale2 / s) * e * e.transpose();
  J.diagonal().array() += c;
  Q.template block<2, 2>(ip, ip).noalias() += J.transpose() * J;
  q.template segment<2>(ip).noalias() += J.transpose() * r;
  return r.squaredNorm();
}

}  // namespace cotrack::tracking
