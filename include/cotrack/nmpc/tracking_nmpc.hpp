#pragma once
// TrackingNmpc: the cooperative tracking NMPC (thesis sections 4.3-4.5, 5.2),
// the library's public face. It orchestrates three parts:
//   ocp/tracking/tracking_problem.hpp  the problem: plan, costs, rows, condensing
//   solve/rti_driver.hpp               the real-time iteration and its QP
//   nmpc/safety.hpp                    validation, clipping, the fallback input
// and decides when each acts: bad input is refused before any work, a failed
// iteration is answered by the fallback, and every call reports a status with
// a usable, bounds-respecting input. Nothing allocates and nothing throws after
// construction.

#include <array>
#include <chrono>
#include <stdexcept>
#include <string>

#include "cotrack/nmpc/result.hpp"
#include "cotrack/nmpc/safety.hpp"
#include "cotrack/nmpc/settings.hpp"
#include "cotrack/nmpc/status.hpp"
#include "cotrack/ocp/tracking/tracking_problem.hpp"
#include "cotrack/solve/rti_driver.hpp"

namespace cotrack {

/// Cooperative tracking NMPC for a team (TeamT = Team<...>) observing a target
/// with motion model Target over N shooting intervals.
template <class TeamT, TargetMotionModel Target, int N = 20>
class TrackingNmpc {
 public:
  static_assert(N >= 2, "TrackingNmpc needs at least 2 shooting intervals");
  using Problem = tracking::TrackingProblem<TeamT, Target, N>;
  using Covariance = typename Problem::Covariance;
  using TeamType = TeamT;
  using TargetType = Target;
  static constexpr int K = TeamT::size;
  static constexpr int nx = TeamT::nx;      ///< stacked team state
  static constexpr int nu = TeamT::nu;      ///< stacked team input
  static constexpr int dim = Target::dim;
  static constexpr int np = Covariance::n;  ///< packed covariance entries
  static constexpr int num_variables = N * nu;  ///< Δu; the QP adds a slack each for distance and FOV rows
  static constexpr int num_force_rows = N * nu;
  static constexpr int horizon_nodes = N;
  template <int I>
  using Agent = typename TeamT::template Agent<I>;

  using State = Vec<double, nx>;
  using Input = Vec<double, nu>;
  using CovarianceMatrix = Mat<double, dim, dim>;
  using TargetPrediction = Mat<double, 3, N + 1>;

  /// Allocates all storage; throws std::invalid_argument for invalid settings.
  TrackingNmpc(TeamT team, Target target, const NmpcSettings& settings = {});

  // ---------------------------------------------------------------- set-up

  /// Reference weights of agent `agent` (table 6.1 by default). False if invalid.
  bool set_weights(int agent, const ReferenceWeights& w) {
    if (agent < 0 || agent >= K || !w.valid()) return false;
    problem_.with_agent(agent, [&](auto& a) {
      a.sqrt_weights = w.stacked().cwiseSqrt();
      a.sqrt_input_weight = std::sqrt(w.input);
    });
    return true;
  }

  /// The same reference at every node for agent `agent`. False if non-finite.
  bool set_reference(int agent, const AgentReference& ref) {
    if (agent < 0 || agent >= K || !finite(ref)) return false;
    problem_.with_agent(agent, [&](auto& a) {
      for (auto& r : a.reference) r = ref;
    });
    return true;
  }

  /// Reference of agent `agent` at node k (0..N).
  bool set_reference(int agent, int k, const AgentReference& ref) {
    if (agent < 0 || agent >= K || k < 0 || k > N || !finite(ref)) return false;
    problem_.with_agent(agent, [&](auto& a) { a.reference[k] = ref; });
    return true;
  }

  /// Reference of agent `agent` at node k.
  AgentReference reference(int agent, int k) const {
    AgentReference out;
    problem_.with_agent(agent, [&](const auto& a) { out = a.reference[k]; });
    return out;
  }

  /// Perception objective and weight, changeable between steps.
  void set_perception(PerceptionObjective objective, double weight) {
    problem_.set_perception(objective, weight);
    rti_.invalidate();
  }

  /// Static spherical obstacles (at most settings.max_obstacles). False, and
  /// the obstacles unchanged, if too many or if a centre is not finite or a
  /// radius not finite and non-negative.
  bool set_obstacles(const SphereObstacle* obstacles, int count) {
    if (!problem_.set_obstacles(obstacles, count)) return false;
    rti_.invalidate();  // the avoidance and distance rows depend on them
    return true;
  }

