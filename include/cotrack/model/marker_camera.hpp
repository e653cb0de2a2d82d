#pragma once
// Marker camera model (issue 21 items 1 and 3): the covariance of a position
// measurement of a planar fiducial tag (ArUco, as in the thesis) that depends
// on the distance, on where in the image the tag is (off-centre) and on how
// the tag's plane is tilted against the image plane (obliqueness), with
// separate along-ray (depth) and lateral terms; its closed-form information;
// the smooth visibility; and a planning visibility with a non-vanishing tail
// so that an agent that has lost the target still has a gradient towards it.
// Fitted to thesis table 6.2 by scripts/fit_marker_camera.py; the fit and
// the choices are explained in docs/marker_camera.md.
//
// Frames and conventions as Camera (model/camera.hpp): camera frame C with the
// optical axis along +z_C; `mounting` rotates camera vectors into the body
// frame, q (unit Hamilton quaternion, body to world) rotates body vectors into
// the world frame; world z up. Units SI, angles in radians.
//
// With c = p + R(q) offset the camera centre, a = R(q) mounting e_z the optical
// axis, Δ = target - c, d = ‖Δ‖, r = Δ / d and n the tag's unit normal (world):
//   cos α = a·r / ‖a‖      off-centre angle α (ray against the optical axis)
//   cos φ = -a·n / ‖a‖     obliqueness φ (image plane against the tag plane;
//                          0 when the camera looks straight onto the tag face)
//   cos ψ = -n·r           ray against the tag normal (seen face-on at ψ = 0)
//   u_α = 1 - cos α, u_φ = 1 - cos φ ∈ [0, 2]
//   s(d) = (1 + k d²/d_ref²) / (1 + k)                       distance law
//   ℓ = s f_xy (1 + c_l u_α^m)(1 + o_l u_φ^m)                lateral variance [m²]
//   δ = s f_z  (1 + c_d u_α^m)(1 + o_d u_φ^m)                depth variance (along r) [m²]
//   R   = ℓ I + (δ - ℓ) r rᵀ                                 eigenvalues ℓ, ℓ, δ (r)
//   R⁻¹ = I / ℓ + (1/δ - 1/ℓ) r rᵀ                           closed form, no inverse
// Every factor is ≥ 1 and polynomial in the cosines, so R⁻¹ is smooth on the
// whole sphere of rays and of attitudes.
//
// Visibility (the camera's field of view times the tag's detectability):
//   v = v_fov v_face,  v_fov = σ(κ (cos α - cos θ_h)),  v_face = σ(κ_f (cos ψ - cos ψ_max)),
//   σ(t) = 1 / (1 + e^{-t}) = ½ (1 + tanh(t/2)).
// Planning visibility, for the NMPC's prediction only (issue 21 item 3):
//   v_plan = v_face (v_fov + ε (1 - v_fov) (1 + cos α)/2)
// The tail ε (1 - v_fov)(1 + cos α)/2 grows monotonically with cos α over the
// whole sphere, so its gradient turns the optical axis towards the predicted
// target from any attitude except the exact antipode; the factor (1 - v_fov)
// switches it off in the view, where v_fov ≈ 1, so the in-view optimum barely
// moves (measured in marker_camera_test, docs/marker_camera.md).
//
// Why the obliqueness is φ (axis against normal) and not the ray against the
// normal ψ: in thesis set-ups c and d (figure 6.10) the cameras sit at the same
// places, so ψ = 45° in both, and d differs from c only by pointing the axis at
// the tag (α: 45° → 0). A model that grows with α and ψ alone therefore gives d
// a smaller R than c, while the table has d 2.76 times larger; φ (0 in c, 45° in
// d) is what the thesis calls "the tag oblique with respect to the camera". ψ
// enters the visibility: a tag seen edge-on or from behind is not detected.
//
// All functions are generic in the scalar (double or Dual) and branch only on
// degenerate input (non-finite pose or target, q ≈ 0, d < min_distance), where
// the information is exactly zero, never NaN; check() names the case.

