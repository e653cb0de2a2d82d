#pragma once
// Fixed-size Eigen aliases shared by every cotrack header, and the library's
// overridable debug assertion.

#include <Eigen/Core>

#define COTRACK_VERSION_MAJOR 0
#define COTRACK_VERSION_MINOR 1
#define COTRACK_VERSION_PATCH 0
#define COTRACK_VERSION_STRING "0.1.0"

/// COTRACK_ASSERT(cond, msg): checks a programming-error precondition in debug
/// builds and vanishes under NDEBUG. Define COTRACK_ASSERT before including
/// cotrack to route it into your own handler. Never used for run-time input
/// validation, which returns a status instead.
#ifndef COTRACK_ASSERT
#include <cassert>
#define COTRACK_ASSERT(cond, msg) assert((cond) && (msg))
#endif

namespace cotrack {

/// Column vector of N scalars S (S = double, float, or a Dual for derivatives).
template <class S, int N>
using Vec = Eigen::Matrix<S, N, 1>;

/// R x C matrix of scalars S.
template <class S, int R, int C>
using Mat = Eigen::Matrix<S, R, C>;

template <class S>
using Vec3 = Vec<S, 3>;
template <class S>
using Vec4 = Vec<S, 4>;
template <class S>
using Mat3 = Mat<S, 3, 3>;

/// a × b for 3-vectors of any scalar (keeps <Eigen/Geometry> out of the headers).
template <class S>
Vec3<S> cross(const Vec3<S>& a, const Vec3<S>& b) {
  return Vec3<S>(a(1) * b(2) - a(2) * b(1), a(2) * b(0) - a(0) * b(2), a(0) * b(1) - a(1) * b(0));
}

/// Skew-symmetric matrix [a]× with [a]× b = a × b.
template <class S>
Mat3<S> skew(const Vec3<S>& a) {
  Mat3<S> K;
  K << S(0), -a(2), a(1), a(2), S(0), -a(0), -a(1), a(0), S(0);
  return K;
}

/// Standard gravity [m/s²]; the world frame has z up, so gravity is -g e_z.
inline constexpr double kGravity = 9.81;

}  // namespace cotrack