  /// Constant accelerations that agent `agent`'s model adds to its own
  /// (MultirotorParams::acceleration_offset, angular_acceleration_offset):
  /// `linear` in the world frame [m/s²], `angular` in the body frame [rad/s²].
  /// Offset-free MPC sets them every step from a DisturbanceObserver, so that
  /// the plan allows for wind and model errors instead of settling off its
  /// reference. False, and nothing changed, if not finite or if the agent's
  /// model has no such parameters.
  bool set_disturbance(int agent, const Vec3<double>& linear,
                       const Vec3<double>& angular = Vec3<double>::Zero()) noexcept {
    if (agent < 0 || agent >= K || !linear.allFinite() || !angular.allFinite()) return false;
    bool set = false;
    problem_.with_agent_model(agent, [&](auto& model) {
      if constexpr (requires { model.params.acceleration_offset, model.params.angular_acceleration_offset; }) {
        model.params.acceleration_offset = linear;
        model.params.angular_acceleration_offset = angular;
        set = true;
      }
    });
    if (set) rti_.invalidate();  // the linearisation depends on the model
    return set;
  }

  /// Target positions predicted at the N+1 nodes (world frame [m]), e.g. from
  /// IntermittentKF::extrapolate. Rejected (InvalidTarget) if not finite; the
  /// stored prediction is then stale, and every step falls back (InvalidTarget,
  /// following the shifted plan) until a valid prediction is set.
  NmpcStatus set_target_prediction(const TargetPrediction& positions) noexcept {
    if (!positions.allFinite()) {
      target_valid_ = false;
      return NmpcStatus::InvalidTarget;
    }
    problem_.set_target(positions);
    target_valid_ = true;
    rti_.invalidate();
    return NmpcStatus::Ok;
  }

  /// A target standing still at `position` (world frame [m]) at every node.
  NmpcStatus set_static_target(const Vec3<double>& position) noexcept {
    return set_target_prediction(position.replicate<1, N + 1>());
  }

  /// Forget the plan: the next feedback starts from a forward simulation.
  void reset() noexcept { rti_.reset(); }

  // ------------------------------------------------------------- control step

  /// Preparation phase: shifts the previous plan by one control period, then
  /// linearises and condenses around it. Does nothing before the first feedback.
  NmpcStatus prepare() noexcept;

  /// Feedback phase with the measured team state x0 and the filter's covariance
  /// P0: solves the QP and applies the step. On invalid input or a failed QP the
  /// input falls back to the shifted previous plan's first input, or to holding
  /// the hover forces when there is no plan; rates and force commands are always
  /// clipped to their bounds. Invalid input changes nothing but the plan's
  /// clock: it moves on by one period per call, so a run of rejected calls
  /// follows the stored plan.
  NmpcResult feedback(const State& x0_in, const CovarianceMatrix& P0) noexcept;

  /// prepare() then feedback(x0, P0); invalid input is answered before the
  /// linearisation (the fallback of feedback).
  NmpcResult step(const State& x0, const CovarianceMatrix& P0) noexcept;

  // ------------------------------------------------------------------ outputs

  /// u_0 = γ̇ for every agent (stacked like TeamT) [N/s], within the rate bounds.
  const Input& rate_command() const { return command_.rate(); }
  /// Rotor forces to apply over the next control period: γ_0 + τ u_0 clipped to
  /// [γ_min, γ_max] [N].
  const Input& force_command() const { return command_.force(); }
  /// Planned team states at the nodes (the last solution).
  const std::array<State, N + 1>& planned_states() const { return problem_.planned_states(); }
  /// Planned inputs u_k, k = 0..N-1.
  const std::array<Input, N>& planned_inputs() const { return problem_.planned_inputs(); }
  /// Planned embedded covariance at node k.
  CovarianceMatrix planned_covariance(int k) const { return Covariance::unpack(problem_.planned_covariance(k)); }
  /// Shooting interval h = T/N [s].
  double interval() const { return problem_.interval(); }
  /// The team (agents' parameters and cameras).
  const TeamT& team() const { return problem_.team(); }
  /// Settings in force.
  const NmpcSettings& settings() const { return problem_.settings(); }

