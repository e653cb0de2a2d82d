#pragma once
// Unit-quaternion algebra on plain 4-vectors, generic in the scalar type.
//
// Convention (docs/decisions.md): Hamilton product, storage (w, x, y, z), a quaternion
// q maps body-frame vectors to the world frame: v_W = q ⊗ [0; v_B] ⊗ q*.
// Rotation vectors φ (axis · angle, rad) connect to quaternions through
// exp(φ) = [cos(|φ|/2); sin(|φ|/2) φ/|φ|], so ‖log(q)‖ is the rotation angle.

#include <cmath>

#include "cotrack/math/types.hpp"

namespace cotrack {

/// Hamilton product a ⊗ b of quaternions stored (w, x, y, z).
template <class S>
Vec4<S> quat_multiply(const Vec4<S>& a, const Vec4<S>& b) {
  Vec4<S> r;
  r(0) = a(0) * b(0) - a(1) * b(1) - a(2) * b(2) - a(3) * b(3);
  r(1) = a(0) * b(1) + a(1) * b(0) + a(2) * b(3) - a(3) * b(2);
  r(2) = a(0) * b(2) - a(1) * b(3) + a(2) * b(0) + a(3) * b(1);
  r(3) = a(0) * b(3) + a(1) * b(2) - a(2) * b(1) + a(3) * b(0);
  return r;
}

/// Left-multiplication matrix L(a) with a ⊗ b = L(a) b.
template <class S>
Mat<S, 4, 4> quat_left_matrix(const Vec4<S>& a) {
  Mat<S, 4, 4> L;
  L << a(0), -a(1), -a(2), -a(3),
       a(1),  a(0), -a(3),  a(2),
       a(2),  a(3),  a(0), -a(1),
       a(3), -a(2),  a(1),  a(0);
  return L;
}

/// Right-multiplication matrix R(b) with a ⊗ b = R(b) a.
template <class S>
Mat<S, 4, 4> quat_right_matrix(const Vec4<S>& b) {
  Mat<S, 4, 4> R;
  R << b(0), -b(1), -b(2), -b(3),
       b(1),  b(0),  b(3), -b(2),
       b(2), -b(3),  b(0),  b(1),
       b(3),  b(2), -b(1),  b(0);
  return R;
}

/// Conjugate q* = (w, -x, -y, -z); the inverse of a unit quaternion.
template <class S>
Vec4<S> quat_conjugate(const Vec4<S>& q) {
  return Vec4<S>(q(0), -q(1), -q(2), -q(3));
}

/// q / ‖q‖. The caller guarantees q ≠ 0.
template <class S>
Vec4<S> quat_normalized(const Vec4<S>& q) {
  using std::sqrt;
  return q / sqrt(q.squaredNorm());
}

/// Identity rotation (1, 0, 0, 0).
template <class S = double>
Vec4<S> quat_identity() {
  return Vec4<S>(S(1), S(0), S(0), S(0));
}

/// Rotation matrix R(q) (body to world) of a unit quaternion.
template <class S>
Mat3<S> quat_to_rotation(const Vec4<S>& q) {
  const S w = q(0), x = q(1), y = q(2), z = q(3);
  Mat3<S> R;
  R << S(1) - S(2) * (y * y + z * z), S(2) * (x * y - w * z), S(2) * (x * z + w * y),
       S(2) * (x * y + w * z), S(1) - S(2) * (x * x + z * z), S(2) * (y * z - w * x),
       S(2) * (x * z - w * y), S(2) * (y * z + w * x), S(1) - S(2) * (x * x + y * y);
  return R;
}

/// q ⊗ [0; v] ⊗ q* for a unit quaternion q: rotates body vector v into the world frame.
template <class S>
Vec3<S> quat_rotate(const Vec4<S>& q, const Vec3<S>& v) {
  // v + 2 w (u × v) + 2 u × (u × v), u = vector part: 30 flops instead of two products.
  const Vec3<S> u = q.template tail<3>();
  const Vec3<S> t = S(2) * cross<S>(u, v);
  return v + q(0) * t + cross<S>(u, t);
}

/// exp map: rotation vector φ [rad] → unit quaternion, smooth at φ = 0.
template <class S>
Vec4<S> quat_exp(const Vec3<S>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const S angle2 = phi.squaredNorm();
  Vec4<S> q;
  if (angle2 < S(1e-12)) {
    // Taylor series to second order; exact to double precision here.
    q(0) = S(1) - angle2 / S(8);
    q.template tail<3>() = (S(0.5) - angle2 / S(48)) * phi;
    return q;
  }
  const S angle = sqrt(angle2);
  q(0) = cos(angle / S(2));
  q.template tail<3>() = (sin(angle / S(2)) / angle) * phi;
  return q;
}

/// log map: unit quaternion → rotation vector φ with ‖φ‖ ∈ [0, π]. q and -q give
/// the same φ (the sign of w is folded in), so log is a function of the attitude.
template <class S>
Vec3<S> quat_log(const Vec4<S>& q_in) {
  using std::atan2;
  using std::sqrt;
  const Vec4<S> q = q_in(0) < S(0) ? Vec4<S>(-q_in) : q_in;
  const Vec3<S> u = q.template tail<3>();
  const S s2 = u.squaredNorm();
  if (s2 < S(1e-16)) {
    // φ = 2 u / w (1 - s²/(3 w²)) near the identity.
    return (S(2) / q(0)) * (S(1) - s2 / (S(3) * q(0) * q(0))) * u;
  }
  const S s = sqrt(s2);
  return (S(2) * atan2(s, q(0)) / s) * u;
}

/// Geodesic distance ‖log(a ⊗ b*)‖ [rad] between two attitudes; d(q, -q) = 0.
template <class S>
S quat_distance(const Vec4<S>& a, const Vec4<S>& b) {
  using std::sqrt;
  const Vec3<S> phi = quat_log(quat_multiply(a, quat_conjugate(b)));
  return sqrt(phi.squaredNorm());
}

/// Attitude kinematics q̇ = ½ q ⊗ [0; ω] with ω the angular velocity in the BODY
/// frame (docs/decisions.md, decision 2: thesis eq. 4.4 writes ½ [0; ω] ⊗ q, which is the
/// world-frame form and is inconsistent with Euler's equation in eq. 4.5).
template <class S>
Vec4<S> quat_derivative(const Vec4<S>& q, const Vec3<S>& omega_body) {
  const S w = q(0), x = q(1), y = q(2), z = q(3);
  const S p = omega_body(0), r = omega_body(1), s = omega_body(2);
  return S(0.5) * Vec4<S>(-x * p - y * r - z * s,
                           w * p + y * s - z * r,
                           w * r - x * s + z * p,
                           w * s + x * r - y * p);
}

}  // namespace cotrack
