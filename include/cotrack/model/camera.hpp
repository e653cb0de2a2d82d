#pragma once
// Camera measurement model: the covariance of a target position measurement
// (docs/decisions.md, decision 1, replacing thesis eq. 4.35-4.37), a smooth field-of-view
// weight (decision 2) and the information v R⁻¹ that enters the fused
// information Σ v_i R_i⁻¹ (eq. 4.38) and the embedded Kalman-Bucy filter.
//
// Frames: camera frame C with the optical axis along +z_C; `mounting` rotates
// camera vectors into the body frame, q (unit Hamilton quaternion, body to
// world) rotates body vectors into the world frame. Units SI.
//
// With Δ = target - camera centre, d = ‖Δ‖ and r = Δ / d:
//   R(d)   = s(d) (f_xy I + (f_z - f_xy) r rᵀ)            eigenvalues s f_xy, s f_xy, s f_z (r)
//   R⁻¹(d) = (I / f_xy + (1/f_z - 1/f_xy) r rᵀ) / s(d)
//   s(d)   = (1 + k d² / d_ref²) / (1 + k),   k = variance_growth ≥ 0
// so s(d_ref) = 1, k = 0 keeps the variances constant (the thesis), and a large
// k approaches the pinhole law variance ∝ d². No square root is needed: r rᵀ = Δ Δᵀ / d².
//
// Image-angle terms (the marker camera's, model/marker_camera.hpp and
// docs/marker_camera.md; all zero by default, which leaves the law above): with
// a the optical axis, n the planar tag's unit normal (world, up by default),
//   cos α = a·r / ‖a‖ (off-centre),  cos φ = -a·n / ‖a‖ (image plane against tag plane),
//   u_α = 1 - cos α, u_φ = 1 - cos φ ∈ [0, 2],
//   f_xy → f_xy (1 + c_l u_α^m)(1 + o_l u_φ^m),   f_z → f_z (1 + c_d u_α^m)(1 + o_d u_φ^m),
// every factor ≥ 1 and polynomial in the cosines, so R⁻¹ stays smooth for every
// ray and attitude. covariance(p, q, target) (the simulator's measurement) takes
// α and φ from the optical axis a; information() (what the NMPC plans with)
// takes them from the level axis a_l below, the body levelled with its heading
// kept. The planner credits the image geometry of where the body is, not of how
// it tilts: a multirotor tilts to accelerate, and crediting the tilt made the
// NMPC tilt the camera towards the target, which accelerates the body away from
// it (docs/marker_camera.md, "Planning with the angle terms"). MarkerCamera's
// tag detectability (ray against normal) is not part of this model: for
// downward cameras over a tag on the ground it is 1 wherever the field of view
// is not already 0.
//
// Visibility of the target, θ the angle between the optical axis a (world) and Δ:
//   v = σ(κ (cos θ - cos θ_h)),   σ(t) = 1 / (1 + e^{-t}) = ½ (1 + tanh(t / 2))
// with θ_h = fov_half_angle and κ = fov_sharpness [per unit of cos θ]: v = ½ on
// the FOV cone, → 1 on the axis, → 0 outside; dv/d(cos θ) = κ/4 on the cone.
// Defaults (θ_h = 50°, κ = 40): v = 0.999999 on the axis, 0.993 at 40°, 0.93 at
// 45°, 0.5 at 50°, 0.06 at 55°, 0.003 at 60°, 7e-12 at 90°.
//
// The information (what the NMPC plans with) weights R⁻¹ by the planning visibility
//   v_plan = v + ε (1 - v) (1 + cos β) / 2,   ε = out_of_view_tail,
// β the angle between Δ and the level axis a_l = R(q_l) mounting e_z, q_l =
// (w, 0, 0, z) / √(w² + z²) the rotation about the vertical nearest to q (the
// body levelled, its heading kept). The tail keeps a gradient towards the
// target when it is far outside the view, where v and dv/dθ vanish (e^{-κ Δcos}),
// and it rewards moving the body to where its camera, level, would see the
// target, not tilting the camera towards it: a multirotor tilts to accelerate,
// and tilting a body-fixed camera towards a lost target accelerates the body
// away from it (docs/target_recovery.md). The factor (1 - v) switches the tail
// off inside the view; out of view it credits at most ε of R⁻¹. visibility()
// and in_view() (the simulator's) have no tail.
//
// All functions are generic in the scalar (double or Dual) and branch only on
// degenerate input (non-finite pose or target, q ≈ 0, d < min_distance), where
// the information is exactly zero, never NaN; check() names the case.

