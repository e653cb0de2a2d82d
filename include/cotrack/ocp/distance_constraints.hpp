#pragma once
// Hard minimum-distance constraints (thesis section 4.3.2, eq. 4.34): at every
// node k = 1..N of the horizon
//   ‖p_a,k - p_b,k‖ ≥ d_min                 for every pair of agents a < b,
//   ‖p_a,k - c_o‖   ≥ r_o + margin          for every agent and sphere obstacle o.
// The NMPC linearises each at the current plan, d + nᵀ(Δp_a - Δp_b) ≥ d_min with
// n the unit vector from b to a, and condenses it into a QP row on Δu. Node 0 is
// the measured state and cannot be changed, so it carries no row. Both
// right-hand sides are raised by DistanceConstraintSettings::back_off and
// closing_back_off.

#include <cmath>

#include "cotrack/math/types.hpp"

namespace cotrack {

/// Settings of the hard distance constraints; off by default.
struct DistanceConstraintSettings {
  bool enabled = false;
  double agent_distance = 0.8;   ///< d_min between two agents' centres [m]
  double obstacle_margin = 0.3;  ///< added to an obstacle's radius [m]
  /// Constraint tightening [m]: the rows ask for agent_distance + back_off and
  /// radius + obstacle_margin + back_off. The rows hold for the NMPC's model at
  /// its nodes; a plant that differs from the model (mass, wind, rotor lag) and
  /// the flight between nodes can come closer than planned, and the back-off is
  /// what is kept in hand for that. 0 plans for the distances themselves.
  double back_off = 0.0;
  /// Speed-dependent tightening [s²/m]: the rows ask, on top of back_off, for
  /// closing_back_off · v², with v the speed at which the two (agents, or agent
  /// and obstacle) close at the measured state (0 when they move apart). A
  /// braking manoeuvre that the model can fly falls short on a plant with a
  /// fraction ε less deceleration a by about ε v² / (2a): 0.02 for ε = 0.2,
  /// a = 5 m/s². 0: no speed-dependent tightening.
  double closing_back_off = 0.0;
  /// Exact-penalty weight on the largest violation s ≥ 0 of the linearised rows
  /// (the QP minimises violation_weight·s + ½·violation_weight·s² with every row
  /// softened by s). Above the rows' multipliers, s = 0 whenever the rows can be
  /// met; otherwise the QP separates the agents as fast as the bounds allow.
  double violation_weight = 1e4;
  /// Agents found closer than required (to each other or to an obstacle) are
  /// asked to open the gap gradually, not at once: from rest with
  /// recovery_acceleration [m/s²] up to recovery_speed [m/s], capped at the
  /// required distance.
  double recovery_speed = 1.0;
  double recovery_acceleration = 2.0;

  /// nullptr when valid, else what is wrong.
  const char* validate() const {
    if (!(violation_weight > 0) || !std::isfinite(violation_weight))
      return "distance constraint violation_weight must be > 0";
    if (!(recovery_speed > 0) || !std::isfinite(recovery_speed))
      return "distance constraint recovery_speed must be > 0";
    if (!(recovery_acceleration > 0) || !std::isfinite(recovery_acceleration))
      return "distance constraint recovery_acceleration must be > 0";
    if (!(agent_distance >= 0) || !std::isfinite(agent_distance)) return "distance constraint agent_distance must be >= 0";
    if (!(obstacle_margin >= 0) || !std::isfinite(obstacle_margin))
      return "distance constraint obstacle_margin must be >= 0";
    if (!(back_off >= 0) || !std::isfinite(back_off)) return "distance constraint back_off must be >= 0";
    if (!(closing_back_off >= 0) || !std::isfinite(closing_back_off))
      return "distance constraint closing_back_off must be >= 0";
    return nullptr;
  }

  /// The tightening for two that close at closing_speed [m/s] (≤ 0: moving apart) [m].
  double tightening(double closing_speed = 0) const {
    const double v = closing_speed > 0 ? closing_speed : 0.0;
    return back_off + closing_back_off * v * v;
  }
  /// The agent-agent distance the rows ask for two agents closing at closing_speed [m].
  double planned_agent_distance(double closing_speed = 0) const { return agent_distance + tightening(closing_speed); }
  /// What the rows ask on top of an obstacle's radius for an agent closing at closing_speed [m].
  double planned_obstacle_margin(double closing_speed = 0) const { return obstacle_margin + tightening(closing_speed); }
};

/// ‖a - b‖ and its gradient with respect to a, n = (a - b)/‖a - b‖. Where a = b the
/// distance is not differentiable; any unit vector is then a valid linearisation
/// (the constraint asks to move apart along it) and e_x is used.
struct DistanceLinearization {
  double distance = 0;
  Vec3<double> normal = Vec3<double>::UnitX();
};

/// The linearisation of ‖a - b‖ at (a, b).
inline DistanceLinearization linearize_distance(const Vec3<double>& a, const Vec3<double>& b) {
  DistanceLinearization out;
  const Vec3<double> diff = a - b;
  out.distance = diff.norm();
  if (out.distance > 1e-9) out.normal = diff / out.distance;
  return out;
}

}  // namespace cotrack