  /// The last condensed QP (for dumping with write_qp_file and replaying). The
  /// variables are Δu (node-major, then agents), then, with distance constraints
  /// on, the slack s of the distance rows, then, with field-of-view constraints
  /// on, their slack. Rows of A: N·nu rotor-force rows (node-major), then
  /// N·(K(K-1)/2 + K·max_obstacles) distance rows (node-major: agent pairs, then
  /// each agent's obstacles), each softened by s, then N·(selected agents)·(axes)
  /// field-of-view rows (node-major, optical before level), softened by theirs.
  /// H is built and factorised as its lower triangle only; this returns it whole
  /// (a copy: for inspection, not for the control loop).
  Eigen::MatrixXd qp_hessian() const { return problem_.hessian().template selfadjointView<Eigen::Lower>(); }
  const Eigen::VectorXd& qp_gradient() const { return problem_.gradient(); }
  const Eigen::MatrixXd& qp_constraints() const { return problem_.constraints(); }
  const Eigen::VectorXd& qp_lower_bounds() const { return problem_.lower_bounds(); }
  const Eigen::VectorXd& qp_upper_bounds() const { return problem_.upper_bounds(); }
  const Eigen::VectorXd& qp_row_lower_bounds() const { return problem_.row_lower_bounds(); }
  const Eigen::VectorXd& qp_row_upper_bounds() const { return problem_.row_upper_bounds(); }
  /// The QP solver (multipliers and working set of the last solve).
  const ActiveSetQp<>& qp_solver() const { return rti_.qp(); }

  /// Nonlinear objective of the input sequence `inputs` from (x0, P0), by forward
  /// simulation with the same RK4 map (no multiple-shooting gaps). Diagnostic and
  /// test oracle; not for the control loop.
  NmpcCost evaluate_cost(const State& x0, const CovarianceMatrix& P0, const std::array<Input, N>& inputs) const;

  /// Gradient of evaluate_cost with respect to the inputs at the current plan,
  /// from the last linearisation with zero initial-state change (the condensed
  /// QP's gradient g). Valid after prepare() or feedback().
  Eigen::Ref<const Eigen::VectorXd> condensed_gradient() const { return problem_.gradient().head(num_variables); }
  /// The last QP step Δu (stacked like the QP variables: node-major, then agents).
  const Eigen::VectorXd& last_step() const { return problem_.last_step(); }

 private:
  using Clock = std::chrono::steady_clock;

  static double micros(Clock::time_point t0) {
    return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  }

  static const NmpcSettings& checked(const NmpcSettings& s) {
    if (const char* e = s.validate()) throw std::invalid_argument(std::string("cotrack::TrackingNmpc: ") + e);
    if (s.fov_constraints.enabled && !selects_an_agent(s.fov_constraints))
      throw std::invalid_argument("cotrack::TrackingNmpc: fov constraint agents selects no agent of the team");
    if (!std::isnormal(s.horizon / N))
      throw std::invalid_argument("cotrack::TrackingNmpc: the shooting interval horizon / N is not a normal number");
    return s;
  }

  static bool selects_an_agent(const FovConstraintSettings& fc) {
    for (int i = 0; i < K; ++i)
      if (fc.selects(i)) return true;
    return false;
  }

  static bool finite(const AgentReference& r) {
    return r.position.allFinite() && r.attitude.allFinite() && r.velocity.allFinite() &&
           r.angular_velocity.allFinite() && r.acceleration.allFinite() && r.angular_acceleration.allFinite() &&
           r.attitude.norm() > 0.5;
  }

  NmpcStatus validate(State& x0, const CovarianceMatrix& P0) const {
    return validate_input<TeamT, dim>(target_valid_, x0, P0, problem_.settings().quaternion_tolerance);
  }

  /// Rejected input: the fallback, and the plan advances by one period at the
  /// next preparation as after a solved step, so that a run of rejected calls
  /// follows the stored plan instead of repeating one input.
  NmpcResult reject(const State& x0, NmpcStatus status, NmpcResult result, Clock::time_point t0) {
    rti_.follow_plan();
    return fallback(x0, status, result, t0);
  }

  /// The fallback input (RotorCommand::fall_back) with `status`.
  NmpcResult fallback(const State& x0, NmpcStatus status, NmpcResult result, Clock::time_point t0) {
    result.status = status;
    result.source = command_.fall_back(x0, rti_.initialized(), problem_.planned_inputs()[0]);
    result.feedback_us = micros(t0);
    return result;
  }

