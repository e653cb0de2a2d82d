#pragma once
// What cotrack requires of the models a user plugs in, stated as C++20 concepts
// so that a malformed model fails to compile with a message naming the missing
// piece. Models are plain structs held by value: no base class, no macro.

#include <concepts>

#include "cotrack/math/types.hpp"

namespace cotrack {

/// Value of ẋ = f(x, u) with its Jacobians A = ∂f/∂x, B = ∂f/∂u at one point.
template <int NX, int NU>
struct Linearization {
  Vec<double, NX> f;
  Mat<double, NX, NX> A;
  Mat<double, NX, NU> B;
};

/// A continuous-time controlled system ẋ = f(x, u): compile-time sizes nx, nu and a
/// dynamics function templated on the scalar type, so it can run on double and on
/// Dual numbers (for exact derivatives). Example:
///
///   struct Pendulum {
///     static constexpr int nx = 2, nu = 1;
///     double length = 1.0;
///     template <class S> Vec<S, 2> dynamics(const Vec<S, 2>& x, const Vec<S, 1>& u) const;
///   };
template <class M>
concept DynamicModel = requires {
  { M::nx } -> std::convertible_to<int>;
  { M::nu } -> std::convertible_to<int>;
} && (M::nx > 0) && (M::nu >= 0) && requires(const M& m, const Vec<double, M::nx>& x, const Vec<double, M::nu>& u) {
  { m.template dynamics<double>(x, u) } -> std::convertible_to<Vec<double, M::nx>>;
};

/// A DynamicModel that also provides hand-written Jacobians; integrators then use
/// them instead of automatic differentiation (a test must show both agree).
template <class M>
concept AnalyticallyLinearizable = DynamicModel<M> &&
    requires(const M& m, const Vec<double, M::nx>& x, const Vec<double, M::nu>& u) {
  { m.linearize(x, u) } -> std::convertible_to<Linearization<M::nx, M::nu>>;
};

/// An AnalyticallyLinearizable model that also knows where its A = ∂f/∂x is zero
/// and multiplies by it accordingly: m.add_jacobian_product(A, c, D, out) must do
/// out += c·A·D for the A its linearize() returned and any D with nx rows (nx + nu
/// columns; the RK4 sensitivity recursion). Optional: integrators use a dense
/// product otherwise.
template <class M>
concept StructuredJacobian = AnalyticallyLinearizable<M> &&
    requires(const M& m, const Mat<double, M::nx, M::nx>& A, double c, const Mat<double, M::nx, M::nx + M::nu>& D,
             Mat<double, M::nx, M::nx + M::nu>& out) { m.add_jacobian_product(A, c, D, out); };

/// A linear target motion model x_{k+1} = A(dt) x_k + w, w ~ N(0, Q(dt)), whose
/// position is observed, z = H x + v; with the continuous-time pair (A_c, Q_c)
/// that the embedded Kalman-Bucy filter integrates.
template <class T>
concept TargetMotionModel = requires(const T& t, double dt) {
  { T::dim } -> std::convertible_to<int>;
  { t.A(dt) } -> std::convertible_to<Mat<double, T::dim, T::dim>>;
  { t.Q(dt) } -> std::convertible_to<Mat<double, T::dim, T::dim>>;
  { T::H() } -> std::convertible_to<Mat<double, 3, T::dim>>;
  { t.A_c() } -> std::convertible_to<Mat<double, T::dim, T::dim>>;
  { t.Q_c() } -> std::convertible_to<Mat<double, T::dim, T::dim>>;
};

}  // namespace cotrack
