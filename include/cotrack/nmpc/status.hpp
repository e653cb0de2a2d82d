#pragma once
// What a control step reports: its status and where the returned input came from.

namespace cotrack {

/// Outcome of a control step. Every status still comes with a usable,
/// bounds-respecting input (see TrackingNmpc::feedback for the fallback).
enum class NmpcStatus {
  Ok,                  ///< QP solved; the input is the new plan's first
  QpIterationLimit,    ///< QP hit its iteration cap; its best iterate, clipped to the bounds, was applied
  /// QP reported solved, but its plan misses a rotor-force row by more than
  /// NmpcSettings::plan_force_tolerance (a badly scaled QP's rounding); the plan
  /// was applied, its first input clipped to the bounds like every command.
  QpInaccurate,
  QpFailed,            ///< QP infeasible or numerically failed: fallback input used
  InvalidState,        ///< non-finite agent state or a quaternion far from unit norm: fallback used, nothing changed
  InvalidCovariance,   ///< P0 non-finite, asymmetric or not positive definite: fallback used, nothing changed
  InvalidTarget,       ///< target prediction non-finite: fallback used, nothing changed
  NumericalFailure     ///< non-finite numbers in the linearisation or the step: fallback used, plan reset
};

/// Name of an NmpcStatus for logs.
inline const char* to_string(NmpcStatus s) {
  switch (s) {
    case NmpcStatus::Ok: return "ok";
    case NmpcStatus::QpIterationLimit: return "qp_iteration_limit";
    case NmpcStatus::QpInaccurate: return "qp_inaccurate";
    case NmpcStatus::QpFailed: return "qp_failed";
    case NmpcStatus::InvalidState: return "invalid_state";
    case NmpcStatus::InvalidCovariance: return "invalid_covariance";
    case NmpcStatus::InvalidTarget: return "invalid_target";
    case NmpcStatus::NumericalFailure: return "numerical_failure";
  }
  return "unknown";
}

/// Where the returned input came from.
enum class InputSource {
  Plan,          ///< the first input of the plan just computed
  ShiftedPlan,   ///< the previous plan, shifted by one control period (fallback)
  Hover          ///< hold the hover forces (fallback when no plan exists)
};

/// Name of an InputSource for logs.
inline const char* to_string(InputSource s) {
  switch (s) {
    case InputSource::Plan: return "plan";
    case InputSource::ShiftedPlan: return "shifted_plan";
    case InputSource::Hover: return "hover";
  }
  return "unknown";
}

}  // namespace cotrack
