#pragma once
// Hard field-of-view constraints (as in Jacquet et al.'s perception-aware
// NMPC): at every node k = 1..N of the horizon, for every selected agent,
//   cos α_k = â(q_k)·r_k ≥ cos θ,
// with â the unit optical axis (world) of the agent's camera, r_k the unit ray
// from the camera centre to the predicted target at node k (the NMPC's target
// prediction, a parameter) and θ the cone's half angle. The NMPC linearises
// cos α in the agent's pose (p, q) at the plan, cos α + ∇cos αᵀ Δ(p, q) ≥ cos θ,
// and condenses it into a QP row on Δu like the hard distance rows
// (ocp/distance_constraints.hpp); node 0 is the measured state and carries no
// row. The rows are softened by one slack of their own (in units of cos α).
//
// A multirotor's camera is body-fixed and it tilts to accelerate: to follow a
// target that moves off to one side it tilts its camera away from it. Rows on
// the optical axis alone can be held the other way, by tilting the camera
// towards the target, which accelerates the body away from it, and the next
// plan tilts further: in closed loop a lone quadrotor kept a dashing target
// within the cone while it flew off tens of metres, and fell. Rows on the
// level axis alone (the camera of the body levelled with its heading kept,
// Camera::level_axis_cosine: a cone on where the body is, which tilting
// cannot hold) make the body follow, but the real camera is off the level
// axis by the tilt, which no back-off bounds: the harder the rows ask, the
// more the body tilts to follow. FovAxis::optical_and_level (the default)
// puts a row on each: the optical row is the camera's real cone, and the
// level row closes the escape by tilting. The measurements behind the choice
// are in docs/user-guide.md.

#include <cmath>
#include <numbers>

#include "cotrack/math/dual.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/model/camera.hpp"

namespace cotrack {

/// Which axis the field-of-view rows measure the angle from.
enum class FovAxis {
  optical,           ///< the camera's optical axis (Camera::axis_cosine)
  level,             ///< the level axis (Camera::level_axis_cosine)
  optical_and_level  ///< a row on each, both asking for the same cone (file comment)
};

/// Settings of the hard field-of-view constraints; off by default.
struct FovConstraintSettings {
  bool enabled = false;
  /// θ [rad]: the predicted target stays within this angle of the axis (`axis`,
  /// each of them for optical_and_level).
  /// Choose it inside the camera's own field of view (Camera::fov_half_angle) to
  /// keep the target where the camera really sees it.
  double half_angle = 45 * std::numbers::pi / 180;
  /// Which agents carry the rows: bit i selects agent i (all by default). A team
  /// must have at least one selected agent (TrackingNmpc checks at construction).
  unsigned agents = ~0u;
  /// Constraint tightening [rad]: the rows ask for θ - back_off. They hold for
  /// the NMPC's model and its target prediction at the nodes; the plant, the
  /// target's true path and the flight between nodes differ, and the back-off
  /// is what is kept in hand for that.
  double back_off = 0.0;
  /// Exact-penalty weight on the largest violation s ≥ 0 of the linearised rows,
  /// in units of cos α (the QP minimises violation_weight·s + ½·violation_weight·s²).
  double violation_weight = 1e4;
  /// A target already outside the cone is brought back gradually: node k asks
  /// for α_k ≤ max(θ, α_0 - recovery_rate·t_k), α_0 the measured angle [rad/s].
  /// Asking for θ at once would make the QP plan the hardest turn it can.
  double recovery_rate = 1.0;
  /// Trust region [rad]: a plan outside the cone at node k is asked back by at
  /// most this much per iteration, α_k ≤ max(θ, α_k,plan - max_correction).
  /// cos α is linearised at the plan and is far from linear over tens of
  /// degrees: a plan far outside the cone is brought back in steps that the
  /// linearisation can be trusted for.
  double max_correction = 5 * std::numbers::pi / 180;
  /// The axis the angle is measured from (file comment).
  FovAxis axis = FovAxis::optical_and_level;

  /// nullptr when valid, else what is wrong.
  const char* validate() const {
    if (!(half_angle > 0) || !(half_angle < std::numbers::pi / 2))
      return "fov constraint half_angle must be in (0, pi/2) rad";
    if (!(back_off >= 0) || !(back_off < half_angle))
      return "fov constraint back_off must be >= 0 and below half_angle";
    if (!(violation_weight > 0) || !std::isfinite(violation_weight))
      return "fov constraint violation_weight must be > 0";
    if (!(recovery_rate > 0) || !std::isfinite(recovery_rate)) return "fov constraint recovery_rate must be > 0";
    if (!(max_correction > 0) || !std::isfinite(max_correction)) return "fov constraint max_correction must be > 0";
    return nullptr;
  }

  /// True if agent `agent` (0-based) carries the rows.
  bool selects(int agent) const { return agent >= 0 && agent < 32 && ((agents >> agent) & 1u) != 0; }
  /// The half angle the rows ask for [rad].
  double planned_half_angle() const { return half_angle - back_off; }
};

/// cos α of a camera on a body at (p, q) seeing `target`, and its gradient with
/// respect to the pose, columns (p [1/m] | q).
struct FovLinearization {
  double cosine = 1;
  Vec<double, 7> gradient = Vec<double, 7>::Zero();
  /// False for a degenerate geometry (camera at the target, non-finite input):
  /// no direction to constrain, the row is left out.
  bool valid = false;
};

/// cos α of the angle between `axis` (optical or level) of `camera` on a body
/// at (p, q) and the ray to `target`; 0 for degenerate input.
template <class S>
S fov_cosine(const Camera& camera, const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target, FovAxis axis) {
  return axis == FovAxis::level ? camera.level_axis_cosine(p, q, target) : camera.axis_cosine(p, q, target);
}

/// The linearisation of cos α from `axis` (optical or level) at (p, q) for `target`.
inline FovLinearization linearize_fov(const Camera& camera, const Vec3<double>& p, const Vec4<double>& q,
                                      const Vec3<double>& target, FovAxis axis = FovAxis::optical) {
  FovLinearization out;
  if (camera.check(p, q, target) != CameraGeometry::ok) return out;
  using D = Dual<double, 7>;
  Vec3<D> pd;
  Vec4<D> qd;
  for (int i = 0; i < 3; ++i) pd(i) = D::variable(p(i), i);
  for (int i = 0; i < 4; ++i) qd(i) = D::variable(q(i), 3 + i);
  const Vec3<D> t = target.cast<D>();
  const D c = fov_cosine(camera, pd, qd, t, axis);
  out.cosine = c.a;
  out.gradient = c.d;
  out.valid = std::isfinite(c.a) && c.d.allFinite();
  return out;
}

}  // namespace cotrack