#include <cmath>
#include <cstddef>
#include <initializer_list>
#include <numbers>

#include "cotrack/math/dual.hpp"
#include "cotrack/math/quaternion.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/model/camera.hpp"

namespace cotrack {

/// What is wrong with a MarkerCamera's settings, if anything.
enum class MarkerCameraStatus {
  ok,
  invalid_variance,
  invalid_variance_growth,
  invalid_reference_distance,
  invalid_angle_terms,
  invalid_angle_order,
  invalid_marker_normal,
  invalid_mounting,
  invalid_offset,
  invalid_fov,
  invalid_facing,
  invalid_tail,
  invalid_min_distance
};

/// Human-readable name of a MarkerCameraStatus.
inline const char* to_string(MarkerCameraStatus s) {
  switch (s) {
    case MarkerCameraStatus::ok: return "ok";
    case MarkerCameraStatus::invalid_variance: return "f_xy and f_z must be finite and > 0";
    case MarkerCameraStatus::invalid_variance_growth: return "variance_growth must be finite and >= 0";
    case MarkerCameraStatus::invalid_reference_distance: return "reference_distance must be finite and > 0";
    case MarkerCameraStatus::invalid_angle_terms:
      return "offcentre_* and oblique_* coefficients must be finite and >= 0";
    case MarkerCameraStatus::invalid_angle_order: return "angle_order must be between 1 and 8";
    case MarkerCameraStatus::invalid_marker_normal: return "marker_normal must be a finite unit vector";
    case MarkerCameraStatus::invalid_mounting: return "mounting must be a rotation matrix";
    case MarkerCameraStatus::invalid_offset: return "offset must be finite";
    case MarkerCameraStatus::invalid_fov: return "need 0 < fov_half_angle < pi and fov_sharpness > 0, finite";
    case MarkerCameraStatus::invalid_facing: return "need 0 < facing_limit < pi and facing_sharpness > 0, finite";
    case MarkerCameraStatus::invalid_tail: return "tail_weight must be finite and in [0, 1)";
    case MarkerCameraStatus::invalid_min_distance: return "min_distance must be finite and > 0";
  }
  return "unknown";
}

/// The settings of a MarkerCamera (file comment for the symbols). Defaults:
/// scripts/fit_marker_camera.py's fit to thesis table 6.2, rounded to four
/// significant digits, with ρ = f_z/f_xy = 1000, c_d = 0, m = 2 fixed.
struct MarkerCameraParameters {
  /// Lateral variance on the axis, head-on, at d_ref [m²] (σ = 1.7 mm).
  /// tr R = 2 f_xy + f_z = 2.80e-3 m² there: table 6.2, static test a.
  double f_xy = 2.794e-6;
  /// Depth (along-ray) variance on the axis, head-on, at d_ref [m²]; f_z/f_xy = 1000 (issue 21).
  double f_z = 2.794e-3;
  /// k ≥ 0 in s(d) = (1 + k d²/d_ref²)/(1 + k) [-]: s(d_ref) = 1, s → d²/d_ref²
  /// for large k; fitted with c_l to static test b and A/C.
  double variance_growth = 26.98;
  /// d_ref [m]: where s = 1.
  double reference_distance = 1;
  /// c_l ≥ 0: lateral growth off-centre, factor 1 + c_l u_α^m [-] (11.9 at α = 45°).
  double offcentre_lateral = 127.5;
  /// c_d ≥ 0: depth growth off-centre [-]; 0: the table needs none beyond s(d).
  double offcentre_depth = 0;
  /// o_l ≥ 0: lateral growth with obliqueness, factor 1 + o_l u_φ^m [-] (440 at φ = 45°).
  double oblique_lateral = 5121;
  /// o_d ≥ 0: depth growth with obliqueness [-] (1.94 at φ = 45°).
  double oblique_depth = 10.99;
  /// m ∈ [1, 8]: power of u = 1 - cos in the angle factors. 2 keeps the factors
  /// flat near the centre (∝ angle⁴, like radial lens distortion) and steep at the edge.
  int angle_order = 2;
  /// Unit normal of the tag's face in the world frame (upward: a tag on the ground).
  Vec3<double> marker_normal = Vec3<double>::UnitZ();
  /// Rotation camera → body (columns: camera axes in body coordinates); looking down.
  Mat3<double> mounting = Camera::downward();
  /// Camera centre in the body frame [m].
  Vec3<double> offset = Vec3<double>::Zero();
  /// θ_h [rad]: the field-of-view logistic is ½ at this off-centre angle; in_view's cone.
  double fov_half_angle = 50 * std::numbers::pi / 180;
  /// κ: slope of the field-of-view logistic per unit of cos α.
  double fov_sharpness = 40;
  /// ψ_max [rad]: the tag's detectability is ½ when the ray is this far from its normal.
  double facing_limit = 80 * std::numbers::pi / 180;
  /// κ_f: slope of the detectability logistic per unit of cos ψ.
  double facing_sharpness = 40;
  /// ε ∈ [0, 1): weight of the planning visibility's out-of-view tail
  /// (docs/marker_camera.md: the in-view optimum moves < 1 mm at this value).
  double tail_weight = 0.05;
  /// Below this camera-target distance [m] the ray is undefined: information 0.
  double min_distance = 1e-3;
};

/// Lateral and depth variances of one view [m²] (file comment's ℓ and δ).
template <class S>
struct MarkerVariances {
  S lateral;  ///< ℓ: across the ray, both directions [m²]
  S depth;    ///< δ: along the ray [m²]
};

/// A body-fixed camera measuring the position of a planar tag; a drop-in for
/// Camera with the same pose arguments (body position p [m], attitude q,
/// target [m], world frame). Unlike Camera, covariance() needs the attitude.
struct MarkerCamera : MarkerCameraParameters {
  /// Checks the settings once, at setup.
  MarkerCameraStatus validate() const {
    using std::isfinite;
    if (!isfinite(f_xy) || !isfinite(f_z) || !(f_xy > 0) || !(f_z > 0)) return MarkerCameraStatus::invalid_variance;
    if (!isfinite(variance_growth) || !(variance_growth >= 0)) return MarkerCameraStatus::invalid_variance_growth;
    if (!isfinite(reference_distance) || !(reference_distance > 0))
      return MarkerCameraStatus::invalid_reference_distance;
    for (double c : {offcentre_lateral, offcentre_depth, oblique_lateral, oblique_depth})
      if (!isfinite(c) || !(c >= 0)) return MarkerCameraStatus::invalid_angle_terms;
    if (angle_order < 1 || angle_order > 8) return MarkerCameraStatus::invalid_angle_order;
    if (!marker_normal.allFinite() || !(std::abs(marker_normal.norm() - 1) < 1e-9))
      return MarkerCameraStatus::invalid_marker_normal;
    if (!mounting.allFinite() || !(mounting.transpose() * mounting).isApprox(Mat3<double>::Identity(), 1e-9) ||
        !(mounting.determinant() > 0))
      return MarkerCameraStatus::invalid_mounting;
    if (!offset.allFinite()) return MarkerCameraStatus::invalid_offset;
    if (!isfinite(fov_half_angle) || !(fov_half_angle > 0) || !(fov_half_angle < std::numbers::pi) ||
        !isfinite(fov_sharpness) || !(fov_sharpness > 0))
      return MarkerCameraStatus::invalid_fov;
    if (!isfinite(facing_limit) || !(facing_limit > 0) || !(facing_limit < std::numbers::pi) ||
        !isfinite(facing_sharpness) || !(facing_sharpness > 0))
      return MarkerCameraStatus::invalid_facing;
    if (!isfinite(tail_weight) || !(tail_weight >= 0) || !(tail_weight < 1)) return MarkerCameraStatus::invalid_tail;
    if (!isfinite(min_distance) || !(min_distance > 0)) return MarkerCameraStatus::invalid_min_distance;
    return MarkerCameraStatus::ok;
  }

