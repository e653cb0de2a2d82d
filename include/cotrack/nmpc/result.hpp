#pragma once
// What one control step of the tracking NMPC did: status, input source, the QP's
// outcome, relaxations, cost and timings.

#include "cotrack/nmpc/status.hpp"
#include "cotrack/solve/active_set_qp.hpp"

namespace cotrack {

/// The cost of the current plan split by term (see ocp/costs.hpp).
struct NmpcCost {
  double reference = 0, input = 0, perception = 0, avoidance = 0;
  double lost_target_pull = 0;  ///< NmpcSettings::lost_target_pull
  double total() const { return reference + input + perception + avoidance + lost_target_pull; }
};

/// What one control step did.
struct NmpcResult {
  NmpcStatus status = NmpcStatus::Ok;
  InputSource source = InputSource::Hover;
  QpStatus qp_status = QpStatus::Solved;
  int qp_iterations = 0;           ///< summed over SQP iterations
  int sqp_iterations = 0;
  /// True when some rotor-force bound was out of reach within the horizon (the
  /// state started outside the bounds further than the rate limits can undo);
  /// those rows were relaxed to the reachable band so the QP stays feasible.
  bool bounds_relaxed = false;
  /// True when some hard distance row asked for more separation than the rate
  /// bounds can give; it was relaxed to the most they can give (e.g. agents that
  /// start too close: the plan then separates them as fast as it can).
  bool distance_relaxed = false;
  /// True when the QP with the distance rows was infeasible even so; it was
  /// solved again without them (and without the field-of-view rows: the last
  /// resort drops every soft row). The slack (distance_violation) makes the rows
  /// feasible whenever the rotor-force rows are, so this is a last resort.
  bool distance_dropped = false;
  /// The largest violation of the linearised distance rows that the QP accepted
  /// (its slack) [m]; 0 when the rows could be met.
  double distance_violation = 0;
  /// The same three for the hard field-of-view rows (NmpcSettings::fov_constraints):
  /// a row asked more than the rate bounds can give and was relaxed; the QP was
  /// infeasible even so and was solved again without the soft rows; the largest
  /// violation of the linearised rows the QP accepted, in units of cos α (0 when
  /// the predicted target could be kept within the cone).
  bool fov_relaxed = false;
  bool fov_dropped = false;
  double fov_violation = 0;
  /// True when the step's first plan left the envelope of NmpcSettings::plan_rate_limit
  /// and plan_speed_limit (a diverging iteration) and the step was solved again
  /// from a fresh plan; the other fields describe that second solve (qp_iterations
  /// and qp_us count both).
  bool plan_reset = false;
  NmpcCost cost{};                 ///< at the last linearisation point
  double step_norm = 0;            ///< ‖Δu‖ of the last QP step
  double prepare_us = 0;           ///< time in preparation (shift, linearise, condense) [µs]
  double feedback_us = 0;          ///< time in feedback (QP and step) [µs]
  double linearize_us = 0;         ///< part of prepare_us: integration, sensitivities, costs
  double condense_us = 0;          ///< part of prepare_us: condensing and the QP factorisation
  double qp_us = 0;                ///< part of feedback_us: the QP solve
};

}  // namespace cotrack