#include <array>
#include <cmath>
#include <cstddef>
#include <initializer_list>
#include <numbers>

#include "cotrack/math/dual.hpp"
#include "cotrack/math/quaternion.hpp"
#include "cotrack/math/types.hpp"

namespace cotrack {

/// Why a camera/target geometry is (not) usable.
enum class CameraGeometry {
  ok,
  non_finite_input,     ///< NaN or infinite entries in the pose or target
  degenerate_attitude,  ///< quaternion of (near) zero norm
  camera_at_target      ///< ‖target - camera centre‖ < min_distance: no ray direction
};

/// Human-readable name of a CameraGeometry.
inline const char* to_string(CameraGeometry g) {
  switch (g) {
    case CameraGeometry::ok: return "ok";
    case CameraGeometry::non_finite_input: return "non-finite camera pose or target";
    case CameraGeometry::degenerate_attitude: return "camera attitude quaternion has (near) zero norm";
    case CameraGeometry::camera_at_target: return "camera centre at the target: no ray direction";
  }
  return "unknown";
}

/// What is wrong with a Camera's settings, if anything.
enum class CameraStatus {
  ok,
  invalid_variance,
  invalid_variance_growth,
  invalid_reference_distance,
  invalid_mounting,
  invalid_offset,
  invalid_fov,
  invalid_min_distance,
  invalid_out_of_view_tail,
  invalid_angle_terms,
  invalid_marker_normal
};

/// Human-readable name of a CameraStatus.
inline const char* to_string(CameraStatus s) {
  switch (s) {
    case CameraStatus::ok: return "ok";
    case CameraStatus::invalid_variance: return "f_xy and f_z must be finite and > 0";
    case CameraStatus::invalid_variance_growth: return "variance_growth must be finite and >= 0";
    case CameraStatus::invalid_reference_distance: return "reference_distance must be finite and > 0";
    case CameraStatus::invalid_mounting: return "mounting must be a rotation matrix";
    case CameraStatus::invalid_offset: return "offset must be finite";
    case CameraStatus::invalid_fov: return "need 0 < fov_half_angle < pi and fov_sharpness > 0, finite";
    case CameraStatus::invalid_min_distance: return "min_distance must be finite and > 0";
    case CameraStatus::invalid_out_of_view_tail: return "out_of_view_tail must be in [0, 1)";
    case CameraStatus::invalid_angle_terms:
      return "offcentre_/oblique_ lateral and depth must be finite and >= 0, angle_order in 1..8";
    case CameraStatus::invalid_marker_normal: return "marker_normal must be a finite unit vector";
  }
  return "unknown";
}

/// Information Λ = v R⁻¹ of one camera with its exact first derivatives, from
/// Camera::information_derivatives(): a closed-form alternative to evaluating
/// information() on Duals (several times cheaper at NMPC sizes; same values).
struct InformationDerivatives {
  Mat3<double> value{Mat3<double>::Zero()};  ///< Λ [1/m²]
  /// ∂Λ/∂z_k for z = (p_x, p_y, p_z, q_w, q_x, q_y, q_z, t_x, t_y, t_z): body
  /// position, attitude quaternion components, target position.
  std::array<Mat3<double>, 10> d{};
  CameraGeometry status = CameraGeometry::ok;  ///< not ok: value and d are zero
};

/// A body-fixed camera that measures the target position (one per agent).
struct Camera {
  /// Default mounting: camera +z along body -z (looking down), camera x = body x.
  static Mat3<double> downward() {
    Mat3<double> m = Mat3<double>::Zero();
    m.diagonal() << 1, -1, -1;
    return m;
  }

