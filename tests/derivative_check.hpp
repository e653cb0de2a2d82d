#pragma once
// Reusable derivative property check (STYLE.md item 11): a claimed Jacobian of a
// map at a point must match central finite differences of that map.

#include "check.hpp"

#include <cmath>

namespace cotrack_test {

/// Relative-to-scale agreement of `jacobian` with central differences of f at x.
/// Returns the worst entry error divided by max(1, |entry|); CHECK it yourself
/// against a tolerance suited to the map (≈1e-6 for smooth double maps).
template <class F, class X, class J>
double max_fd_error(F&& f, const X& x, const J& jacobian, double h = 1e-6) {
  double worst = 0;
  for (int i = 0; i < x.size(); ++i) {
    X xp = x, xm = x;
    xp(i) += h;
    xm(i) -= h;
    const auto column = ((f(xp) - f(xm)) / (2 * h)).eval();
    for (int r = 0; r < column.size(); ++r) {
      const double err = std::abs(column(r) - jacobian(r, i)) / std::max(1.0, std::abs(jacobian(r, i)));
      if (!(err <= worst)) worst = std::isnan(err) ? INFINITY : std::max(worst, err);
    }
  }
  return worst;
}

}  // namespace cotrack_test
