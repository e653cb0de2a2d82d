#pragma once
// Settings of the tracking NMPC (TrackingNmpc), validated once at construction.

#include <cmath>

#include "cotrack/ocp/costs.hpp"
#include "cotrack/ocp/distance_constraints.hpp"
#include "cotrack/ocp/fov_constraints.hpp"
#include "cotrack/solve/active_set_qp.hpp"

namespace cotrack {

/// Settings of TrackingNmpc, validated once at construction.
struct NmpcSettings {
  double horizon = 1.0;            ///< T [s]; shooting interval h = T / N
  double control_period = 0.0;     ///< time between step() calls [s]; ≤ 0 means h
  int sqp_iterations = 1;          ///< 1 = real-time iteration; more = SQP iterations per step
  PerceptionObjective perception = PerceptionObjective::TraceP;
  /// Weight of the perception term per node: w Σ_i P_ii (TraceP), w Σ_i R_ii
  /// (TraceR), w det(P)^(1/dim) (DeterminantP). Compare with ReferenceWeights: with
  /// table 6.1's position weight 0.01 [1/m²] and tr P ~ 1e-3 m², w ~ 1e2..1e3 makes
  /// the agents trade metres of reference error for better estimates.
  double perception_weight = 100.0;
  /// tr P₀ [m²], the trace of the position block of the filter's covariance (node
  /// 0), above which TraceP and DeterminantP weigh by w (limit / tr P₀)² instead
  /// of w. Their gradient on the poses grows like P², so a target unseen for a
  /// while would otherwise outweigh every reference term: a quadrotor tilts ever
  /// harder towards the predicted target and falls (docs/target_recovery.md). The
  /// scaling keeps that gradient at its size at tr P₀ = limit. ≤ 0: never scaled.
  double perception_trace_limit = 0.02;
  /// Pull of an agent that has lost the target back over it (LostTargetPull);
  /// off by default.
  LostTargetPull lost_target_pull{};
  double variance_guard = 1e-8;    ///< √x is continued linearly below this [m²]
  double information_floor = 1e-6; ///< εI added to the fused information for TraceR [1/m²]
  AvoidanceSettings avoidance{};
  /// Hard minimum-distance constraints (eq. 4.34) between agents and from the
  /// obstacles, fixed on or off at construction. Off by default.
  DistanceConstraintSettings distance_constraints{};
  /// Hard field-of-view constraints (ocp/fov_constraints.hpp): the predicted
  /// target within a cone about each selected agent's optical axis and its level
  /// axis (FovConstraintSettings::axis), fixed on or off at construction. Off by default.
  FovConstraintSettings fov_constraints{};
  int max_obstacles = 0;           ///< capacity for set_obstacles (fixed at construction)
  /// A measured quaternion with |‖q‖ - 1| above this is rejected; below it is normalised.
  double quaternion_tolerance = 1e-3;
  /// A solved QP whose plan misses a rotor-force row by more than this [N] is
  /// reported as QpInaccurate.
  double plan_force_tolerance = 1e-6;
  /// Divergence guard: a plan that, after its step, has some agent at some node
  /// turning faster than plan_rate_limit [rad/s] or moving faster than
  /// plan_speed_limit [m/s] is dropped, and the step is solved again from a fresh
  /// plan (TrackingProblem::initialize: rotor forces ramped towards hover). Under
  /// model mismatch the real-time iteration can drift into plans that spin and
  /// then overflow (docs/campaign.md). +inf turns the guard off.
  double plan_rate_limit = 60.0;
  double plan_speed_limit = 40.0;
  /// QP settings; the iteration cap bounds the worst-case step time (a capped QP
  /// returns its best iterate, clipped to the bounds, flagged QpIterationLimit).
  QpSettings qp = [] {
    QpSettings s;
    s.max_iterations = 200;
    return s;
  }();

  /// nullptr when valid, else what is wrong.
  const char* validate() const {
    // A subnormal horizon makes h = T/N underflow to 0 (fuzz/findings/nmpc_horizon_underflow).
    if (!(horizon > 0) || !std::isnormal(horizon)) return "horizon must be positive, finite and normal";
    if (!std::isfinite(control_period) || (control_period > 0 && !std::isnormal(control_period)))
      return "control_period must be finite, and normal if positive";
    // A period beyond the horizon would leave no plan to follow between steps.
    if (control_period > horizon) return "control_period must not exceed the horizon";
    if (sqp_iterations < 1) return "sqp_iterations must be at least 1";
    if (!(perception_weight >= 0) || !std::isfinite(perception_weight)) return "perception_weight must be >= 0";
    if (!std::isfinite(perception_trace_limit)) return "perception_trace_limit must be finite";
    if (const char* e = lost_target_pull.validate()) return e;
    if (!(variance_guard > 0) || !std::isfinite(variance_guard)) return "variance_guard must be positive and finite";
    if (!(information_floor > 0) || !std::isfinite(information_floor))
      return "information_floor must be positive and finite";
    const auto non_negative = [](double v) { return v >= 0 && std::isfinite(v); };
    if (!non_negative(avoidance.weight) || !non_negative(avoidance.agent_distance) ||
        !non_negative(avoidance.obstacle_margin))
      return "avoidance settings must be non-negative and finite";
    if (max_obstacles < 0) return "max_obstacles must be >= 0";
    if (const char* e = distance_constraints.validate()) return e;
    if (fov_constraints.enabled)
      if (const char* e = fov_constraints.validate()) return e;
    if (!(quaternion_tolerance > 0) || !std::isfinite(quaternion_tolerance))
      return "quaternion_tolerance must be positive and finite";
    if (!(plan_force_tolerance > 0) || !std::isfinite(plan_force_tolerance))
      return "plan_force_tolerance must be positive and finite";
    if (!(plan_rate_limit > 0) || !(plan_speed_limit > 0))
      return "plan_rate_limit and plan_speed_limit must be positive (+inf: no guard)";
    return qp.validate();
  }
};

}  // namespace cotrack