  /// Lateral measurement variance at the reference distance [m²]. With f_z below,
  /// a level camera 1 m above the target has tr R = 2 f_xy + f_z = 2.805e-3 m²,
  /// thesis table 6.2 static test A (2.80e-3).
  double f_xy = 2.75e-5;
  /// Along-ray (depth) variance at the reference distance [m²]; f_z / f_xy = 100
  /// (docs/decisions.md, decision 1: monocular depth error is 1-2 orders above lateral).
  double f_z = 2.75e-3;
  /// k ≥ 0 in s(d) = (1 + k d²/d_ref²) / (1 + k), the factor on both variances
  /// (file comment); 0 = constant variances, as in the thesis.
  double variance_growth = 0;
  /// d_ref [m]: where the variances equal f_xy, f_z.
  double reference_distance = 1;
  /// Rotation camera → body (columns: camera axes in body coordinates).
  Mat3<double> mounting = downward();
  /// Camera centre in the body frame [m].
  Vec3<double> offset = Vec3<double>::Zero();
  /// θ_h [rad]: visibility is ½ at this angle off the optical axis; in_view's cone.
  double fov_half_angle = 50 * std::numbers::pi / 180;
  /// κ: slope of the visibility logistic per unit of cos θ (file comment).
  double fov_sharpness = 40;
  /// Below this camera-target distance [m] the ray is undefined: information 0.
  double min_distance = 1e-3;
  /// ε ∈ [0, 1): weight of the planning visibility's out-of-view tail (file
  /// comment); 0 gives v_plan = v.
  double out_of_view_tail = 0.05;
  /// c_l ≥ 0: lateral variance factor 1 + c_l u_α^m off the image centre (file comment).
  double offcentre_lateral = 0;
  /// c_d ≥ 0: depth variance factor 1 + c_d u_α^m off the image centre.
  double offcentre_depth = 0;
  /// o_l ≥ 0: lateral variance factor 1 + o_l u_φ^m for an oblique tag.
  double oblique_lateral = 0;
  /// o_d ≥ 0: depth variance factor 1 + o_d u_φ^m for an oblique tag.
  double oblique_depth = 0;
  /// m ∈ 1..8: power of u_α and u_φ in the angle factors.
  int angle_order = 2;
  /// n: unit normal of the planar tag in the world frame (up: a tag on the ground).
  Vec3<double> marker_normal = Vec3<double>::UnitZ();

  /// Whether any image-angle term is on (else R depends on the distance only).
  bool has_angle_terms() const {
    return offcentre_lateral != 0 || offcentre_depth != 0 || oblique_lateral != 0 || oblique_depth != 0;
  }

  /// Checks the settings once, at setup.
  CameraStatus validate() const {
    using std::isfinite;
    if (!isfinite(f_xy) || !isfinite(f_z) || !(f_xy > 0) || !(f_z > 0)) return CameraStatus::invalid_variance;
    if (!isfinite(variance_growth) || !(variance_growth >= 0)) return CameraStatus::invalid_variance_growth;
    if (!isfinite(reference_distance) || !(reference_distance > 0)) return CameraStatus::invalid_reference_distance;
    if (!mounting.allFinite() || !(mounting.transpose() * mounting).isApprox(Mat3<double>::Identity(), 1e-9) ||
        !(mounting.determinant() > 0))
      return CameraStatus::invalid_mounting;
    if (!offset.allFinite()) return CameraStatus::invalid_offset;
    if (!isfinite(fov_half_angle) || !(fov_half_angle > 0) || !(fov_half_angle < std::numbers::pi) ||
        !isfinite(fov_sharpness) || !(fov_sharpness > 0))
      return CameraStatus::invalid_fov;
    if (!isfinite(min_distance) || !(min_distance > 0)) return CameraStatus::invalid_min_distance;
    if (!isfinite(out_of_view_tail) || !(out_of_view_tail >= 0) || !(out_of_view_tail < 1))
      return CameraStatus::invalid_out_of_view_tail;
    for (double c : {offcentre_lateral, offcentre_depth, oblique_lateral, oblique_depth})
      if (!isfinite(c) || !(c >= 0)) return CameraStatus::invalid_angle_terms;
    if (angle_order < 1 || angle_order > 8) return CameraStatus::invalid_angle_terms;
    if (!marker_normal.allFinite() || !(std::abs(marker_normal.norm() - 1) < 1e-9))
      return CameraStatus::invalid_marker_normal;
    return CameraStatus::ok;
  }

  /// Camera centre p + R(q) offset in the world frame [m], for body position p and attitude q.
  template <class S>
  Vec3<S> center(const Vec3<S>& p, const Vec4<S>& q) const {
    if (offset.isZero(0.0)) return p;  // a setting, not the input: no discontinuity
    return p + rotate_constant(q, offset);
  }

  /// Optical axis R(q) mounting e_z in the world frame (unit for unit q).
  template <class S>
  Vec3<S> optical_axis(const Vec4<S>& q) const {
    return rotate_constant(q, Vec3<double>(mounting.col(2)));
  }

