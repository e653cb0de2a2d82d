#pragma once
// What a solve of the dense QP solver (ActiveSetQp) reports: its status and
// the KKT residuals of its result.

namespace cotrack {

/// Outcome of a solve.
enum class QpStatus {
  Solved,            ///< KKT conditions hold within the tolerances (checked: QpInfo::relative_residual).
  MaxIterations,     ///< Iteration cap reached; solution() is the last dual iterate.
  Infeasible,        ///< The constraints admit no x (incl. lb > ub, lb = +∞, ub = -∞); solution() is the last iterate.
  NumericalFailure,  ///< H indefinite even after regularisation, NaN from the data, an uncertified
                     ///< infeasibility, or a result that failed the final KKT check.
  InvalidInput,      ///< Wrong sizes, NaN/inf in H, g or A, NaN bounds, or no matrices to reuse.
};

/// Human-readable name of a status.
inline const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::Solved: return "Solved";
    case QpStatus::MaxIterations: return "MaxIterations";
    case QpStatus::Infeasible: return "Infeasible";
    case QpStatus::NumericalFailure: return "NumericalFailure";
    case QpStatus::InvalidInput: return "InvalidInput";
  }
  return "Unknown";
}

/// What a solve did and how well the result satisfies the KKT conditions
/// (residuals in original units, with the original H, computed after the solve).
struct QpInfo {
  QpStatus status = QpStatus::InvalidInput;
  int iterations = 0;                     ///< active-set changes (adds + removes)
  double objective = 0.0;                 ///< ½ xᵀ H x + gᵀ x
  double stationarity_residual = 0.0;     ///< ‖H x + g + z_b + Aᵀ z_A‖∞
  double primal_residual = 0.0;           ///< largest bound or row violation (constraint units)
  double dual_residual = 0.0;             ///< largest wrong-signed multiplier
  double complementarity_residual = 0.0;  ///< largest |z_k| · distance of c_kᵀx to its active bound
  /// The worst of the four, each relative to the scale of its terms (docs/qp.md;
  /// where below QpSettings::acceptance_tolerance, possibly an upper bound);
  /// Solved only if at most acceptance_tolerance.
  double relative_residual = 0.0;
  int active_bounds = 0;                  ///< simple bounds in the final working set
  int active_rows = 0;                    ///< general rows in the final working set
};

}  // namespace cotrack
