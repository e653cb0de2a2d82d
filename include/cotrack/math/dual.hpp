#pragma once
// Forward-mode automatic differentiation: Dual<T, N> carries a value and N
// directional derivatives, fixed at compile time, so a Dual vector lives on the
// stack and Eigen can use it as a scalar type. Every model in cotrack is
// templated on its scalar, so derivatives come from evaluating it on Duals.

#include <cmath>
#include <type_traits>

#include "cotrack/math/types.hpp"

namespace cotrack {

/// a + Σ d_i ε_i with ε_i ε_j = 0: value a and gradient d (N directions).
template <class T, int N>
struct Dual {
  using Gradient = Eigen::Matrix<T, N, 1>;
  T a{0};
  Gradient d{Gradient::Zero()};

  Dual() = default;
  // Implicit from a plain number, so model code can write S(2) * x or x + 1.0.
  Dual(T value) : a(value) {}  // NOLINT(google-explicit-constructor)
  template <class U, class = std::enable_if_t<std::is_arithmetic_v<U> && !std::is_same_v<U, T>>>
  Dual(U value) : a(static_cast<T>(value)) {}  // NOLINT(google-explicit-constructor)
  Dual(T value, const Gradient& grad) : a(value), d(grad) {}

  /// The i-th seed variable: value `value`, derivative e_i.
  static Dual variable(T value, int i) {
    Dual x(value);
    x.d(i) = T(1);
    return x;
  }

  Dual& operator+=(const Dual& o) { a += o.a; d += o.d; return *this; }
  Dual& operator-=(const Dual& o) { a -= o.a; d -= o.d; return *this; }
  Dual& operator*=(const Dual& o) { d = d * o.a + o.d * a; a *= o.a; return *this; }
  Dual& operator/=(const Dual& o) {
    const T inv = T(1) / o.a;
    a *= inv;
    d = (d - a * o.d) * inv;
    return *this;
  }
  Dual& operator+=(T s) { a += s; return *this; }
  Dual& operator-=(T s) { a -= s; return *this; }
  Dual& operator*=(T s) { a *= s; d *= s; return *this; }
  Dual& operator/=(T s) { a /= s; d /= s; return *this; }
};

/// Value part of a Dual, or the number itself.
template <class T>
constexpr const T& value_of(const T& x) { return x; }
template <class T, int N>
constexpr const T& value_of(const Dual<T, N>& x) { return x.a; }

template <class T, int N> Dual<T, N> operator+(const Dual<T, N>& x) { return x; }
template <class T, int N> Dual<T, N> operator-(const Dual<T, N>& x) { return {-x.a, -x.d}; }

template <class T, int N> Dual<T, N> operator+(Dual<T, N> x, const Dual<T, N>& y) { return x += y; }
template <class T, int N> Dual<T, N> operator-(Dual<T, N> x, const Dual<T, N>& y) { return x -= y; }
template <class T, int N> Dual<T, N> operator*(Dual<T, N> x, const Dual<T, N>& y) { return x *= y; }
template <class T, int N> Dual<T, N> operator/(Dual<T, N> x, const Dual<T, N>& y) { return x /= y; }

template <class T, int N> Dual<T, N> operator+(Dual<T, N> x, T s) { return x += s; }
template <class T, int N> Dual<T, N> operator-(Dual<T, N> x, T s) { return x -= s; }
template <class T, int N> Dual<T, N> operator*(Dual<T, N> x, T s) { return x *= s; }
template <class T, int N> Dual<T, N> operator/(Dual<T, N> x, T s) { return x /= s; }
template <class T, int N> Dual<T, N> operator+(T s, Dual<T, N> x) { return x += s; }
template <class T, int N> Dual<T, N> operator-(T s, const Dual<T, N>& x) { return {s - x.a, -x.d}; }
template <class T, int N> Dual<T, N> operator*(T s, Dual<T, N> x) { return x *= s; }
template <class T, int N> Dual<T, N> operator/(T s, const Dual<T, N>& x) {
  const T inv = T(1) / x.a;
  return {s * inv, (-s * inv * inv) * x.d};
}

// Comparisons look at the value only (branches in models pick one smooth piece).
template <class T, int N> bool operator<(const Dual<T, N>& x, const Dual<T, N>& y) { return x.a < y.a; }
template <class T, int N> bool operator>(const Dual<T, N>& x, const Dual<T, N>& y) { return x.a > y.a; }
template <class T, int N> bool operator<=(const Dual<T, N>& x, const Dual<T, N>& y) { return x.a <= y.a; }
template <class T, int N> bool operator>=(const Dual<T, N>& x, const Dual<T, N>& y) { return x.a >= y.a; }
template <class T, int N> bool operator==(const Dual<T, N>& x, const Dual<T, N>& y) { return x.a == y.a; }
template <class T, int N> bool operator!=(const Dual<T, N>& x, const Dual<T, N>& y) { return x.a != y.a; }
template <class T, int N> bool operator<(const Dual<T, N>& x, T s) { return x.a < s; }
template <class T, int N> bool operator>(const Dual<T, N>& x, T s) { return x.a > s; }
template <class T, int N> bool operator<=(const Dual<T, N>& x, T s) { return x.a <= s; }
template <class T, int N> bool operator>=(const Dual<T, N>& x, T s) { return x.a >= s; }
template <class T, int N> bool operator<(T s, const Dual<T, N>& x) { return s < x.a; }
template <class T, int N> bool operator>(T s, const Dual<T, N>& x) { return s > x.a; }

// Elementary functions: f(a + dε) = f(a) + f'(a) d ε.
namespace detail {
template <class T, int N>
Dual<T, N> chain(const Dual<T, N>& x, T f, T df) { return {f, df * x.d}; }
}  // namespace detail

template <class T, int N> Dual<T, N> sin(const Dual<T, N>& x) { using std::sin, std::cos; return detail::chain(x, sin(x.a), cos(x.a)); }
template <class T, int N> Dual<T, N> cos(const Dual<T, N>& x) { using std::sin, std::cos; return detail::chain(x, cos(x.a), -sin(x.a)); }
template <class T, int N> Dual<T, N> tan(const Dual<T, N>& x) { using std::tan; const T t = tan(x.a); return detail::chain(x, t, T(1) + t * t); }
template <class T, int N> Dual<T, N> exp(const Dual<T, N>& x) { using std::exp; const T e = exp(x.a); return detail::chain(x, e, e); }
template <class T, int N> Dual<T, N> log(const Dual<T, N>& x) { using std::log; return detail::chain(x, log(x.a), T(1) / x.a); }
template <class T, int N> Dual<T, N> sqrt(const Dual<T, N>& x) { using std::sqrt; const T s = sqrt(x.a); return detail::chain(x, s, T(0.5) / s); }
template <class T, int N> Dual<T, N> tanh(const Dual<T, N>& x) { using std::tanh; const T t = tanh(x.a); return detail::chain(x, t, T(1) - t * t); }
template <class T, int N> Dual<T, N> asin(const Dual<T, N>& x) { using std::asin, std::sqrt; return detail::chain(x, asin(x.a), T(1) / sqrt(T(1) - x.a * x.a)); }
template <class T, int N> Dual<T, N> acos(const Dual<T, N>& x) { using std::acos, std::sqrt; return detail::chain(x, acos(x.a), T(-1) / sqrt(T(1) - x.a * x.a)); }
template <class T, int N> Dual<T, N> atan(const Dual<T, N>& x) { using std::atan; return detail::chain(x, atan(x.a), T(1) / (T(1) + x.a * x.a)); }
template <class T, int N> Dual<T, N> abs(const Dual<T, N>& x) { return x.a < T(0) ? -x : x; }
template <class T, int N> Dual<T, N> pow(const Dual<T, N>& x, T p) { using std::pow; return detail::chain(x, pow(x.a, p), p * pow(x.a, p - T(1))); }
template <class T, int N> Dual<T, N> atan2(const Dual<T, N>& y, const Dual<T, N>& x) {
  using std::atan2;
  const T r2 = x.a * x.a + y.a * y.a;
  return {atan2(y.a, x.a), (x.a * y.d - y.a * x.d) / r2};
}
template <class T, int N> bool isfinite(const Dual<T, N>& x) { using std::isfinite; return isfinite(x.a) && x.d.allFinite(); }
template <class T, int N> bool isnan(const Dual<T, N>& x) { using std::isnan; return isnan(x.a) || x.d.hasNaN(); }
template <class T, int N> Dual<T, N> max(const Dual<T, N>& x, const Dual<T, N>& y) { return x.a < y.a ? y : x; }
template <class T, int N> Dual<T, N> min(const Dual<T, N>& x, const Dual<T, N>& y) { return y.a < x.a ? y : x; }

}  // namespace cotrack