  /// s(d) of the file comment, from d² [m²].
  template <class S>
  S variance_scale(const S& distance2) const {
    const double k = variance_growth;
    return (distance2 * (k / (reference_distance * reference_distance)) + 1.0) * (1 / (1 + k));
  }

  /// R = s(d) (f_xy I + (f_z - f_xy) r rᵀ) [m²] for the ray camera_center → target:
  /// the distance law only, without the image-angle terms (use the pose overload
  /// for a camera that has them). Without a ray (d < min_distance or non-finite
  /// input) returns f_z I, the largest reference variance, so it stays finite and conservative.
  template <class S>
  Mat3<S> covariance(const Vec3<S>& camera_center, const Vec3<S>& target) const {
    const Vec3<S> delta = target - camera_center;
    const S d2 = delta.squaredNorm();
    if (!ray_ok(delta, d2)) return Mat3<S>::Identity() * S(f_z);
    const S s = variance_scale(d2);
    Mat3<S> R = (delta * delta.transpose()) * (S(f_z - f_xy) / d2);
    R.diagonal().array() += S(f_xy);
    return R * s;
  }

  /// R⁻¹ = (I / f_xy + (1/f_z - 1/f_xy) r rᵀ) / s(d) [1/m²] in closed form, the
  /// distance law only as covariance(camera_center, target); I / f_z without a ray.
  template <class S>
  Mat3<S> inverse_covariance(const Vec3<S>& camera_center, const Vec3<S>& target) const {
    const Vec3<S> delta = target - camera_center;
    const S d2 = delta.squaredNorm();
    if (!ray_ok(delta, d2)) return Mat3<S>::Identity() * S(1 / f_z);
    return scaled_inverse(delta, d2, S(1) / variance_scale(d2));
  }

  /// R [m²] of an image taken by this camera on a body at (p, q) (world frame,
  /// body to world) of `target`, with the image-angle terms (file comment):
  /// s(d) (f_xy L I + (f_z D - f_xy L) r rᵀ), L and D the lateral and depth
  /// factors. Degenerate geometry: the largest variance the factors allow at
  /// d_ref (u = 2) times I, finite and conservative.
  template <class S>
  Mat3<S> covariance(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return Mat3<S>::Identity() * S(fallback_variance());
    const AngleFactors<S> g = angle_factors(q, delta, d2, false);
    const S s = variance_scale(d2);
    const S lateral = s * f_xy * g.lateral, depth = s * f_z * g.depth;
    Mat3<S> R = (delta * delta.transpose()) * ((depth - lateral) / d2);
    R.diagonal().array() += lateral;
    return R;
  }

  /// Largest variance [m²] the angle factors allow at d_ref (u_α = u_φ = 2):
  /// f_z without angle terms, what the pose covariance() reports without a ray.
  double fallback_variance() const {
    const double w = std::pow(2.0, angle_order);
    const double lateral = f_xy * (1 + offcentre_lateral * w) * (1 + oblique_lateral * w);
    const double depth = f_z * (1 + offcentre_depth * w) * (1 + oblique_depth * w);
    return lateral > depth ? lateral : depth;
  }

  /// Smooth visibility v ∈ [0, 1] of the target from a camera on a body at (p, q)
  /// (file comment); 0 for degenerate input.
  template <class S>
  S visibility(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return S(0);
    return visibility_of_ray(q, delta, d2);
  }

  /// cos θ of the angle θ between the optical axis and the ray from the camera
  /// centre of a body at (p, q) to `target` (the hard field-of-view rows'
  /// quantity, ocp/fov_constraints.hpp), as in_view() tests it: θ ≤ θ_h is
  /// axis_cosine ≥ cos θ_h. 0 for degenerate input (check()).
  template <class S>
  S axis_cosine(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return S(0);
    return cos_angle(q, delta, d2);
  }

  /// Planning visibility v_plan ∈ [0, 1] (file comment): visibility() plus the
  /// out-of-view tail; 0 for degenerate input.
  template <class S>
  S planning_visibility(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return S(0);
    return planning_visibility_of_ray(q, delta, d2);
  }

  /// Visibility of the target from this camera on the body at (p, q) levelled
  /// with its heading kept, σ(κ (cos β - cos θ)) with β the angle between the ray
  /// and the level axis (file comment) and θ = half_angle [rad]; 0 for degenerate input.
  double level_visibility(const Vec3<double>& p, const Vec4<double>& q, const Vec3<double>& target,
                          double half_angle) const {
    if (check(p, q, target) != CameraGeometry::ok) return 0;
    const double t = (level_axis_cosine(p, q, target) - std::cos(half_angle)) * (0.5 * fov_sharpness);
    return (std::tanh(t) + 1.0) * 0.5;
  }

