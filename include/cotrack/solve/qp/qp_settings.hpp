#pragma once
// Settings of the dense QP solver (ActiveSetQp), validated once at construction.

#include <cmath>

namespace cotrack {

/// Bounds with |b| ≥ kQpInfinity (or ±inf) are absent.
inline constexpr double kQpInfinity = 1e20;

/// Settings of ActiveSetQp, validated once by its constructor.
struct QpSettings {
  /// Most active-set changes (additions plus removals of a constraint) in one
  /// solve; when reached, the solve returns MaxIterations with its last iterate.
  /// The warm-start rebuild of a given working set is not counted. Default 10000.
  int max_iterations = 10000;
  /// A constraint is violated when it exceeds its bound by more than
  /// primal_tolerance x (its row's largest |coefficient|; 1 for a simple bound),
  /// i.e. by more than primal_tolerance in the units of x. Default 1e-9.
  double primal_tolerance = 1e-9;
  /// A working-set inequality leaves when its (scaled) multiplier λ_k ‖L⁻¹c_k‖
  /// would drop below -dual_tolerance. Default 1e-12.
  double dual_tolerance = 1e-12;
  /// When H is singular or nearly so (a squared Cholesky pivot below
  /// proximal_pivot_ratio · max(1, H_ii) of its own column), the solver factors
  /// H + ε I with ε = hessian_regularization · max(1, max_i H_ii) instead and
  /// removes the bias by proximal-point iterations: it re-solves (warm, same
  /// factorisation) with the linear term g - ε x_k until every entry of the
  /// original QP's stationarity residual, ε |x_{k+1,i} - x_{k,i}|, is at most
  /// proximal_tolerance · max(1, |g_i|, |(H x)_i|), so the result solves the QP
  /// with H itself. 0 disables this: a
  /// singular H then gives NumericalFailure and a nearly singular one is
  /// factored as it is. Default 1e-7: a larger ε conditions the factorisation
  /// better but needs more proximal iterations (on the generated problems of
  /// tests/qp_hard_classes_test.cpp, 1e-6 solved 114 of 180 feasible ones and
  /// hit the proximal cap on 21, 1e-7 120 and 12); the rounding noise of the
  /// subproblems' far-away unconstrained minimiser (‖g‖/ε) is allowed for in
  /// the pricing thresholds.
  double hessian_regularization = 1e-7;
  /// Squared Cholesky pivot, relative to max(1, H_ii) of its column, below
  /// which H counts as nearly singular (see hessian_regularization). Per
  /// column, so that one large weight on a variable of its own (the NMPC's
  /// distance slack, 1e4) does not count the others as singular. The condensed
  /// NMPC QPs have 2.9e-6 and more; an LP with a tiny diagonal regularisation
  /// has its size. Default 1e-8.
  double proximal_pivot_ratio = 1e-8;
  /// Relative stationarity residual at which the proximal-point iterations
  /// stop (see hessian_regularization). Default 1e-9.
  double proximal_tolerance = 1e-9;
  /// Most proximal-point re-solves for a (nearly) singular H; if they do not
  /// settle, the status is MaxIterations with the last iterate. Default 500.
  int max_proximal_iterations = 500;
  /// The final check of a solve: its result is Solved only if every KKT
  /// residual, relative to the scale of its terms (QpInfo::relative_residual),
  /// is at most this; else the status is NumericalFailure. A safeguard, far
  /// above what the iteration's own tolerances leave: it catches results that
  /// rounding has spoilt (data spanning hundreds of decades). Default 1e-6.
  double acceptance_tolerance = 1e-6;
  /// Relative Cholesky pivot size below which H counts as singular. Default 1e-13.
  double pivot_tolerance = 1e-13;
  /// A new constraint whose unit normal (in the transformed space) has squared
  /// distance below this from the span of the working set counts as linearly
  /// dependent on it. Default 1e-12.
  double singular_tolerance = 1e-12;

  /// nullptr if every field is valid, else a message naming the bad field.
  const char* validate() const {
    if (max_iterations < 0) return "QpSettings: max_iterations must be >= 0";
    if (max_proximal_iterations < 0) return "QpSettings: max_proximal_iterations must be >= 0";
    if (!(primal_tolerance > 0.0) || !std::isfinite(primal_tolerance))
      return "QpSettings: primal_tolerance must be positive and finite";
    if (!(dual_tolerance > 0.0) || !std::isfinite(dual_tolerance))
      return "QpSettings: dual_tolerance must be positive and finite";
    if (!(hessian_regularization >= 0.0) || !std::isfinite(hessian_regularization))
      return "QpSettings: hessian_regularization must be >= 0 and finite";
    if (!(proximal_pivot_ratio >= 0.0) || !(proximal_pivot_ratio < 1.0))
      return "QpSettings: proximal_pivot_ratio must lie in [0, 1)";
    if (!(proximal_tolerance > 0.0) || !std::isfinite(proximal_tolerance))
      return "QpSettings: proximal_tolerance must be positive and finite";
    if (!(acceptance_tolerance > 0.0) || !std::isfinite(acceptance_tolerance))
      return "QpSettings: acceptance_tolerance must be positive and finite";
    if (!(pivot_tolerance > 0.0) || !(pivot_tolerance < 1.0))
      return "QpSettings: pivot_tolerance must lie in (0, 1)";
    if (!(singular_tolerance > 0.0) || !(singular_tolerance < 1.0))
      return "QpSettings: singular_tolerance must lie in (0, 1)";
    return nullptr;
  }
};

}  // namespace cotrack