namespace Eigen {

/// Lets Eigen treat Dual as a real scalar (matrix products, norms, solves).
template <class T, int N>
struct NumTraits<cotrack::Dual<T, N>> : NumTraits<T> {
  using Real = cotrack::Dual<T, N>;
  using NonInteger = cotrack::Dual<T, N>;
  using Nested = cotrack::Dual<T, N>;
  using Literal = cotrack::Dual<T, N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = (N + 1) * NumTraits<T>::ReadCost,
    AddCost = (N + 1) * NumTraits<T>::AddCost,
    MulCost = (2 * N + 1) * NumTraits<T>::MulCost
  };
  static Real epsilon() { return Real(NumTraits<T>::epsilon()); }
  static Real dummy_precision() { return Real(NumTraits<T>::dummy_precision()); }
  static Real highest() { return Real(NumTraits<T>::highest()); }
  static Real lowest() { return Real(NumTraits<T>::lowest()); }
  static int digits10() { return NumTraits<T>::digits10(); }
};

/// Mixed Dual/plain-number products such as Dual matrix times double matrix.
template <class T, int N, class Op>
struct ScalarBinaryOpTraits<cotrack::Dual<T, N>, T, Op> {
  using ReturnType = cotrack::Dual<T, N>;
};
template <class T, int N, class Op>
struct ScalarBinaryOpTraits<T, cotrack::Dual<T, N>, Op> {
  using ReturnType = cotrack::Dual<T, N>;
};

}  // namespace Eigen