  /// cos β of the angle β between the ray from the camera centre of a body at
  /// (p, q) to `target` and the level axis (the optical axis of the body
  /// levelled with its heading kept, file comment); 0 for degenerate input.
  template <class S>
  S level_axis_cosine(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    using std::sqrt;
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return S(0);
    const Vec3<S> al = rotate_constant(level_quaternion(q), Vec3<double>(mounting.col(2)));
    return al.dot(delta) / sqrt(d2);
  }

  /// Information v_plan R⁻¹ [1/m²] that this camera is planned to contribute about the target,
  /// R with the image angles of the levelled body (file comment).
  /// Exactly zero (never NaN) for degenerate geometry; `status`, if given,
  /// receives the classification. Smooth otherwise, so Dual derivatives are exact.
  template <class S>
  Mat3<S> information(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target,
                      CameraGeometry* status = nullptr) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    const CameraGeometry g = classify(p, q, target, delta, d2);
    if (status) *status = g;
    if (g != CameraGeometry::ok) return Mat3<S>::Zero();
    S weight = planning_visibility_of_ray(q, delta, d2);
    if (variance_growth != 0) weight = weight / variance_scale(d2);
    if (!has_angle_terms()) return scaled_inverse(delta, d2, weight);  // a setting: no discontinuity
    const AngleFactors<S> factors = angle_factors(q, delta, d2, true);
    return scaled_inverse(delta, d2, weight, factors.lateral, factors.depth);
  }