  /// Camera centre p + R(q) offset in the world frame [m].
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

  /// s(d) of the file comment [-], from d² [m²].
  template <class S>
  S variance_scale(const S& distance2) const {
    const double k = variance_growth;
    return (distance2 * (k / (reference_distance * reference_distance)) + 1.0) * (1 / (1 + k));
  }

  /// ℓ and δ [m²] of the file comment for a body at (p, q) looking at `target`;
  /// the fallback variance (below) on both for degenerate geometry.
  template <class S>
  MarkerVariances<S> variances(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok)
      return {S(fallback_variance()), S(fallback_variance())};
    const Angles<S> g = angles(q, delta, d2);
    return variances_of(g, d2);
  }

  /// R = ℓ I + (δ - ℓ) r rᵀ [m²], symmetric positive definite. For degenerate
  /// geometry the fallback variance times I: finite and conservative.
  template <class S>
  Mat3<S> covariance(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok)
      return Mat3<S>::Identity() * S(fallback_variance());
    const MarkerVariances<S> var = variances_of(angles(q, delta, d2), d2);
    Mat3<S> R = (delta * delta.transpose()) * ((var.depth - var.lateral) / d2);
    R.diagonal().array() += var.lateral;
    return R;
  }

  /// R⁻¹ = I/ℓ + (1/δ - 1/ℓ) r rᵀ [1/m²] in closed form; I / fallback for
  /// degenerate geometry (the inverse of covariance() there).
  template <class S>
  Mat3<S> inverse_covariance(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok)
      return Mat3<S>::Identity() * S(1 / fallback_variance());
    const MarkerVariances<S> var = variances_of(angles(q, delta, d2), d2);
    return weighted_inverse(delta, d2, var, S(1));
  }

  /// Largest variance the angle factors allow at d_ref [m²] (u_α = u_φ = 2):
  /// what covariance() reports when there is no ray.
  double fallback_variance() const {
    const double w = std::pow(2.0, angle_order);
    const double lat = f_xy * (1 + offcentre_lateral * w) * (1 + oblique_lateral * w);
    const double dep = f_z * (1 + offcentre_depth * w) * (1 + oblique_depth * w);
    return lat > dep ? lat : dep;
  }

  /// Visibility v ∈ [0, 1] (file comment): field of view times detectability; 0 for degenerate input.
  template <class S>
  S visibility(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return S(0);
    return weights(angles(q, delta, d2)).view;
  }

  /// Planning visibility v_plan ∈ [0, 1] (file comment): v plus the out-of-view
  /// tail; for the NMPC's prediction only, never for the filter or simulator.
  template <class S>
  S planning_visibility(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return S(0);
    return weights(angles(q, delta, d2)).plan;
  }

  /// Information v R⁻¹ [1/m²] this camera contributes about the target. Exactly
  /// zero (never NaN) for degenerate geometry; `status`, if given, receives the
  /// classification. Smooth otherwise, so Dual derivatives are exact.
  template <class S>
  Mat3<S> information(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target,
                      CameraGeometry* status = nullptr) const {
    return information_impl(p, q, target, false, status);
  }

  /// Planning information v_plan R⁻¹ [1/m²]: information() with the
  /// out-of-view tail, for the NMPC's embedded filter (issue 21 item 3).
  template <class S>
  Mat3<S> planning_information(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target,
                               CameraGeometry* status = nullptr) const {
    return information_impl(p, q, target, true, status);
  }

  /// information() and its Jacobian with respect to z = (p, q, target) (the
  /// layout of InformationDerivatives), from one Dual<double, 10> evaluation.
  InformationDerivatives information_derivatives(const Vec3<double>& p, const Vec4<double>& q,
                                                 const Vec3<double>& target) const {
    return derivatives_impl(p, q, target, false);
  }

  /// planning_information() and its Jacobian, as information_derivatives().
  InformationDerivatives planning_information_derivatives(const Vec3<double>& p, const Vec4<double>& q,
                                                          const Vec3<double>& target) const {
    return derivatives_impl(p, q, target, true);
  }

  /// Hard test for the simulator: α ≤ θ_h and ψ ≤ ψ_max (inside the field of
  /// view and the tag seen from its face) and a usable geometry.
  bool in_view(const Vec3<double>& p, const Vec4<double>& q, const Vec3<double>& target) const {
    const Vec3<double> delta = target - center(p, q);
    const double d2 = delta.squaredNorm();
    if (classify(p, q, target, delta, d2) != CameraGeometry::ok) return false;
    const Angles<double> g = angles(q, delta, d2);
    return g.cos_offcentre >= std::cos(fov_half_angle) && g.cos_facing >= std::cos(facing_limit);
  }

  /// Classifies the geometry of a body at (p, q) looking at `target`.
  CameraGeometry check(const Vec3<double>& p, const Vec4<double>& q, const Vec3<double>& target) const {
    const Vec3<double> delta = target - center(p, q);
    return classify(p, q, target, delta, delta.squaredNorm());
  }

 private:
  template <class S>
  struct Angles {
    S cos_offcentre;  // cos α
    S cos_oblique;    // cos φ
    S cos_facing;     // cos ψ
  };

  template <class S>
  struct Weights {
    S view;  // v
    S plan;  // v_plan
  };

  template <class S>
  static bool finite(const S& x) {
    using std::isfinite;
    return isfinite(value_of(x));
  }

  template <class S>
  CameraGeometry classify(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target, const Vec3<S>& delta,
                          const S& d2) const {
    for (int i = 0; i < 3; ++i)
      if (!finite(p(i)) || !finite(target(i))) return CameraGeometry::non_finite_input;
    for (int i = 0; i < 4; ++i)
      if (!finite(q(i))) return CameraGeometry::non_finite_input;
    if (!(value_of(q.squaredNorm()) > 1e-12)) return CameraGeometry::degenerate_attitude;
    if (!finite(delta(0)) || !finite(delta(1)) || !finite(delta(2)) || !finite(d2) ||
        !(value_of(d2) >= min_distance * min_distance))
      return CameraGeometry::camera_at_target;
    return CameraGeometry::ok;
  }

  // The three cosines, normalised by ‖a‖ so a slightly non-unit q is harmless.
  template <class S>
  Angles<S> angles(const Vec4<S>& q, const Vec3<S>& delta, const S& d2) const {
    using std::sqrt;
    const Vec3<S> a = optical_axis(q);
    const S inv_a = S(1) / sqrt(a.squaredNorm());
    const S inv_d = S(1) / sqrt(d2);
    const Vec3<double>& n = marker_normal;
    const S an = a(0) * n(0) + a(1) * n(1) + a(2) * n(2);
    const S dn = delta(0) * n(0) + delta(1) * n(1) + delta(2) * n(2);
    return {a.dot(delta) * inv_a * inv_d, -an * inv_a, -dn * inv_d};
  }

  template <class S>
  S power(const S& u) const {
    S r = u;
    for (int i = 1; i < angle_order; ++i) r = r * u;
    return r;
  }

  template <class S>
  MarkerVariances<S> variances_of(const Angles<S>& g, const S& d2) const {
    const S ua = power(S(1.0 - g.cos_offcentre)), uo = power(S(1.0 - g.cos_oblique));
    const S s = variance_scale(d2);
    const S lat = s * f_xy * (ua * offcentre_lateral + 1.0) * (uo * oblique_lateral + 1.0);
    const S dep = s * f_z * (ua * offcentre_depth + 1.0) * (uo * oblique_depth + 1.0);
    return {lat, dep};
  }

  // σ(κ (x - x0)) written as ½ (1 + tanh(κ (x - x0)/2)): saturates without overflow.
  template <class S>
  static S logistic(const S& x, double x0, double sharpness) {
    using std::tanh;
    return (tanh((x - x0) * (0.5 * sharpness)) + 1.0) * 0.5;
  }

  template <class S>
  Weights<S> weights(const Angles<S>& g) const {
    const S fov = logistic(g.cos_offcentre, std::cos(fov_half_angle), fov_sharpness);
    const S facing = logistic(g.cos_facing, std::cos(facing_limit), facing_sharpness);
    const S view = fov * facing;
    const S tail = (S(1.0) - fov) * (g.cos_offcentre + 1.0) * (0.5 * tail_weight);
    return {view, (fov + tail) * facing};
  }

  // weight · (I/ℓ + (1/δ - 1/ℓ) Δ Δᵀ / d²), symmetric, from its six distinct entries.
  template <class S>
  static Mat3<S> weighted_inverse(const Vec3<S>& delta, const S& d2, const MarkerVariances<S>& var, const S& weight) {
    const S across = weight / var.lateral;
    const S along = (weight / var.depth - across) / d2;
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

  template <class S>
  Mat3<S> information_impl(const Vec3<S>& p, const Vec4<S>& q, const Vec3<S>& target, bool planning,
                           CameraGeometry* status) const {
    const Vec3<S> delta = target - center(p, q);
    const S d2 = delta.squaredNorm();
    const CameraGeometry geometry = classify(p, q, target, delta, d2);
    if (status) *status = geometry;
    if (geometry != CameraGeometry::ok) return Mat3<S>::Zero();
    const Angles<S> g = angles(q, delta, d2);
    const Weights<S> w = weights(g);
    return weighted_inverse(delta, d2, variances_of(g, d2), planning ? w.plan : w.view);
  }

  InformationDerivatives derivatives_impl(const Vec3<double>& p, const Vec4<double>& q, const Vec3<double>& target,
                                          bool planning) const {
    using D = Dual<double, 10>;
    InformationDerivatives out;
    for (Mat3<double>& m : out.d) m.setZero();
    out.status = check(p, q, target);
    if (out.status != CameraGeometry::ok) return out;
    Vec3<D> pd, td;
    Vec4<D> qd;
    for (int i = 0; i < 3; ++i) pd(i) = D::variable(p(i), i);
    for (int i = 0; i < 4; ++i) qd(i) = D::variable(q(i), 3 + i);
    for (int i = 0; i < 3; ++i) td(i) = D::variable(target(i), 7 + i);
    const Mat3<D> L = information_impl(pd, qd, td, planning, nullptr);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        out.value(r, c) = L(r, c).a;
        for (int k = 0; k < 10; ++k) out.d[static_cast<std::size_t>(k)](r, c) = L(r, c).d(k);
      }
    return out;
  }

  // R(q) c for a constant body vector c: c + 2w (u × c) + u × (2 u × c), with
  // mixed scalar-double products (cheaper on Duals than casting c).
  template <class S>
  static Vec3<S> rotate_constant(const Vec4<S>& q, const Vec3<double>& c) {
    const S &w = q(0), &x = q(1), &y = q(2), &z = q(3);
    const Vec3<S> t((y * c(2) - z * c(1)) * 2.0, (z * c(0) - x * c(2)) * 2.0, (x * c(1) - y * c(0)) * 2.0);
    return Vec3<S>(w * t(0) + (y * t(2) - z * t(1)) + c(0), w * t(1) + (z * t(0) - x * t(2)) + c(1),
                   w * t(2) + (x * t(1) - y * t(0)) + c(2));
  }
};

}  // namespace cotrack
