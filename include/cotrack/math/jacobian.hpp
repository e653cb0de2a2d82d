#pragma once
// Jacobians of scalar-templated vector functions by forward-mode AD.

#include "cotrack/math/dual.hpp"

namespace cotrack {

/// Jacobian ∂f/∂x at x of a function f(Vec<S, NIn>) -> Vec<S, NOut> that is
/// templated on its scalar S (a generic lambda works). One evaluation on
/// Dual<double, NIn>; if `value` is given it receives f(x).
template <int NOut, int NIn, class F>
Mat<double, NOut, NIn> ad_jacobian(F&& f, const Vec<double, NIn>& x,
                                  Vec<double, NOut>* value = nullptr) {
  using D = Dual<double, NIn>;
  Vec<D, NIn> xd;
  for (int i = 0; i < NIn; ++i) xd(i) = D::variable(x(i), i);
  const Vec<D, NOut> y = f(xd);
  Mat<double, NOut, NIn> J;
  for (int r = 0; r < NOut; ++r) {
    J.row(r) = y(r).d.transpose();
    if (value) (*value)(r) = y(r).a;
  }
  return J;
}

/// Central finite-difference Jacobian of f (plain double), step h per
/// coordinate; the reference that AD and analytic derivatives are checked against.
template <int NOut, int NIn, class F>
Mat<double, NOut, NIn> numeric_jacobian(F&& f, const Vec<double, NIn>& x, double h = 1e-6) {
  Mat<double, NOut, NIn> J;
  for (int i = 0; i < NIn; ++i) {
    Vec<double, NIn> xp = x, xm = x;
    xp(i) += h;
    xm(i) -= h;
    J.col(i) = (f(xp) - f(xm)) / (2 * h);
  }
  return J;
}

}  // namespace cotrack