  /// information() and its Jacobian with respect to (p, q, target) in closed form.
  /// Agrees with Dual evaluation of information() to rounding (camera_test).
  InformationDerivatives information_derivatives(const Vec3<double>& p, const Vec4<double>& q,
                                                 const Vec3<double>& target) const {
    InformationDerivatives out;
    for (Mat3<double>& m : out.d) m.setZero();
    const Vec3<double> delta = target - center(p, q);
    const double d2 = delta.squaredNorm();
    out.status = classify(p, q, target, delta, d2);
    if (out.status != CameraGeometry::ok) return out;

    // ∂Δ/∂z (3 x 10) and ∂a/∂z (3 x 10); a depends on q only, Δ = t - p - R(q) o.
    Mat<double, 3, 10> dDelta = Mat<double, 3, 10>::Zero();
    Mat<double, 3, 10> dAxis = Mat<double, 3, 10>::Zero();
    dDelta.leftCols<3>() = -Mat3<double>::Identity();
    dDelta.rightCols<3>() = Mat3<double>::Identity();
    if (!offset.isZero(0.0)) dDelta.middleCols<4>(3) = -rotation_jacobian(q, offset);
    const Vec3<double> m = mounting.col(2);
    dAxis.middleCols<4>(3) = rotation_jacobian(q, m);
    // The level axis a_l = R(q_l) m (file comment) and ∂a_l/∂q through ∂q_l/∂(w, z).
    const Vec4<double> ql = level_quaternion(q);
    const Vec3<double> al = rotate_constant(ql, m);
    Mat<double, 3, 10> dLevelAxis = Mat<double, 3, 10>::Zero();
    const double n = std::hypot(q(0), q(3));
    if ((out_of_view_tail != 0 || has_angle_terms()) && n * n > 1e-12 * q.squaredNorm()) {  // else q_l is constant
      const Mat<double, 3, 4> R_ql = rotation_jacobian(ql, m);
      // ∂q̂/∂y = (I - q̂ q̂ᵀ) / n on y = (w, z), q̂ = (q_l,w, q_l,z).
      const double hw = ql(0), hz = ql(3);
      dLevelAxis.col(3) = (R_ql.col(0) * (1 - hw * hw) - R_ql.col(3) * (hz * hw)) / n;
      dLevelAxis.col(6) = (R_ql.col(3) * (1 - hz * hz) - R_ql.col(0) * (hw * hz)) / n;
    }

    // Scalars: cos θ = a·Δ / √(|a|² d²); σ = ½ (1 + tanh τ), τ = ½ κ (cos θ - cos θ_h);
    // cos β = a_l·Δ / d (|a_l| = 1, β the level-axis angle); v = σ + ε (1 - σ)(1 + cos β)/2;
    // weight w = v / s(d²); angle factors L(cos β, cos φ_l), D(cos β, cos φ_l) of the
    // levelled body (file comment), cos φ_l = -a_l·n; Λ = along Δ Δᵀ + across I with along = w b / d²,
    // across = w / (f_xy L), b = 1/(f_z D) - 1/(f_xy L) (`beta`).
    const Vec3<double> a = optical_axis(q);
    const double n2 = a.squaredNorm(), ad = a.dot(delta);
    const double root = std::sqrt(n2 * d2), c = ad / root;
    const double d = std::sqrt(d2), cb = al.dot(delta) / d;
    const double cphi = -al.dot(marker_normal);  // the levelled body's obliqueness (|a_l| = 1)
    const AngleFactorDerivatives g = angle_factor_derivatives(cb, cphi);
    const double th = std::tanh(0.5 * fov_sharpness * (c - std::cos(fov_half_angle)));
    const double sigma = 0.5 * (1 + th), dsigma_dc = 0.25 * fov_sharpness * (1 - th * th);
    const double tail = 0.5 * out_of_view_tail * (1 + cb);
    const double v = sigma + (1 - sigma) * tail;
    const double dv_dc = dsigma_dc * (1 - tail), dv_dcb = 0.5 * out_of_view_tail * (1 - sigma);
    const double s = variance_scale(d2);
    const double ds_dd2 = variance_growth / (reference_distance * reference_distance) / (1 + variance_growth);
    const double w = v / s, lateral = f_xy * g.lateral, depth = f_z * g.depth;
    const double beta = 1 / depth - 1 / lateral;
    const double along = w * beta / d2, across = w / lateral;

    const Mat3<double> DDt = delta * delta.transpose();
    out.value = along * DDt;
    out.value.diagonal().array() += across;

    for (int k = 0; k < 10; ++k) {
      const Vec3<double> dD = dDelta.col(k), dA = dAxis.col(k);
      const double dd2 = 2 * delta.dot(dD);
      const double dn2 = 2 * a.dot(dA);
      const double dad = a.dot(dD) + delta.dot(dA);
      const double dc = dad / root - 0.5 * c * (dn2 / n2 + dd2 / d2);
      const double dcb = (al.dot(dD) + delta.dot(dLevelAxis.col(k))) / d - 0.5 * cb * dd2 / d2;
      const double dw = (dv_dc * dc + dv_dcb * dcb - w * ds_dd2 * dd2) / s;
      const double dcphi = -marker_normal.dot(dLevelAxis.col(k));
      const double dL = g.lateral_dc * dcb + g.lateral_dcphi * dcphi;
      const double dDepth = g.depth_dc * dcb + g.depth_dcphi * dcphi;
      const double dbeta = -dDepth / (depth * g.depth) + dL / (lateral * g.lateral);
      const double dalong = (beta * (dw - w * dd2 / d2) + w * dbeta) / d2;
      const double dacross = (dw - w * dL / g.lateral) / lateral;
      const Mat3<double> sym = dD * delta.transpose();
      out.d[static_cast<std::size_t>(k)] = dalong * DDt + along * (sym + sym.transpose());
      out.d[static_cast<std::size_t>(k)].diagonal().array() += dacross;
    }
    return out;
  }

  /// Hard field-of-view test for the simulator: θ ≤ θ_h (equivalently v ≥ ½) and
  /// a usable geometry. A target behind the camera is never in view.
  bool in_view(const Vec3<double>& p, const Vec4<double>& q, const Vec3<double>& target) const {
    const Vec3<double> delta = target - center(p, q);
    const double d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return false;
    return cos_angle(q, delta, d2) >= std::cos(fov_half_angle);
  }

  /// Classifies the geometry of a body at (p, q) looking at `target`.
  CameraGeometry check(const Vec3<double>& p, const Vec4<double>& q, const Vec3<double>& target) const {
    const Vec3<double> delta = target - center(p, q);
    return classify(p, q, target, delta, delta.squaredNorm());
  }

 private:
  template <class S>
  static bool finite(const S& x) {
    using std::isfinite;
    return isfinite(value_of(x));
  }

  template <class S>
  bool ray_ok(const Vec3<S>& delta, const S& d2) const {
    return finite(delta(0)) && finite(delta(1)) && finite(delta(2)) && finite(d2) &&
           value_of(d2) >= min_distance * min_distance;
  }