  Problem problem_;
  RtiDriver<Problem> rti_;
  RotorCommand<TeamT> command_;
  bool target_valid_ = true;  // false after a rejected prediction, until a valid one
};

// The entry points are defined outside the class, so that they are not inline:
// a translation unit that declares `extern template class TrackingNmpc<...>;`
// then compiles none of the solver and links the instantiation made elsewhere
// (docs/build-cost.md).

template <class TeamT, TargetMotionModel Target, int N>
TrackingNmpc<TeamT, Target, N>::TrackingNmpc(TeamT team, Target target, const NmpcSettings& settings)
    : problem_(std::move(team), target, checked(settings)),
      rti_(problem_.num_qp_variables(), problem_.num_qp_rows(), settings.qp),
      command_(problem_.team(), problem_.control_period()) {}

template <class TeamT, TargetMotionModel Target, int N>
NmpcStatus TrackingNmpc<TeamT, Target, N>::prepare() noexcept {
  return rti_.prepare(problem_) ? NmpcStatus::Ok : NmpcStatus::NumericalFailure;
}

template <class TeamT, TargetMotionModel Target, int N>
NmpcResult TrackingNmpc<TeamT, Target, N>::feedback(const State& x0_in, const CovarianceMatrix& P0) noexcept {
  const auto t0 = Clock::now();
  NmpcResult result;
  result.prepare_us = rti_.last_prepare_us();
  result.linearize_us = rti_.last_linearize_us();
  result.condense_us = rti_.last_condense_us();
  typename Problem::Measurement m{x0_in, Covariance::pack(P0)};
  const NmpcStatus input_status = validate(m.x0, P0);
  if (input_status != NmpcStatus::Ok) return reject(x0_in, input_status, result, t0);

  problem_.clear_relaxations();
  auto report = rti_.feedback(problem_, m, problem_.settings().sqp_iterations);
  // Divergence guard (NmpcSettings::plan_rate_limit): a plan that left the
  // physical envelope is not iterated on; the step starts again from a fresh plan.
  const bool applied = report.status == RtiStatus::Ok || report.status == RtiStatus::QpIterationLimit ||
                       report.status == RtiStatus::QpInaccurate;
  if (applied && !problem_.plan_within(problem_.settings().plan_rate_limit, problem_.settings().plan_speed_limit)) {
    const double first_qp_us = report.qp_us;
    const int first_iterations = report.qp_iterations;
    rti_.reset();
    problem_.clear_relaxations();
    report = rti_.feedback(problem_, m, problem_.settings().sqp_iterations);
    report.qp_us += first_qp_us;
    report.qp_iterations += first_iterations;
    result.plan_reset = true;
  }
  result.qp_status = report.qp_status;
  result.qp_iterations = report.qp_iterations;
  result.sqp_iterations = report.sqp_iterations;
  result.bounds_relaxed = problem_.relaxations().bounds;
  result.distance_relaxed = problem_.relaxations().distance;
  result.distance_dropped = report.soft_rows_dropped && problem_.has_distance_rows();
  result.distance_violation = problem_.relaxations().distance_violation;
  result.fov_relaxed = problem_.relaxations().fov;
  result.fov_dropped = report.soft_rows_dropped && problem_.has_fov_rows();
  result.fov_violation = problem_.relaxations().fov_violation;
  result.cost = report.cost;
  result.step_norm = report.step_norm;
  result.prepare_us = report.prepare_us;
  result.linearize_us = report.linearize_us;
  result.condense_us = report.condense_us;
  result.qp_us = report.qp_us;
  switch (report.status) {
    case RtiStatus::NumericalFailure: return fallback(x0_in, NmpcStatus::NumericalFailure, result, t0);
    case RtiStatus::QpFailed: {
      // The plan that gave this QP is not trusted again: the fallback uses its
      // shifted input once, and the next call starts from a forward simulation.
      const NmpcResult out = fallback(x0_in, NmpcStatus::QpFailed, result, t0);
      rti_.reset();
      return out;
    }
    case RtiStatus::QpIterationLimit: result.status = NmpcStatus::QpIterationLimit; break;
    case RtiStatus::QpInaccurate: result.status = NmpcStatus::QpInaccurate; break;
    case RtiStatus::Ok: result.status = NmpcStatus::Ok; break;
  }
  command_.set(m.x0, problem_.planned_inputs()[0]);
  result.source = InputSource::Plan;
  result.feedback_us = micros(t0);
  return result;
}

template <class TeamT, TargetMotionModel Target, int N>
NmpcResult TrackingNmpc<TeamT, Target, N>::step(const State& x0, const CovarianceMatrix& P0) noexcept {
  // Input first: bad input is not worth a linearisation. The plan still moves
  // on by one period, so that consecutive rejected calls follow it.
  State x = x0;
  const NmpcStatus input_status = validate(x, P0);
  if (input_status != NmpcStatus::Ok) {
    const auto t0 = Clock::now();
    rti_.skip_period(problem_);
    return reject(x0, input_status, NmpcResult{}, t0);
  }
  const NmpcStatus s = prepare();
  NmpcResult r = feedback(x0, P0);
  if (s != NmpcStatus::Ok && r.status == NmpcStatus::Ok) r.status = s;
  return r;
}

template <class TeamT, TargetMotionModel Target, int N>
NmpcCost TrackingNmpc<TeamT, Target, N>::evaluate_cost(const State& x0, const CovarianceMatrix& P0,
                                                    const std::array<Input, N>& inputs) const {
  return problem_.evaluate_cost(x0, Covariance::pack(P0), inputs);
}

}  // namespace cotrack
