// Specification of math/dual.hpp and math/jacobian.hpp: forward-mode derivatives
// of elementary functions and their compositions equal the analytic derivatives
// (1e-12) and central finite differences (1e-6); Dual works as an Eigen scalar.
#include <cotrack/math/dual.hpp>
#include <cotrack/math/jacobian.hpp>
#include <cotrack/math/quaternion.hpp>

#include <cmath>

#include "check.hpp"

using namespace cotrack;
using D1 = Dual<double, 1>;
using D3 = Dual<double, 3>;

template struct cotrack::Dual<double, 1>;
template struct cotrack::Dual<double, 7>;
template struct cotrack::Dual<float, 4>;

namespace {
// f(x) and its hand-derived derivative, for the composition checks.
template <class S>
S composite(const S& x) {
  using std::exp, std::sin, std::sqrt, std::log, std::atan2, std::cos;
  return sin(x * x) * exp(-x) / sqrt(1.0 + x * x) + log(2.0 + cos(x)) + atan2(x, S(2.0));
}
double composite_derivative(double x) {
  const double s = std::sqrt(1 + x * x);
  const double g = std::sin(x * x) * std::exp(-x);
  const double dg = 2 * x * std::cos(x * x) * std::exp(-x) - g;
  const double term1 = dg / s - g * x / (s * s * s);
  const double term2 = -std::sin(x) / (2 + std::cos(x));
  const double term3 = 2.0 / (4 + x * x);
  return term1 + term2 + term3;
}
}  // namespace

int main() {
  // Elementary functions against their closed-form derivatives.
  for (double x : {0.3, 0.7, 1.9}) {
    const D1 v = D1::variable(x, 0);
    CHECK_NEAR(sin(v).d(0), std::cos(x), 1e-15);
    CHECK_NEAR(cos(v).d(0), -std::sin(x), 1e-15);
    CHECK_NEAR(tan(v).d(0), 1 / (std::cos(x) * std::cos(x)), 1e-12);
    CHECK_NEAR(exp(v).d(0), std::exp(x), 1e-14);
    CHECK_NEAR(log(v).d(0), 1 / x, 1e-14);
    CHECK_NEAR(sqrt(v).d(0), 0.5 / std::sqrt(x), 1e-14);
    CHECK_NEAR(atan(v).d(0), 1 / (1 + x * x), 1e-15);
    CHECK_NEAR(tanh(v).d(0), 1 - std::tanh(x) * std::tanh(x), 1e-15);
    CHECK_NEAR(pow(v, 2.5).d(0), 2.5 * std::pow(x, 1.5), 1e-13);
    CHECK_NEAR((1.0 / v).d(0), -1 / (x * x), 1e-13);
    CHECK_NEAR((v / (v + 1.0)).d(0), 1 / ((x + 1) * (x + 1)), 1e-14);
    if (x < 1) {
      CHECK_NEAR(asin(v).d(0), 1 / std::sqrt(1 - x * x), 1e-13);
      CHECK_NEAR(acos(v).d(0), -1 / std::sqrt(1 - x * x), 1e-13);
    }
    // Composition: analytic and central differences.
    const double ad = composite(v).d(0);
    CHECK_NEAR(composite(v).a, composite(x), 1e-15);
    CHECK_NEAR(ad, composite_derivative(x), 1e-12);
    const double h = 1e-6;
    CHECK_NEAR(ad, (composite(x + h) - composite(x - h)) / (2 * h), 1e-6);
  }

  // Several directions at once: gradient of a norm and of a division.
  const Vec3<double> x(0.5, -1.2, 2.0);
  Vec3<D3> xd;
  for (int i = 0; i < 3; ++i) xd(i) = D3::variable(x(i), i);
  const D3 n = xd.norm();  // Eigen's norm through Dual's sqrt
  CHECK_MATRIX_NEAR(n.d, x / x.norm(), 1e-15);
  const D3 r = xd(0) / xd(1);
  const Vec3<double> dr(1 / x(1), -x(0) / (x(1) * x(1)), 0);
  CHECK_MATRIX_NEAR(r.d, dr, 1e-15);

  // Jacobian helper on a quaternion composition: rotate v by exp(φ) ⊗ exp(φ/2).
  const Vec3<double> v(0.3, 0.1, -0.8);
  auto f = [&](const auto& phi) {
    using S = typename std::decay_t<decltype(phi)>::Scalar;
    const Vec3<S> half = phi * S(0.5);
    const Vec4<S> q = quat_multiply<S>(quat_exp<S>(phi), quat_exp<S>(half));
    return quat_rotate<S>(q, v.cast<S>());
  };
  Vec3<double> value;
  const Mat3<double> J = ad_jacobian<3, 3>(f, x, &value);
  CHECK_MATRIX_NEAR(value, f(x), 1e-15);
  const Mat3<double> J_fd = numeric_jacobian<3, 3>(f, x);
  CHECK_MATRIX_NEAR(J, J_fd, 1e-6);
  // Analytic: exp(φ) ⊗ exp(φ/2) = exp(1.5 φ), so f(φ) = R(1.5 φ) v. Along the
  // direction φ itself the rotations share an axis, so d/dt f((1 + t) φ) at
  // t = 0 is (1.5 φ) × f(φ).
  const Vec3<double> along = J * x;
  CHECK_MATRIX_NEAR(along, cross<double>(1.5 * x, f(x)), 1e-12);

  // Dual in Eigen matrix products with plain double matrices.
  Mat3<double> M;
  M << 1, 2, 3, 4, 5, 6, 7, 8, 10;
  const Vec3<D3> y = M.cast<D3>() * xd;
  for (int i = 0; i < 3; ++i) {
    const Vec3<double> row = M.row(i).transpose();
    CHECK_MATRIX_NEAR(y(i).d, row, 0.0);
  }

  return cotrack_test::report("dual");
}