  template <class S>
  CameraGeometry classify(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target, const Vec3<S>& delta,
                          const S& d2) const {
    for (int i = 0; i < 3; ++i)
      if (!finite(p(i)) || !finite(target(i))) return CameraGeometry::non_finite_input;
    for (int i = 0; i < 4; ++i)
      if (!finite(q(i))) return CameraGeometry::non_finite_input;
    if (!(value_of(q.squaredNorm()) > 1e-12)) return CameraGeometry::degenerate_attitude;
    if (!ray_ok(delta, d2)) return CameraGeometry::camera_at_target;
    return CameraGeometry::ok;
  }

  // cos θ = a·Δ / (‖a‖ d), normalised by ‖a‖ so a slightly non-unit q is harmless.
  template <class S>
  S cos_angle(const Vec4<S>& q, const Vec3<S>& delta, const S& d2) const {
    using std::sqrt;
    const Vec3<S> a = optical_axis(q);
    return a.dot(delta) / sqrt(a.squaredNorm() * d2);
  }

  template <class S>
  S visibility_of_ray(const Vec4<S>& q, const Vec3<S>& delta, const S& d2) const {
    using std::tanh;
    // σ(t) = ½ (1 + tanh(t/2)): saturates without overflow, unlike 1 / (1 + e^{-t}).
    const S t = (cos_angle(q, delta, d2) - std::cos(fov_half_angle)) * (0.5 * fov_sharpness);
    return (tanh(t) + 1.0) * 0.5;
  }

  template <class S>
  S planning_visibility_of_ray(const Vec4<S>& q, const Vec3<S>& delta, const S& d2) const {
    const S v = visibility_of_ray(q, delta, d2);
    if (out_of_view_tail == 0) return v;  // a setting, not the input: no discontinuity
    using std::sqrt;
    const Vec3<S> al = rotate_constant(level_quaternion(q), Vec3<double>(mounting.col(2)));
    const S tail = (al.dot(delta) / sqrt(d2) + 1.0) * (0.5 * out_of_view_tail);
    return v + (1.0 - v) * tail;
  }

  // q_l = (w, 0, 0, z) / √(w² + z²): the rotation about the vertical nearest to q
  // (largest |⟨q, q_l⟩|). Identity for a body turned upside down (w = z = 0),
  // where the heading is undefined.
  template <class S>
  static Vec4<S> level_quaternion(const Vec4<S>& q) {
    using std::sqrt;
    const S n2 = q(0) * q(0) + q(3) * q(3);
    if (!(value_of(n2) > 1e-12 * value_of(q.squaredNorm()))) return Vec4<S>(S(1), S(0), S(0), S(0));
    const S n = sqrt(n2);
    return Vec4<S>(q(0) / n, S(0), S(0), q(3) / n);
  }

  // R(q) c for a constant body vector c, as quat_rotate: c + 2w (u × c) + u × (2 u × c),
  // written with mixed scalar-double products (cheaper on Duals than casting c).
  template <class S>
  static Vec3<S> rotate_constant(const Vec4<S>& q, const Vec3<double>& c) {
    const S &w = q(0), &x = q(1), &y = q(2), &z = q(3);
    const Vec3<S> t((y * c(2) - z * c(1)) * 2.0, (z * c(0) - x * c(2)) * 2.0, (x * c(1) - y * c(0)) * 2.0);
    return Vec3<S>(w * t(0) + (y * t(2) - z * t(1)) + c(0), w * t(1) + (z * t(0) - x * t(2)) + c(1),
                   w * t(2) + (x * t(1) - y * t(0)) + c(2));
  }

  // ∂(R(q) c)/∂q (3 x 4) for constant c, R(q) c = c + 2w (u × c) + 2 u × (u × c):
  // ∂/∂w = 2 u × c, ∂/∂u = -2 w [c]× + 2 ((u·c) I + u cᵀ - 2 c uᵀ).
  static Mat<double, 3, 4> rotation_jacobian(const Vec4<double>& q, const Vec3<double>& c) {
    const Vec3<double> u = q.tail<3>();
    Mat<double, 3, 4> D;
    D.col(0) = 2 * cross<double>(u, c);
    D.rightCols<3>() = (2 * u.dot(c)) * Mat3<double>::Identity() + 2 * u * c.transpose() -
                       4 * c * u.transpose() - (2 * q(0)) * skew<double>(c);
    return D;
  }

  // Lateral and depth factors L, D ≥ 1 of the file comment (1 without angle terms).
  template <class S>
  struct AngleFactors {
    S lateral, depth;
  };

