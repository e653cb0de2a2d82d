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

/// Rows of a transposed RK4 stage sensitivity Dᵀ, D = ∂k/∂[x; u] (nx x (nx + nu)):
/// nx + nu rounded up to whole 512-bit registers, so that every column of Dᵀ (a
/// row of D) is a run of full SIMD packets. The padding rows are zero.
template <int NX, int NU>
inline constexpr int kStageRows = (NX + NU + 7) / 8 * 8;

/// An AnalyticallyLinearizable model that also knows where its Jacobians are zero
/// and forms the RK4 stage sensitivity by them (integrate/rk4.hpp):
/// m.transposed_stage_sensitivity(x, u, c, D_prev_t, D_t) must return f(x, u)
/// and set D_t = ([A B] + c·A·D_prev)ᵀ for the A, B that linearize(x, u)
/// returns, with D_prev_t = D_prevᵀ (nullptr: D_prev = 0), both kStageRows x nx
/// with zero padding rows, which D_t keeps. Row i of D is then column i of D_t,
/// and the product is a sum of A(i, l) times whole columns l of D_prev_t, one
/// per non-zero of A. Optional: integrators use linearize and dense products
/// otherwise.
template <class M>
concept StructuredJacobian = AnalyticallyLinearizable<M> &&
    requires(const M& m, const Vec<double, M::nx>& x, const Vec<double, M::nu>& u, double c,
             const Mat<double, kStageRows<M::nx, M::nu>, M::nx>* D_prev_t,
             Mat<double, kStageRows<M::nx, M::nu>, M::nx>& D_t) {
  { m.transposed_stage_sensitivity(x, u, c, D_prev_t, D_t) } -> std::convertible_to<Vec<double, M::nx>>;
};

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
