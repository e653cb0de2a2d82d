#pragma once
// The tracking NMPC's cost terms, each a least-squares residual so that
// Gauss-Newton gives a positive semi-definite Hessian:
//   J = Σ_{k=0..N} [ Σ_agents ‖r_ref‖² + ‖r_input‖² ] + Σ_k ‖r_perception‖² + Σ_k ‖r_avoidance‖²
// Weights are per node and not multiplied by the step dt (the thesis sums over
// nodes, eq. 4.30 and 4.40); doubling N doubles every term alike.

#include <cmath>
#include <numbers>

#include "cotrack/math/quaternion.hpp"
#include "cotrack/math/types.hpp"

namespace cotrack {

/// Diagonal weights Q of the reference term ‖y - y_r‖²_Q (eq. 4.30-4.31) on
/// y = [p, attitude, v, ω, a, α]; defaults are the thesis's table 6.1. The
/// attitude error is the rotation vector log(q ⊗ q_r*) (3 weights, docs/decisions.md,
/// decision 12), where table 6.1 lists 4 quaternion weights of 0.75.
struct ReferenceWeights {
  Vec3<double> position{0.01, 0.01, 0.1};             // [1/m²]
  Vec3<double> attitude{0.75, 0.75, 0.75};            // [1/rad²]
  Vec3<double> velocity{0.25, 0.25, 0.5};             // [s²/m²]
  Vec3<double> angular_velocity{0.5, 0.5, 0.5};       // body frame [s²/rad²]
  Vec3<double> acceleration{1e-5, 1e-5, 1e-5};        // world frame [s⁴/m²]
  Vec3<double> angular_acceleration{1e-5, 1e-5, 1e-5};  // body frame [s⁴/rad²]
  /// Weight on the input u = γ̇ of every rotor [s²/N²] (regularisation; not in table 6.1).
  double input = 1e-6;

  /// All weights as one 18-vector in the order of y.
  Vec<double, 18> stacked() const {
    Vec<double, 18> w;
    w << position, attitude, velocity, angular_velocity, acceleration, angular_acceleration;
    return w;
  }
  /// True when every weight is finite and non-negative.
  bool valid() const {
    const Vec<double, 18> w = stacked();
    return w.allFinite() && (w.array() >= 0).all() && std::isfinite(input) && input >= 0;
  }
};

/// The reference y_r one agent tracks at one node (world frame except ω, α: body).
struct AgentReference {
  Vec3<double> position = Vec3<double>::Zero();
  Vec4<double> attitude = quat_identity();
  Vec3<double> velocity = Vec3<double>::Zero();
  Vec3<double> angular_velocity = Vec3<double>::Zero();
  Vec3<double> acceleration = Vec3<double>::Zero();
  Vec3<double> angular_acceleration = Vec3<double>::Zero();
};

/// Which perception objective the NMPC minimises (docs/decisions.md, decision 10).
enum class PerceptionObjective {
  None,        ///< perception off: reference tracking only
  TraceP,      ///< Σ_k tr P_k, T-optimal, the thesis's choice (eq. 4.40)
  TraceR,      ///< Σ_k tr R_fused,k, the thesis's "R objective" (eq. 4.38-4.39); ignores P
  DeterminantP ///< Σ_k (det P_k)^(1/dim): D-optimal. A monotone transform of log det P
               ///< that stays positive, so it is a squared residual like the others.
};

/// Name of a PerceptionObjective for logs.
inline const char* to_string(PerceptionObjective o) {
  switch (o) {
    case PerceptionObjective::None: return "none";
    case PerceptionObjective::TraceP: return "trace_P";
    case PerceptionObjective::TraceR: return "trace_R";
    case PerceptionObjective::DeterminantP: return "det_P";
  }
  return "unknown";
}

/// Soft collision avoidance (section 4.3.2): a one-sided quadratic penalty
/// w (d_safe - d)² while two agents, or an agent and an obstacle sphere, are
/// closer than d_safe. Eq. 4.33 as printed (‖p_a - p_o‖²) would attract; this is
/// the repulsive form it describes.
struct AvoidanceSettings {
  double weight = 0.0;          ///< w [1/m²]; 0 switches the soft term off
  double agent_distance = 1.0;  ///< d_safe between two agents' centres [m]
  double obstacle_margin = 0.5; ///< added to an obstacle's radius [m]
};

/// Pull of an agent that has lost the target back over the target's predicted
/// position (docs/target_recovery.md). Per agent and node, with e the horizontal
/// offset of the body from the predicted target [m] and g the gate below:
///   r = √(w g) e / (1 + ‖e‖²/δ²)^(1/4),   ‖r‖² = w g ‖e‖² / √(1 + ‖e‖²/δ²),
/// quadratic within δ of the target and linear beyond, so that its gradient is
/// bounded by about w δ wherever the target is and does not scale with the
/// covariance. g = 1 - σ(κ (cos β₀ - cos θ_g)) is fixed per step: the share of the
/// target the agent's camera, levelled (Camera::level_visibility), would miss at
/// node 0, with κ the camera's fov_sharpness. It is ≈ 0 while the agent is over
/// the target, so tracking is unchanged, and ≈ 1 once it has strayed.
struct LostTargetPull {
  double weight = 0.0;  ///< w [1/m²]; 0 switches the pull off
  double scale = 1.0;   ///< δ [m]
  /// θ_g [rad], the gate's cone about the level axis; 0 takes the camera's fov_half_angle.
  double half_angle = 0.0;

  /// nullptr when valid, else what is wrong.
  const char* validate() const {
    if (!(weight >= 0) || !std::isfinite(weight)) return "lost_target_pull.weight must be >= 0 and finite";
    if (!(scale > 0) || !std::isfinite(scale)) return "lost_target_pull.scale must be > 0 and finite";
    if (!(half_angle >= 0) || !(half_angle < std::numbers::pi)) return "lost_target_pull.half_angle must be in [0, pi)";
    return nullptr;
  }
};

/// A static spherical obstacle (world frame).
struct SphereObstacle {
  Vec3<double> center = Vec3<double>::Zero();
  double radius = 0.0;  ///< [m]
};

/// √x continued linearly below `guard` (C¹): Gauss-Newton residual for a variance
/// entry P_ii that may approach 0. A plain clamp broke convergence (docs/decisions.md).
template <class S>
S guarded_sqrt(const S& x, double guard) {
  using std::sqrt;
  if (x >= S(guard)) return sqrt(x);
  const double s = std::sqrt(guard);
  return S(s) + (x - S(guard)) / S(2 * s);
}

/// Hinge residual max(0, d_safe - d) of two points; zero (and zero slope) when
/// d ≥ d_safe or when the points coincide in a degenerate way.
inline double hinge_distance(const Vec3<double>& a, const Vec3<double>& b, double d_safe,
                             Vec3<double>* gradient_a) {
  const Vec3<double> diff = a - b;
  const double d = diff.norm();
  if (!(d < d_safe) || d < 1e-9) {
    if (gradient_a) gradient_a->setZero();
    return 0.0;
  }
  if (gradient_a) *gradient_a = -diff / d;
  return d_safe - d;
}

}  // namespace cotrack