  // L, D and their derivatives with respect to cos α and cos φ.
  struct AngleFactorDerivatives {
    double lateral = 1, depth = 1;
    double lateral_dc = 0, lateral_dcphi = 0, depth_dc = 0, depth_dcphi = 0;
  };

  // u^m and d(u^m)/du = m u^(m-1) for the angle order m.
  template <class S>
  S angle_power(const S& u) const {
    S r = u;
    for (int i = 1; i < angle_order; ++i) r = r * u;
    return r;
  }
  double angle_power_slope(double u) const { return angle_order == 1 ? 1.0 : angle_order * std::pow(u, angle_order - 1); }

  // The factors for the optical axis of a body at attitude q, or (`levelled`) of
  // the body turned level with its heading kept (the planning model's, file comment).
  template <class S>
  AngleFactors<S> angle_factors(const Vec4<S>& q, const Vec3<S>& delta, const S& d2, bool levelled) const {
    if (!has_angle_terms()) return {S(1), S(1)};
    using std::sqrt;
    const Vec3<S> a = levelled ? rotate_constant(level_quaternion(q), Vec3<double>(mounting.col(2))) : optical_axis(q);
    const S inv_a = S(1) / sqrt(a.squaredNorm());
    const S ua = angle_power(S(1.0 - a.dot(delta) * inv_a / sqrt(d2)));
    const Vec3<double>& n = marker_normal;
    const S uo = angle_power(S((a(0) * n(0) + a(1) * n(1) + a(2) * n(2)) * inv_a + 1.0));
    return {(ua * offcentre_lateral + 1.0) * (uo * oblique_lateral + 1.0),
            (ua * offcentre_depth + 1.0) * (uo * oblique_depth + 1.0)};
  }

  AngleFactorDerivatives angle_factor_derivatives(double cos_offcentre, double cos_oblique) const {
    AngleFactorDerivatives g;
    if (!has_angle_terms()) return g;
    const double ua = 1 - cos_offcentre, uo = 1 - cos_oblique;
    const double pa = angle_power(ua), po = angle_power(uo);
    const double sa = angle_power_slope(ua), so = angle_power_slope(uo);  // d(u^m)/du; du/dcos = -1
    const double al = 1 + offcentre_lateral * pa, ol = 1 + oblique_lateral * po;
    const double ad = 1 + offcentre_depth * pa, od = 1 + oblique_depth * po;
    g.lateral = al * ol;
    g.depth = ad * od;
    g.lateral_dc = -offcentre_lateral * sa * ol;
    g.lateral_dcphi = -oblique_lateral * so * al;
    g.depth_dc = -offcentre_depth * sa * od;
    g.depth_dcphi = -oblique_depth * so * ad;
    return g;
  }

  // weight · (I / f_xy + (1/f_z - 1/f_xy) Δ Δᵀ / d²), symmetric, built from its
  // six distinct entries with the scalar factors folded first (fewer Dual products).
  template <class S>
  Mat3<S> scaled_inverse(const Vec3<S>& delta, const S& d2, const S& weight) const {
    const S along = weight * (1 / f_z - 1 / f_xy) / d2;
    const S across = weight * (1 / f_xy);
    return symmetric_ray_matrix(delta, along, across);
  }

  // scaled_inverse with f_xy L and f_z D in place of f_xy and f_z.
  template <class S>
  Mat3<S> scaled_inverse(const Vec3<S>& delta, const S& d2, const S& weight, const S& lateral_factor,
                         const S& depth_factor) const {
    const S across = weight / (lateral_factor * f_xy);
    const S along = (weight / (depth_factor * f_z) - across) / d2;
    return symmetric_ray_matrix(delta, along, across);
  }

  // along Δ Δᵀ + across I from its six distinct entries.
  template <class S>
  static Mat3<S> symmetric_ray_matrix(const Vec3<S>& delta, const S& along, const S& across) {
    const Vec3<S> t(along * delta(0), along * delta(1), along * delta(2));
    Mat3<S> M;
    M(0, 0) = t(0) * delta(0) + across;
    M(1, 1) = t(1) * delta(1) + across;
    M(2, 2) = t(2) * delta(2) + across;
    M(0, 1) = M(1, 0) = t(0) * delta(1);
    M(0, 2) = M(2, 0) = t(0) * delta(2);
    M(1, 2) = M(2, 1) = t(1) * delta(2);
    return M;
  }
};

}  // namespace cotrack
