#pragma once
// TrackingNmpc: the cooperative tracking NMPC (thesis sections 4.3-4.5, 5.2)
// solved by a Gauss-Newton SQP real-time iteration (Diehl's RTI):
//
//   prepare()      shift the last solution by one control period, linearise every
//                  shooting interval (RK4 + exact sensitivities, agents and
//                  covariance together) and condense to a dense QP in Δu;
//   feedback(x0)   embed the measured state, solve the QP warm-started from the
//                  previous active set, apply the full step, return u_0;
//   step(x0)       both.
//
// NMPC state per node: every agent's state and the packed embedded Kalman-Bucy
// covariance p (DESIGN.md decision 3). The target's predicted positions at the
// nodes are a parameter (the intermittent filter's extrapolation); P at node 0 is
// the filter's covariance. Nothing allocates and nothing throws after
// construction; every call reports a status, and the returned inputs respect the
// rotor force and rate bounds whatever the QP reported.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <tuple>
#include <type_traits>
#include <vector>

#include "cotrack/estimate/kalman_bucy.hpp"
#include "cotrack/math/fixed_cholesky.hpp"
#include "cotrack/ocp/costs.hpp"
#include "cotrack/ocp/coupled_step.hpp"
#include "cotrack/ocp/distance_constraints.hpp"
#include "cotrack/ocp/team.hpp"
#include "cotrack/solve/active_set_qp.hpp"
#include "cotrack/solve/condense.hpp"
#include "cotrack/solve/detail/dense_cholesky.hpp"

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
  double variance_guard = 1e-8;    ///< √x is continued linearly below this [m²]
  double information_floor = 1e-6; ///< εI added to the fused information for TraceR [1/m²]
  AvoidanceSettings avoidance{};
  /// Hard minimum-distance constraints (eq. 4.34) between agents and from the
  /// obstacles, fixed on or off at construction. Off by default.
  DistanceConstraintSettings distance_constraints{};
  int max_obstacles = 0;           ///< capacity for set_obstacles (fixed at construction)
  /// A measured quaternion with |‖q‖ - 1| above this is rejected; below it is normalised.
  double quaternion_tolerance = 1e-3;
  /// A solved QP whose plan misses a rotor-force row by more than this [N] is
  /// reported as QpInaccurate.
  double plan_force_tolerance = 1e-6;
  /// QP settings; the iteration cap bounds the worst-case step time (a capped QP
  /// returns its best iterate, clipped to the bounds, flagged QpIterationLimit).
  QpSettings qp = [] {
    QpSettings s;
    s.max_iterations = 200;
    return s;
  }();

  /// nullptr when valid, else what is wrong.
  const char* validate() const {
    if (!(horizon > 0) || !std::isfinite(horizon)) return "horizon must be positive and finite";
    if (!std::isfinite(control_period)) return "control_period must be finite";
    if (sqp_iterations < 1) return "sqp_iterations must be at least 1";
    if (!(perception_weight >= 0) || !std::isfinite(perception_weight)) return "perception_weight must be >= 0";
    if (!(variance_guard > 0) || !std::isfinite(variance_guard)) return "variance_guard must be positive and finite";
    if (!(information_floor > 0) || !std::isfinite(information_floor))
      return "information_floor must be positive and finite";
    const auto non_negative = [](double v) { return v >= 0 && std::isfinite(v); };
    if (!non_negative(avoidance.weight) || !non_negative(avoidance.agent_distance) ||
        !non_negative(avoidance.obstacle_margin))
      return "avoidance settings must be non-negative and finite";
    if (max_obstacles < 0) return "max_obstacles must be >= 0";
    if (const char* e = distance_constraints.validate()) return e;
    if (!(quaternion_tolerance > 0) || !std::isfinite(quaternion_tolerance))
      return "quaternion_tolerance must be positive and finite";
    if (!(plan_force_tolerance > 0) || !std::isfinite(plan_force_tolerance))
      return "plan_force_tolerance must be positive and finite";
    return qp.validate();
  }
};

/// The cost of the current plan split by term (see ocp/costs.hpp).
struct NmpcCost {
  double reference = 0, input = 0, perception = 0, avoidance = 0;
  double total() const { return reference + input + perception + avoidance; }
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
  /// solved again without them. The slack (distance_violation) makes the rows
  /// feasible whenever the rotor-force rows are, so this is a last resort.
  bool distance_dropped = false;
  /// The largest violation of the linearised distance rows that the QP accepted
  /// (its slack) [m]; 0 when the rows could be met.
  double distance_violation = 0;
  NmpcCost cost{};                 ///< at the last linearisation point
  double step_norm = 0;            ///< ‖Δu‖ of the last QP step
  double prepare_us = 0;           ///< time in preparation (shift, linearise, condense) [µs]
  double feedback_us = 0;          ///< time in feedback (QP and step) [µs]
  double linearize_us = 0;         ///< part of prepare_us: integration, sensitivities, costs
  double condense_us = 0;          ///< part of prepare_us: condensing and the QP factorisation
  double qp_us = 0;                ///< part of feedback_us: the QP solve
};

/// Cooperative tracking NMPC for a team (TeamT = Team<...>) observing a target
/// with motion model Target over N shooting intervals.
template <class TeamT, TargetMotionModel Target, int N = 20>
class TrackingNmpc {
 public:
  static_assert(N >= 2, "TrackingNmpc needs at least 2 shooting intervals");
  using Covariance = KalmanBucy<Target>;
  using TeamType = TeamT;
  using TargetType = Target;
  static constexpr int K = TeamT::size;
  static constexpr int nx = TeamT::nx;      ///< stacked team state
  static constexpr int nu = TeamT::nu;      ///< stacked team input
  static constexpr int dim = Target::dim;
  static constexpr int np = Covariance::n;  ///< packed covariance entries
  static constexpr int num_variables = N * nu;  ///< Δu; the QP adds one slack with distance constraints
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
    with_agent(agent, [&](auto& a) {
      a.sqrt_weights = w.stacked().cwiseSqrt();
      a.sqrt_input_weight = std::sqrt(w.input);
    });
    return true;
  }

  /// The same reference at every node for agent `agent`. False if non-finite.
  bool set_reference(int agent, const AgentReference& ref) {
    if (agent < 0 || agent >= K || !finite(ref)) return false;
    with_agent(agent, [&](auto& a) {
      for (auto& r : a.reference) r = ref;
    });
    return true;
  }

  /// Reference of agent `agent` at node k (0..N).
  bool set_reference(int agent, int k, const AgentReference& ref) {
    if (agent < 0 || agent >= K || k < 0 || k > N || !finite(ref)) return false;
    with_agent(agent, [&](auto& a) { a.reference[k] = ref; });
    return true;
  }

  /// Reference of agent `agent` at node k.
  AgentReference reference(int agent, int k) const {
    AgentReference out;
    with_agent(agent, [&](const auto& a) { out = a.reference[k]; });
    return out;
  }

  /// Perception objective and weight, changeable between steps.
  void set_perception(PerceptionObjective objective, double weight) {
    settings_.perception = objective;
    if (weight >= 0 && std::isfinite(weight)) settings_.perception_weight = weight;
    prepared_ = false;
  }

  /// Static spherical obstacles (at most settings.max_obstacles). False, and
  /// the obstacles unchanged, if too many or if a centre is not finite or a
  /// radius not finite and non-negative.
  bool set_obstacles(const SphereObstacle* obstacles, int count) {
    if (count < 0 || count > settings_.max_obstacles) return false;
    for (int i = 0; i < count; ++i)
      if (!obstacles[i].center.allFinite() || !(obstacles[i].radius >= 0) || !std::isfinite(obstacles[i].radius))
        return false;
    for (int i = 0; i < settings_.max_obstacles; ++i)
      obstacles_[static_cast<std::size_t>(i)] = i < count ? obstacles[i] : SphereObstacle{};
    num_obstacles_ = count;
    prepared_ = false;  // the avoidance and distance rows depend on them
    return true;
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
    target_ = positions;
    target_valid_ = true;
    prepared_ = false;
    return NmpcStatus::Ok;
  }

  /// A target standing still at `position` (world frame [m]) at every node.
  NmpcStatus set_static_target(const Vec3<double>& position) noexcept {
    return set_target_prediction(position.replicate<1, N + 1>());
  }

  /// Forget the plan: the next feedback starts from a forward simulation.
  void reset() noexcept {
    initialized_ = false;
    prepared_ = false;
    matrices_loaded_ = false;
    qp_.reset();
  }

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
  const Input& rate_command() const { return rate_command_; }
  /// Rotor forces to apply over the next control period: γ_0 + τ u_0 clipped to
  /// [γ_min, γ_max] [N].
  const Input& force_command() const { return force_command_; }
  /// Planned team states at the nodes (the last solution).
  const std::array<State, N + 1>& planned_states() const { return ws_->x; }
  /// Planned inputs u_k, k = 0..N-1.
  const std::array<Input, N>& planned_inputs() const { return ws_->u; }
  /// Planned embedded covariance at node k.
  CovarianceMatrix planned_covariance(int k) const { return Covariance::unpack(ws_->p[k]); }
  /// Shooting interval h = T/N [s].
  double interval() const { return h_; }
  /// The team (agents' parameters and cameras).
  const TeamT& team() const { return team_; }
  /// Settings in force.
  const NmpcSettings& settings() const { return settings_; }

  /// The last condensed QP (for dumping with write_qp_file and replaying). The
  /// variables are Δu (node-major, then agents), then, with distance constraints
  /// on, the slack s of the distance rows. Rows of A: N·nu rotor-force rows
  /// (node-major), then N·(K(K-1)/2 + K·max_obstacles) distance rows (node-major:
  /// agent pairs, then each agent's obstacles), each softened by s.
  /// H is built and factorised as its lower triangle only; this returns it whole
  /// (a copy: for inspection, not for the control loop).
  Eigen::MatrixXd qp_hessian() const { return H_.selfadjointView<Eigen::Lower>(); }
  const Eigen::VectorXd& qp_gradient() const { return g_; }
  const Eigen::MatrixXd& qp_constraints() const { return A_; }
  const Eigen::VectorXd& qp_lower_bounds() const { return lb_; }
  const Eigen::VectorXd& qp_upper_bounds() const { return ub_; }
  const Eigen::VectorXd& qp_row_lower_bounds() const { return lbA_; }
  const Eigen::VectorXd& qp_row_upper_bounds() const { return ubA_; }
  /// The QP solver (multipliers and working set of the last solve).
  const ActiveSetQp<>& qp_solver() const { return qp_; }

  /// Nonlinear objective of the input sequence `inputs` from (x0, P0), by forward
  /// simulation with the same RK4 map (no multiple-shooting gaps). Diagnostic and
  /// test oracle; not for the control loop.
  NmpcCost evaluate_cost(const State& x0, const CovarianceMatrix& P0, const std::array<Input, N>& inputs) const;

  /// Gradient of evaluate_cost with respect to the inputs at the current plan,
  /// from the last linearisation with zero initial-state change (the condensed
  /// QP's gradient g). Valid after prepare() or feedback().
  Eigen::Ref<const Eigen::VectorXd> condensed_gradient() const { return g_.head(num_variables); }
  /// The last QP step Δu (stacked like the QP variables: node-major, then agents).
  const Eigen::VectorXd& last_step() const { return du_; }

 private:
  using Clock = std::chrono::steady_clock;
  using Step = CoupledStep<TeamT, Target>;

  static double micros(Clock::time_point t0) {
    return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  }

  static const NmpcSettings& checked(const NmpcSettings& s) {
    if (const char* e = s.validate()) throw std::invalid_argument(std::string("cotrack::TrackingNmpc: ") + e);
    return s;
  }

  static constexpr int kMaxPerceptionRows = dim > 3 ? dim : 3;
  int perception_rows() const { return kMaxPerceptionRows; }

  /// One agent's share of the workspace.
  template <class A>
  struct AgentWork {
    static constexpr int ax = A::nx, au = A::nu;
    std::array<Vec<double, ax>, N> defect;
    std::array<Mat<double, ax, ax>, N + 1> Q;      // J_refᵀ J_ref
    std::array<Vec<double, ax>, N + 1> q;          // J_refᵀ r_ref
    std::array<Vec<double, ax>, N + 1> z;          // zero-input prediction of Δx
    std::array<Vec<double, ax>, N + 1> slope;      // q + Q z
    std::array<Vec<double, ax>, N + 1> dx;         // the step's Δx
    std::array<InformationJacobian, N + 1> info;   // camera information at the nodes
    std::array<AgentReference, N + 1> reference;
    Vec<double, 18> sqrt_weights;
    double sqrt_input_weight = 0;
    Vec<double, au> hover, gamma_min, gamma_max, rate_min, rate_max;
    // Coupling rows' Jacobian wrt this agent's pose z = (p, q), columns [p | q]:
    // perception and avoidance see an agent only through its pose.
    Eigen::Matrix<double, Eigen::Dynamic, 7> coupling_z;
    Eigen::Matrix<double, Eigen::Dynamic, au * N> coupling_rows;  // one node's rows wrt this agent's Δu
    AgentCondensing<ax, au, np, N> condensing;
    AgentWork() : coupling_z(0, 7) {}
  };

  template <int... I>
  static auto agent_work_tuple(std::integer_sequence<int, I...>) -> std::tuple<AgentWork<Agent<I>>...>;
  using AgentTuple = decltype(agent_work_tuple(std::make_integer_sequence<int, K>{}));

  /// Everything too large for the stack, allocated once.
  struct Workspace {
    std::array<State, N + 1> x;
    std::array<Vec<double, np>, N + 1> p;
    std::array<Input, N> u;
    std::array<Vec<double, np>, N> p_defect;
    std::array<Vec<double, np>, N + 1> zp;
    AgentTuple agents;
    std::array<typename Step::Result, N> nodes;  // the linearisation: every interval's blocks
    typename Step::Result step;                  // a forward simulation's scratch
    Eigen::VectorXd coupling_r;     // coupling residual values, (N+1)·rows_per_node
    Eigen::Matrix<double, Eigen::Dynamic, np> coupling_p;  // their Jacobian wrt the packed covariance
    std::array<std::array<double, K>, N + 1> reference_cost{};
  };

  /// Sizes a workspace's dynamic parts and copies the live weights and references.
  void prepare_workspace(Workspace& w) const {
    const int rows = (N + 1) * rows_per_node_;
    w.coupling_r.setZero(rows);
    w.coupling_p.setZero(rows, np);
    TeamT::for_each_agent([&](auto I) {
      auto& a = std::get<I>(w.agents);
      a.coupling_z.setZero(rows, 7);
      a.coupling_rows.setZero(rows_per_node_, Agent<I>::nu * N);
      if (&w != ws_.get()) {
        const auto& live = std::get<I>(ws_->agents);
        a.reference = live.reference;
        a.sqrt_weights = live.sqrt_weights;
        a.sqrt_input_weight = live.sqrt_input_weight;
      }
    });
  }

  template <class F>
  void with_agent(int index, F&& f) {
    TeamT::for_each_agent([&](auto I) {
      if (I == index) f(std::get<I>(ws_->agents));
    });
  }
  template <class F>
  void with_agent(int index, F&& f) const {
    TeamT::for_each_agent([&](auto I) {
      if (I == index) f(std::get<I>(ws_->agents));
    });
  }

  static bool finite(const AgentReference& r) {
    return r.position.allFinite() && r.attitude.allFinite() && r.velocity.allFinite() &&
           r.angular_velocity.allFinite() && r.acceleration.allFinite() && r.angular_acceleration.allFinite() &&
           r.attitude.norm() > 0.5;
  }

  // -------------------------------------------------------------- validation

  NmpcStatus validate_input(State& x0, const CovarianceMatrix& P0) const {
    if (!target_valid_) return NmpcStatus::InvalidTarget;
    if (!x0.allFinite()) return NmpcStatus::InvalidState;
    bool quaternions_ok = true;
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      auto q = x0.template segment<4>(TeamT::template x_offset<I> + A::iq);
      const double norm = q.norm();
      if (!(std::abs(norm - 1.0) <= settings_.quaternion_tolerance)) quaternions_ok = false;
      else q /= norm;
    });
    if (!quaternions_ok) return NmpcStatus::InvalidState;
    if (!P0.allFinite()) return NmpcStatus::InvalidCovariance;
    const double scale = P0.cwiseAbs().maxCoeff();
    if (!((P0 - P0.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * std::max(scale, 1e-300)))
      return NmpcStatus::InvalidCovariance;
    if (!positive_definite(P0)) return NmpcStatus::InvalidCovariance;
    return NmpcStatus::Ok;
  }

  static bool positive_definite(const CovarianceMatrix& P) {
    CovarianceMatrix L;
    return fixed_cholesky(P, L);
  }

  // ------------------------------------------------------------ trajectory

  /// First guess by forward simulation from x0 with every rotor force held
  /// (u = 0): no multiple-shooting gaps (DESIGN.md lessons).
  void initialize(const State& x0, const Vec<double, np>& p0) {
    Workspace& w = *ws_;
    w.x[0] = x0;
    w.p[0] = p0;
    for (auto& u : w.u) u.setZero();
    for (int k = 0; k < N; ++k) {
      Step::step(team_, covariance_, w.x[k], w.u[k], w.p[k], target_.col(k + 1), h_, w.step);
      TeamT::for_each_agent([&](auto I) {
        w.x[k + 1].template segment<Agent<I>::nx>(TeamT::template x_offset<I>) = std::get<I>(w.step.agents).x_next;
      });
      w.p[k + 1] = w.step.p_next;
    }
    qp_.reset();
    initialized_ = true;
    prepared_ = false;
    pending_shift_ = false;
  }

  /// Moves the plan forward by τ: node k takes the plan's value at t_k + τ
  /// (linear interpolation of states, quaternions renormalised; inputs piecewise
  /// constant). The tail beyond the old horizon repeats the last input and is
  /// re-simulated.
  void shift() {
    Workspace& w = *ws_;
    const double s = tau_ / h_;
    const int whole = static_cast<int>(std::floor(s + 1e-9));
    const double frac = std::max(0.0, s - whole);
    for (int k = 0; k <= N; ++k) {
      const int i = k + whole;
      if (i + 1 <= N) {
        w.x[k] = (1.0 - frac) * w.x[i] + frac * w.x[i + 1];
        w.p[k] = (1.0 - frac) * w.p[i] + frac * w.p[i + 1];
      } else if (i <= N) {
        w.x[k] = w.x[i];
        w.p[k] = w.p[i];
      }
      if (k < N) w.u[k] = w.u[std::min(N - 1, static_cast<int>(std::floor(k + s + 1e-9)))];
    }
    const int first_tail = std::max(1, N - whole + (frac > 0 ? 0 : 1));
    for (int k = first_tail; k <= N; ++k) {
      Step::step(team_, covariance_, w.x[k - 1], w.u[k - 1], w.p[k - 1], target_.col(k), h_, w.step);
      TeamT::for_each_agent([&](auto I) {
        w.x[k].template segment<Agent<I>::nx>(TeamT::template x_offset<I>) = std::get<I>(w.step.agents).x_next;
      });
      w.p[k] = w.step.p_next;
    }
    normalize_quaternions();
  }

  void normalize_quaternions() {
    for (auto& x : ws_->x) {
      TeamT::for_each_agent([&](auto I) {
        auto q = x.template segment<4>(TeamT::template x_offset<I> + Agent<I>::iq);
        const double n = q.norm();
        if (n > 0) q /= n;
      });
    }
  }

  // ---------------------------------------------------------- linearisation

  NmpcStatus linearize_and_condense() {
    const auto t0 = Clock::now();
    Workspace& w = *ws_;
    for (int k = 0; k < N; ++k) {
      auto& node = w.nodes[static_cast<std::size_t>(k)];
      Step::step(team_, covariance_, w.x[k], w.u[k], w.p[k], target_.col(k + 1), h_, node, &w.p[k + 1]);
      w.p_defect[k] = node.p_next - w.p[k + 1];
      TeamT::for_each_agent([&](auto I) {
        using A = Agent<I>;
        auto& a = std::get<I>(w.agents);
        const auto& b = std::get<I>(node.agents);
        a.defect[k] = b.x_next - w.x[k + 1].template segment<A::nx>(TeamT::template x_offset<I>);
      });
      if (node.status != CovarianceStepStatus::Converged) return NmpcStatus::NumericalFailure;
    }
    node_costs(w);
    cost_ = current_cost(w);
    last_linearize_us_ = micros(t0);

    const auto t1 = Clock::now();
    condense();
    // Factor the new Hessian now, in the preparation phase; feedback only re-solves.
    // Without distance rows A_ holds only the rotor-force rows, which never change
    // once built, so the QP keeps its copy and scan of them.
    const bool rows_unchanged = distance_rows_per_node_ == 0 && rows_in_qp_;
    const QpStatus loaded = rows_unchanged ? qp_.set_hessian(H_) : qp_.set_matrices(H_, A_);
    matrices_loaded_ = loaded == QpStatus::Solved;
    rows_in_qp_ = rows_in_qp_ || matrices_loaded_;
    last_condense_us_ = micros(t1);
    // A non-finite coupling row reaches H through the rank update, and a sum is
    // non-finite if any term is: one pass instead of Eigen's allFinite (x - x == 0).
    if (!std::isfinite(H_.sum()) || !g_finite_inputs()) return NmpcStatus::NumericalFailure;
    prepared_ = true;
    return NmpcStatus::Ok;
  }

  /// Residuals and their Gauss-Newton pieces at every node of the plan in w. The
  /// reference term needs f and ∂f/∂x (accelerations); node N reuses u_{N-1},
  /// which the accelerations do not depend on (γ is state).
  void node_costs(Workspace& w) const {
    for (int k = 0; k <= N; ++k) {
      TeamT::for_each_agent([&](auto I) {
        using A = Agent<I>;
        auto& a = std::get<I>(w.agents);
        const Vec<double, A::nx> xa = w.x[k].template segment<A::nx>(TeamT::template x_offset<I>);
        const Vec<double, A::nu> ua = w.u[std::min(k, N - 1)].template segment<A::nu>(TeamT::template u_offset<I>);
        reference_residual<I>(w, k, team_.template agent<I>().linearize(xa, ua));
        if (settings_.perception == PerceptionObjective::TraceR)
          a.info[k] = camera_information(team_.cameras[I], xa.template segment<3>(A::ip),
                                         xa.template segment<4>(A::iq), target_.col(k));
      });
    }
    coupling_residuals(w);
  }

  bool g_finite_inputs() const {
    const Workspace& w = *ws_;
    return w.coupling_r.allFinite() && std::isfinite(cost_.total());
  }

  /// Gauss-Newton pieces of agent I's reference residual at node k:
  /// r = √w ⊙ [p - p_r; log(q ⊗ q_r*); v - v_r; ω - ω_r; v̇ - a_r; ω̇ - α_r],
  /// Q = JᵀJ, q = Jᵀr, with v̇, ω̇ and their Jacobians from the model's f, ∂f/∂x.
  /// J is the weighted identity on p, v and ω, 3 x 4 on q, and dense only in the
  /// six acceleration rows, so Q is built by blocks (a third of a dense JᵀJ).
  template <int I>
  static void reference_residual(Workspace& w, int k, const Linearization<Agent<I>::nx, Agent<I>::nu>& lin) {
    using A = Agent<I>;
    constexpr int ax = A::nx;
    auto& a = std::get<I>(w.agents);
    const AgentReference& ref = a.reference[k];
    const Vec<double, 18>& sw = a.sqrt_weights;
    const Vec<double, ax> xa = w.x[k].template segment<ax>(TeamT::template x_offset<I>);
    Vec<double, 18> r;
    r.template segment<3>(0) = xa.template segment<3>(A::ip) - ref.position;
    // Attitude: rotation vector of q ⊗ q_r*, differentiated by forward AD in q.
    using D4 = Dual<double, 4>;
    Vec4<D4> qd;
    for (int i = 0; i < 4; ++i) qd(i) = D4::variable(xa(A::iq + i), i);
    const Vec3<D4> e = quat_log<D4>(quat_multiply<D4>(qd, quat_conjugate<double>(ref.attitude).template cast<D4>()));
    Mat<double, 3, 4> J_q;
    for (int i = 0; i < 3; ++i) {
      r(3 + i) = e(i).a;
      J_q.row(i) = sw(3 + i) * e(i).d.transpose();
    }
    r.template segment<3>(6) = xa.template segment<3>(A::iv) - ref.velocity;
    r.template segment<3>(9) = xa.template segment<3>(A::iw) - ref.angular_velocity;
    r.template segment<3>(12) = lin.f.template segment<3>(A::iv) - ref.acceleration;
    r.template segment<3>(15) = lin.f.template segment<3>(A::iw) - ref.angular_acceleration;
    r.array() *= sw.array();
    Mat<double, 6, ax> J_acc;
    J_acc.template topRows<3>() = sw.template segment<3>(12).asDiagonal() * lin.A.template middleRows<3>(A::iv);
    J_acc.template bottomRows<3>() = sw.template segment<3>(15).asDiagonal() * lin.A.template middleRows<3>(A::iw);

    auto& Q = a.Q[k];
    auto& q = a.q[k];
    // J_accᵀ J_acc by the register-blocked kernel (Eigen's fixed-size product of
    // these odd sizes runs in half-width registers).
    const Mat<double, ax, 6> J_acc_t = J_acc.transpose();
    detail::fixed_rows_product<ax, 6>(J_acc_t.data(), ax, J_acc.data(), 6, ax, Q.data(), ax);
    q.noalias() = J_acc_t * r.template tail<6>();
    Q.template block<4, 4>(A::iq, A::iq).noalias() += J_q.transpose() * J_q;
    q.template segment<4>(A::iq).noalias() += J_q.transpose() * r.template segment<3>(3);
    const auto add_identity_block = [&](int index, int row) {
      Q.diagonal().template segment<3>(index) += sw.template segment<3>(row).array().square().matrix();
      q.template segment<3>(index) += sw.template segment<3>(row).cwiseProduct(r.template segment<3>(row));
    };
    add_identity_block(A::ip, 0);
    add_identity_block(A::iv, 6);
    add_identity_block(A::iw, 9);
    w.reference_cost[k][I] = r.squaredNorm();
  }

  /// Residual rows that couple agents: perception (on p, or on the poses for
  /// TraceR), inter-agent and obstacle avoidance, at every node.
  void coupling_residuals(Workspace& w) const {
    w.coupling_r.setZero();
    w.coupling_p.setZero();
    std::apply([](auto&... a) { (a.coupling_z.setZero(), ...); }, w.agents);
    const double sw = std::sqrt(settings_.perception_weight);
    for (int k = 0; k <= N; ++k) {
      const int row0 = k * rows_per_node_;
      switch (settings_.perception) {
        case PerceptionObjective::None: break;
        case PerceptionObjective::TraceP: {
          for (int i = 0; i < dim; ++i) {
            const int e = Covariance::diagonal_index(i);
            using D1 = Dual<double, 1>;
            const D1 s = guarded_sqrt(D1::variable(w.p[k](e), 0), settings_.variance_guard);
            w.coupling_r(row0 + i) = sw * s.a;
            w.coupling_p(row0 + i, e) = sw * s.d(0);
          }
          break;
        }
        case PerceptionObjective::DeterminantP: {
          using D = Dual<double, np>;
          Vec<D, np> pd;
          for (int i = 0; i < np; ++i) pd(i) = D::variable(w.p[k](i), i);
          const D value = geometric_mean_eigenvalue<D>(Covariance::template unpack<D>(pd));
          const D s = guarded_sqrt(value, settings_.variance_guard);
          w.coupling_r(row0) = sw * s.a;
          w.coupling_p.row(row0) = sw * s.d.transpose();
          break;
        }
        case PerceptionObjective::TraceR: {
          using D = Dual<double, 6>;
          Mat3<D> Wd;
          Mat3<double> W = Mat3<double>::Zero();
          TeamT::for_each_agent([&](auto I) { W += std::get<I>(w.agents).info[k].W; });
          for (int e = 0; e < 6; ++e) {
            const D v = D::variable(W(detail::kSym3Row[e], detail::kSym3Col[e]), e);
            Wd(detail::kSym3Row[e], detail::kSym3Col[e]) = v;
            Wd(detail::kSym3Col[e], detail::kSym3Row[e]) = v;
          }
          for (int i = 0; i < 3; ++i) Wd(i, i) += D(settings_.information_floor);
          const Mat3<D> R = inverse3<D>(Wd);
          for (int i = 0; i < 3; ++i) {
            const D s = guarded_sqrt(R(i, i), settings_.variance_guard);
            w.coupling_r(row0 + i) = sw * s.a;
            TeamT::for_each_agent([&](auto I) {
              auto& a = std::get<I>(w.agents);
              a.coupling_z.row(row0 + i).noalias() = sw * s.d.transpose() * a.info[k].dW_dz;
            });
          }
          break;
        }
      }
      if (settings_.avoidance.weight > 0) avoidance_rows(w, k, row0 + perception_rows());
    }
  }

  void avoidance_rows(Workspace& w, int k, int row) const {
    const double sw = std::sqrt(settings_.avoidance.weight);
    auto position = [&](auto I) {
      return Vec3<double>(w.x[k].template segment<3>(TeamT::template x_offset<I> + Agent<I>::ip));
    };
    TeamT::for_each_agent([&](auto I) {
      TeamT::for_each_agent([&](auto J) {
        if constexpr (J > I) {
          Vec3<double> grad;
          const double hinge = hinge_distance(position(I), position(J), settings_.avoidance.agent_distance, &grad);
          w.coupling_r(row) = sw * hinge;
          std::get<I>(w.agents).coupling_z.template block<1, 3>(row, 0) = sw * grad.transpose();
          std::get<J>(w.agents).coupling_z.template block<1, 3>(row, 0) = -sw * grad.transpose();
          ++row;
        }
      });
    });
    TeamT::for_each_agent([&](auto I) {
      for (int o = 0; o < settings_.max_obstacles; ++o) {
        const SphereObstacle& obs = obstacles_[static_cast<std::size_t>(o)];
        Vec3<double> grad = Vec3<double>::Zero();
        const double hinge = o < num_obstacles_ ? hinge_distance(position(I), obs.center,
                                                                 obs.radius + settings_.avoidance.obstacle_margin, &grad)
                                                : 0.0;
        w.coupling_r(row) = sw * hinge;
        std::get<I>(w.agents).coupling_z.template block<1, 3>(row, 0) = sw * grad.transpose();
        ++row;
      }
    });
  }

  /// (det P)^(1/dim) by a Cholesky factorisation on any scalar.
  template <class S>
  static S geometric_mean_eigenvalue(const Mat<S, dim, dim>& P) {
    using std::log, std::exp, std::sqrt;
    Mat<S, dim, dim> L = Mat<S, dim, dim>::Zero();
    S log_det(0);
    for (int j = 0; j < dim; ++j) {
      S d = P(j, j);
      for (int k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
      if (!(d > S(0))) d = S(1e-300);
      L(j, j) = sqrt(d);
      log_det += S(2) * log(L(j, j));
      for (int i = j + 1; i < dim; ++i) {
        S s = P(i, j);
        for (int k = 0; k < j; ++k) s -= L(i, k) * L(j, k);
        L(i, j) = s / L(j, j);
      }
    }
    return exp(log_det / S(dim));
  }

  /// Inverse of a symmetric positive definite 3x3 by its adjugate.
  template <class S>
  static Mat3<S> inverse3(const Mat3<S>& M) {
    Mat3<S> adj;
    adj(0, 0) = M(1, 1) * M(2, 2) - M(1, 2) * M(2, 1);
    adj(0, 1) = M(0, 2) * M(2, 1) - M(0, 1) * M(2, 2);
    adj(0, 2) = M(0, 1) * M(1, 2) - M(0, 2) * M(1, 1);
    adj(1, 0) = M(1, 2) * M(2, 0) - M(1, 0) * M(2, 2);
    adj(1, 1) = M(0, 0) * M(2, 2) - M(0, 2) * M(2, 0);
    adj(1, 2) = M(0, 2) * M(1, 0) - M(0, 0) * M(1, 2);
    adj(2, 0) = M(1, 0) * M(2, 1) - M(1, 1) * M(2, 0);
    adj(2, 1) = M(0, 1) * M(2, 0) - M(0, 0) * M(2, 1);
    adj(2, 2) = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
    const S det = M(0, 0) * adj(0, 0) + M(0, 1) * adj(1, 0) + M(0, 2) * adj(2, 0);
    return adj / det;
  }

  NmpcCost current_cost(const Workspace& w) const {
    NmpcCost c;
    for (int k = 0; k <= N; ++k)
      for (int i = 0; i < K; ++i) c.reference += w.reference_cost[k][i];
    TeamT::for_each_agent([&](auto I) {
      const auto& a = std::get<I>(w.agents);
      for (int k = 0; k < N; ++k) {
        const double s = a.sqrt_input_weight;
        c.input += s * s * w.u[k].template segment<Agent<I>::nu>(TeamT::template u_offset<I>).squaredNorm();
      }
    });
    for (int k = 0; k <= N; ++k) {
      const int row0 = k * rows_per_node_;
      c.perception += w.coupling_r.segment(row0, perception_rows()).squaredNorm();
      c.avoidance += w.coupling_r.segment(row0 + perception_rows(), rows_per_node_ - perception_rows()).squaredNorm();
    }
    return c;
  }

  // -------------------------------------------------------------- condensing

  void condense() {
    Workspace& w = *ws_;
    H_.setZero();
    const bool build_rows = !force_rows_built_;
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      constexpr int au = A::nu;
      constexpr int off = TeamT::template u_offset<I>;
      auto& a = std::get<I>(w.agents);
      const auto A_x = node_blocks<I>(w, &Blocks<I>::A_x);
      const auto B_u = node_blocks<I>(w, &Blocks<I>::B_u);
      const auto P_z = node_blocks<I>(w, &Blocks<I>::P_z);
      const auto P_u = node_blocks<I>(w, &Blocks<I>::P_u);
      a.condensing.template sensitivities<A::ip, A::iq, A::ig>(A_x, B_u, P_z, P_u, covariance_blocks(w));
      a.condensing.template add_hessian<A::ig>(A_x, B_u, a.Q, nu, off, H_);
      const double wu = a.sqrt_input_weight * a.sqrt_input_weight;
      for (int j = 0; j < N; ++j)
        for (int r = 0; r < au; ++r) H_(j * nu + off + r, j * nu + off + r) += wu;
      // Rotor-force rows γ_a,k = γ_a,k(plan) + Δγ_a,k for k = 1..N. Since γ̇ = u
      // exactly (TrackingAgent), these rows are h·(cumulative sums) at every
      // linearisation point: built once.
      if (build_rows)
        for (int k = 1; k <= N; ++k)
          for (int j = 0; j < k; ++j)
            A_.template block<au, au>((k - 1) * nu + off, j * nu + off) =
                a.condensing.gamma(k, j).template middleRows<au>(A::ig);
    });
    force_rows_built_ = true;
    // Coupling rows R_k = L_P Γ_P(k, ·) + Σ_a L_a Γ_a(k, ·); node 0 has no Δu.
    // Entries right of node k's first k·nu columns stay zero from construction.
    // Under tr P, perception row i touches only the covariance entry P_ii: it is
    // that entry's row of Γ_P, scaled, written straight into place. The other
    // rows are products: avoidance rows see positions only, so their L_P is zero.
    const bool trace_rows = settings_.perception == PerceptionObjective::TraceP;
    const int first_product_row = trace_rows ? perception_rows() : 0;
    const int product_rows = rows_per_node_ - first_product_row;
    for (int k = 1; k <= N; ++k) {
      const int row0 = k * rows_per_node_;
      TeamT::for_each_agent([&](auto I) {
        using A = Agent<I>;
        constexpr int off = TeamT::template u_offset<I>;
        auto& a = std::get<I>(w.agents);
        const auto Gp = a.condensing.gamma_p_row(k);
        if (trace_rows) {
          for (int i = 0; i < perception_rows(); ++i) {
            const int e = Covariance::diagonal_index(std::min(i, dim - 1));
            const double scale = i < dim ? w.coupling_p(row0 + i, e) : 0.0;
            double* out = coupling_rows_.row(row0 + i).data() + off;
            for (int j = 0; j < k; ++j)
              for (int c = 0; c < A::nu; ++c) out[j * nu + c] = scale * Gp(e, A::nu * j + c);
          }
        }
        if (product_rows == 0) return;
        // One product over all inputs j < k, then scattered into the team's columns.
        auto rows_k = a.coupling_rows.block(first_product_row, 0, product_rows, A::nu * k);
        const auto Jp = w.coupling_p.middleRows(row0 + first_product_row, product_rows);
        // The pose columns only: position rows for avoidance, attitude too for TraceR.
        const auto Jz = a.coupling_z.middleRows(row0 + first_product_row, product_rows);
        const auto G = a.condensing.gamma_row(k);
        // rows_k (+)= J·Γ for J with a run-time row count: the register-blocked
        // kernel, 16 rows at a time (no allocation at any team size).
        const auto add_product = [&](const auto& J, const auto& Gamma, auto accumulate) {
          constexpr int depth = std::decay_t<decltype(J)>::ColsAtCompileTime;
          constexpr bool add = decltype(accumulate)::value;
          constexpr int kRowsPerCall = 16;
          for (int r0 = 0; r0 < product_rows; r0 += kRowsPerCall)
            detail::dynamic_rows_product<depth, add, kRowsPerCall>(
                std::min(kRowsPerCall, product_rows - r0), J.data() + r0, static_cast<int>(J.outerStride()),
                Gamma.data(), static_cast<int>(Gamma.outerStride()), static_cast<int>(rows_k.cols()),
                rows_k.data() + r0, static_cast<int>(rows_k.outerStride()));
        };
        // The first product assigns, the others add; with none (tr P, avoidance
        // off) the rows are zero.
        bool written = false;
        const auto product = [&](const auto& J, const auto& Gamma) {
          if (written) add_product(J, Gamma, std::true_type{});
          else add_product(J, Gamma, std::false_type{});
          written = true;
        };
        if (!trace_rows) product(Jp, Gp);
        if (settings_.avoidance.weight > 0 || settings_.perception == PerceptionObjective::TraceR)
          product(Jz.template leftCols<3>(), G.template middleRows<3>(A::ip));
        if (settings_.perception == PerceptionObjective::TraceR)
          product(Jz.template rightCols<4>(), G.template middleRows<4>(A::iq));
        // Scattered by plain loops: Eigen's dynamic blocks of one or a few rows
        // cost more in set-up than in copying.
        for (int r = 0; r < product_rows; ++r) {
          double* out = coupling_rows_.row(row0 + first_product_row + r).data() + off;
          for (int j = 0; j < k; ++j)
            for (int c = 0; c < A::nu; ++c) out[j * nu + c] = written ? rows_k(r, A::nu * j + c) : 0.0;
        }
      });
    }
    // Node k's rows depend on the inputs before k only, the first k·nu columns:
    // a staircase. The rows of kRankUpdateNodes consecutive nodes share one update
    // over the last one's columns (the others' rows are zero there): a few thick
    // updates run nearer GEMM speed than one thin update per node, at the price
    // of some multiplications by zero. Avoidance rows are zero while their hinge
    // is inactive (agents far apart, no obstacle near) and are left out: a row is
    // zero where its Jacobian in p and in every pose is, which is np + 7K numbers
    // to look at instead of the k·nu of the condensed row. A group whose rows are
    // all active (perception alone) is used in place; else its active rows are
    // gathered first.
    for (int first = 1; first <= N;) {
      const int last = std::min(N, (first + kRankUpdateNodes - 1) / kRankUpdateNodes * kRankUpdateNodes);
      const int cols = last * nu;
      const int row0 = first * rows_per_node_, rows = (last - first + 1) * rows_per_node_;
      int active = 0;
      for (int r = row0; r < row0 + rows; ++r)
        if (coupling_jacobian_nonzero(w, r)) active_index_[static_cast<std::size_t>(active++)] = r;
      const RowMajorMatrix* source = &coupling_rows_;
      int source_row = row0;
      if (active < rows) {
        for (int i = 0; i < active; ++i)
          active_rows_.row(i).head(cols) = coupling_rows_.row(active_index_[static_cast<std::size_t>(i)]).head(cols);
        source = &active_rows_;
        source_row = 0;
      }
      // H += RᵀR for the group's rows R (active × cols): Rᵀ is column-major. In
      // chunks of the kernel's largest depth, so that no team size allocates.
      for (int r0 = 0; r0 < active; r0 += detail::kMaxOuterProductDepth)
        detail::lower_outer_product_update<detail::kRunTimeDepth, true>(
            source->data() + (source_row + r0) * source->outerStride(), static_cast<int>(source->outerStride()), cols,
            H_.data(), static_cast<int>(H_.outerStride()), std::min(detail::kMaxOuterProductDepth, active - r0));
      first = last + 1;
    }
    if (distance_rows_per_node_ > 0) {
      H_(num_variables, num_variables) = settings_.distance_constraints.violation_weight;
      distance_rows();
    }
  }

  /// False only if coupling row `row` has a zero Jacobian in p and in every
  /// agent's pose, so that its condensed row is zero too.
  static bool coupling_jacobian_nonzero(const Workspace& w, int row) {
    bool nonzero = !w.coupling_p.row(row).isZero(0.0);
    TeamT::for_each_agent([&](auto I) { nonzero = nonzero || !std::get<I>(w.agents).coupling_z.row(row).isZero(0.0); });
    return nonzero;
  }

  template <int I>
  static Vec3<double> position(const State& x) {
    return x.template segment<3>(TeamT::template x_offset<I> + Agent<I>::ip);
  }

  /// Rows of the hard distance constraints linearised at the plan: row (k, c) is
  /// nᵀ Γ_a,p(k, ·) - nᵀ Γ_b,p(k, ·) for a pair, nᵀ Γ_a,p(k, ·) for an obstacle.
  void distance_rows() {
    Workspace& w = *ws_;
    auto rows = A_.bottomRows(N * distance_rows_per_node_);
    rows.setZero();
    rows.col(num_variables).setOnes();  // every row softened by the one slack s
    for (int k = 1; k <= N; ++k) {
      const int row0 = (k - 1) * distance_rows_per_node_;
      int c = 0;
      auto add_agent = [&](auto I, int row, const Vec3<double>& n) {
        using A = Agent<I>;
        constexpr int off = TeamT::template u_offset<I>;
        const auto& a = std::get<I>(w.agents);
        for (int j = 0; j < k; ++j)
          rows.template block<1, A::nu>(row, j * nu + off).noalias() +=
              n.transpose() * a.condensing.gamma(k, j).template middleRows<3>(A::ip);
      };
      TeamT::for_each_agent([&](auto I) {
        TeamT::for_each_agent([&](auto J) {
          if constexpr (J > I) {
            DistanceLinearization& lin = distance_lin_[static_cast<std::size_t>(row0 + c)];
            lin = linearize_distance(position<I>(w.x[k]), position<J>(w.x[k]));
            add_agent(I, row0 + c, lin.normal);
            add_agent(J, row0 + c, Vec3<double>(-lin.normal));
            ++c;
          }
        });
      });
      TeamT::for_each_agent([&](auto I) {
        for (int o = 0; o < settings_.max_obstacles; ++o, ++c) {
          DistanceLinearization& lin = distance_lin_[static_cast<std::size_t>(row0 + c)];
          lin = linearize_distance(position<I>(w.x[k]), obstacles_[static_cast<std::size_t>(o)].center);
          if (o < num_obstacles_) add_agent(I, row0 + c, lin.normal);
        }
      });
    }
  }

  /// Lower bounds of the distance rows for the measured x0 (along the zero-input
  /// prediction z): d_req - d - nᵀ(z_a - z_b), with d_req = d_min, or for agents
  /// already closer the recovery ramp (DistanceConstraintSettings): demanding
  /// d_min at once from inside makes the QP plan bang-bang separations that
  /// overshoot by metres. A row that asks more than the rate bounds can give is
  /// relaxed to half the most they can give (never below 0, "no closer than the
  /// current prediction"). Whatever remains infeasible goes into the slack.
  /// Returns whether any row was relaxed.
  bool distance_bounds() {
    Workspace& w = *ws_;
    constexpr double inf = std::numeric_limits<double>::infinity();
    const int first = num_force_rows;
    const DistanceConstraintSettings& dc = settings_.distance_constraints;
    auto z_position = [&](auto I, int k) {
      return Vec3<double>(std::get<I>(w.agents).z[k].template segment<3>(Agent<I>::ip));
    };
    auto measured = [&](auto I) { return Vec3<double>(position<I>(w.x[0]) + z_position(I, 0)); };
    // What node k may ask: the full distance, or from inside it the current gap
    // opened from rest with the recovery acceleration up to the recovery speed.
    const double ramp_time = dc.recovery_speed / dc.recovery_acceleration;
    auto required = [&](double full, double now, int k) {
      const double t = k * h_;
      const double opened = t < ramp_time ? 0.5 * dc.recovery_acceleration * t * t
                                          : dc.recovery_speed * (t - 0.5 * ramp_time);
      return now >= full ? full : std::min(full, now + opened);
    };
    for (int k = 1; k <= N; ++k) {
      const int row0 = (k - 1) * distance_rows_per_node_;
      int c = 0;
      TeamT::for_each_agent([&](auto I) {
        TeamT::for_each_agent([&](auto J) {
          if constexpr (J > I) {
            const DistanceLinearization& lin = distance_lin_[static_cast<std::size_t>(row0 + c)];
            const double gap = required(dc.agent_distance, (measured(I) - measured(J)).norm(), k);
            lbA_(first + row0 + c) = gap - lin.distance - lin.normal.dot(z_position(I, k) - z_position(J, k));
            ++c;
          }
        });
      });
      TeamT::for_each_agent([&](auto I) {
        for (int o = 0; o < settings_.max_obstacles; ++o, ++c) {
          const DistanceLinearization& lin = distance_lin_[static_cast<std::size_t>(row0 + c)];
          if (o >= num_obstacles_) {
            lbA_(first + row0 + c) = -inf;
            continue;
          }
          const SphereObstacle& obstacle = obstacles_[static_cast<std::size_t>(o)];
          const double gap = required(obstacle.radius + dc.obstacle_margin, (measured(I) - obstacle.center).norm(), k);
          lbA_(first + row0 + c) = gap - lin.distance - lin.normal.dot(z_position(I, k));
        }
      });
    }
    bool relaxed = false;
    for (int r = first; r < A_.rows(); ++r) {
      ubA_(r) = inf;
      if (!std::isfinite(lbA_(r))) continue;
      // Range of the row over the box lb ≤ Δu ≤ ub (without the slack).
      const auto row = A_.row(r).head(num_variables);
      const double reach_hi =
          row.cwiseMax(0.0).dot(ub_.head(num_variables)) + row.cwiseMin(0.0).dot(lb_.head(num_variables));
      if (lbA_(r) > reach_hi) {
        lbA_(r) = std::max(0.0, 0.5 * reach_hi);
        relaxed = true;
      }
    }
    return relaxed;
  }

  template <int I>
  using Blocks = typename Step::template Blocks<I>;

  /// One block of the linearisation at every node, indexed like an array
  /// (condense.hpp's recursions take any such `[k]`): the blocks stay where the
  /// coupled step wrote them.
  template <class Get>
  struct NodeView {
    const std::array<typename Step::Result, N>* nodes;
    Get get;
    decltype(auto) operator[](int k) const { return get((*nodes)[static_cast<std::size_t>(k)]); }
  };
  /// Agent I's block `member` (&Blocks<I>::A_x, ...) at every node.
  template <int I, class Block>
  static auto node_blocks(const Workspace& w, Block Blocks<I>::*member) {
    const auto get = [member](const typename Step::Result& r) -> const Block& { return std::get<I>(r.agents).*member; };
    return NodeView<decltype(get)>{&w.nodes, get};
  }
  /// ∂p+/∂p at every node.
  static auto covariance_blocks(const Workspace& w) {
    const auto get = [](const typename Step::Result& r) -> const Mat<double, np, np>& { return r.P_p; };
    return NodeView<decltype(get)>{&w.nodes, get};
  }

  /// P_z v_pose: the covariance change from agent I's end-pose change, the pose
  /// rows (p, q) of its state change v.
  template <int I>
  static Vec<double, np> pose_to_covariance(const Mat<double, np, 7>& P_z, const Vec<double, Agent<I>::nx>& v) {
    Vec<double, np> out;
    out.noalias() = P_z.template leftCols<3>() * v.template segment<3>(Agent<I>::ip);
    out.noalias() += P_z.template rightCols<4>() * v.template segment<4>(Agent<I>::iq);
    return out;
  }

  /// g(Δx0) and the bounds, for the measured x0: propagates the zero-input
  /// prediction z (initial change plus the multiple-shooting gaps) and the cost
  /// slopes along it.
  bool build_gradient_and_bounds(const State& x0, const Vec<double, np>& p0) {
    Workspace& w = *ws_;
    bool relaxed = false;
    w.zp[0] = p0 - w.p[0];
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      auto& a = std::get<I>(w.agents);
      a.z[0] = (x0 - w.x[0]).template segment<A::nx>(TeamT::template x_offset<I>);
    });
    for (int k = 0; k < N; ++k) {
      const auto& node = w.nodes[static_cast<std::size_t>(k)];
      w.zp[k + 1].noalias() = node.P_p * w.zp[k];
      w.zp[k + 1] += w.p_defect[k];
      TeamT::for_each_agent([&](auto I) {
        auto& a = std::get<I>(w.agents);
        const auto& b = std::get<I>(node.agents);
        a.z[k + 1].noalias() = b.A_x * a.z[k];
        w.zp[k + 1].noalias() += pose_to_covariance<I>(b.P_z, a.z[k + 1]);  // ∂p+/∂x z = P_z (A_x z)_pose
        a.z[k + 1] += a.defect[k];
      });
    }
    g_.setZero();
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      constexpr int off = TeamT::template u_offset<I>;
      auto& a = std::get<I>(w.agents);
      for (int k = 0; k <= N; ++k) {
        a.slope[k] = a.q[k];
        a.slope[k].noalias() += a.Q[k] * a.z[k];
      }
      a.condensing.add_gradient(node_blocks<I>(w, &Blocks<I>::A_x), node_blocks<I>(w, &Blocks<I>::B_u), a.slope, nu,
                                off, g_);
      const double wu = a.sqrt_input_weight * a.sqrt_input_weight;
      for (int j = 0; j < N; ++j)
        g_.template segment<A::nu>(j * nu + off) += wu * w.u[j].template segment<A::nu>(off);
    });
    for (int k = 1; k <= N; ++k) {
      const int row0 = k * rows_per_node_;
      update_coupling_residual(k);
      g_.head(k * nu).noalias() +=
          coupling_rows_.middleRows(row0, rows_per_node_).leftCols(k * nu).transpose() * coupling_now_;
    }
    // Simple bounds on Δu, force rows relaxed to what the rate bounds can reach.
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      constexpr int au = A::nu;
      constexpr int off = TeamT::template u_offset<I>;
      const auto& a = std::get<I>(w.agents);
      for (int j = 0; j < N; ++j) {
        lb_.template segment<au>(j * nu + off) = a.rate_min - w.u[j].template segment<au>(off);
        ub_.template segment<au>(j * nu + off) = a.rate_max - w.u[j].template segment<au>(off);
      }
      Vec<double, au> reach_lo = Vec<double, au>::Zero(), reach_hi = Vec<double, au>::Zero();
      for (int k = 1; k <= N; ++k) {
        reach_lo += h_ * lb_.template segment<au>((k - 1) * nu + off);
        reach_hi += h_ * ub_.template segment<au>((k - 1) * nu + off);
        const Vec<double, au> gamma = w.x[k].template segment<au>(TeamT::template x_offset<I> + A::ig) +
                                      a.z[k].template segment<au>(A::ig);
        for (int r = 0; r < au; ++r) {
          // γ_k = gamma + Δγ_k with Δγ_k ∈ h Σ_{j<k} [lb_j, ub_j]; keep the row feasible.
          double lo = a.gamma_min(r) - gamma(r);
          double hi = a.gamma_max(r) - gamma(r);
          // An unreachable side moves to 5 % inside the reachable band, not onto its
          // edge, which would make the row coincide with all rate bounds at once.
          const double margin = 0.05 * (reach_hi(r) - reach_lo(r));
          if (lo > reach_hi(r)) {
            lo = reach_hi(r) - margin;
            relaxed = true;
          }
          if (hi < reach_lo(r)) {
            hi = reach_lo(r) + margin;
            relaxed = true;
          }
          hi = std::max(hi, lo);
          lbA_((k - 1) * nu + off + r) = lo;
          ubA_((k - 1) * nu + off + r) = hi;
        }
      }
    });
    if (qp_variables_ > num_variables) {  // the distance rows' slack s ≥ 0 at cost ρs + ½ρs²
      g_(num_variables) = settings_.distance_constraints.violation_weight;
      lb_(num_variables) = 0;
      ub_(num_variables) = std::numeric_limits<double>::infinity();
    }
    return relaxed;
  }

  /// coupling_now_ = linearised coupling residual at node k along the zero-input prediction.
  void update_coupling_residual(int k) {
    Workspace& w = *ws_;
    const int row0 = k * rows_per_node_;
    auto& c = coupling_now_;
    c = w.coupling_r.segment(row0, rows_per_node_);
    c.noalias() += w.coupling_p.middleRows(row0, rows_per_node_) * w.zp[k];
    TeamT::for_each_agent([&](auto I) {
      auto& a = std::get<I>(w.agents);
      using A = Agent<I>;
      const auto Jz = a.coupling_z.middleRows(row0, rows_per_node_);
      c.noalias() += Jz.template leftCols<3>() * a.z[k].template segment<3>(A::ip);
      c.noalias() += Jz.template rightCols<4>() * a.z[k].template segment<4>(A::iq);
    });
  }

  /// Full step: u += Δu and agent states x += Δx from the linear rollout
  /// Δx_k+1 = A Δx_k + B Δu_k + d_k. The covariance is not stepped linearly (that
  /// can leave the positive definite cone): it is re-simulated along the new
  /// agent trajectory from the measured P0, so its nodes stay SPD and gap-free.
  bool apply_step(const State& x0, const Vec<double, np>& p0) {
    Workspace& w = *ws_;
    TeamT::for_each_agent([&](auto I) {
      auto& a = std::get<I>(w.agents);
      a.dx[0] = a.z[0];
    });
    // The linearised covariance change too: only as the guess of the implicit
    // steps in resimulate_covariance, which then need fewer Newton iterations.
    // A guess that is not positive definite is not taken: Newton-Kleinman
    // converges to the filter's root only from positive definite guesses.
    Vec<double, np> dp = w.zp[0];
    for (int k = 0; k < N; ++k) {
      Vec<double, np> dp_next = w.p_defect[k];
      const auto& node = w.nodes[static_cast<std::size_t>(k)];
      dp_next.noalias() += node.P_p * dp;
      TeamT::for_each_agent([&](auto I) {
        using A = Agent<I>;
        constexpr int off = TeamT::template u_offset<I>;
        auto& a = std::get<I>(w.agents);
        const Vec<double, A::nu> du = du_.template segment<A::nu>(k * nu + off);
        const auto& b = std::get<I>(node.agents);
        a.dx[k + 1].noalias() = b.A_x * a.dx[k];
        dp_next.noalias() += pose_to_covariance<I>(b.P_z, a.dx[k + 1]);  // ∂p+/∂x dx = P_z (A_x dx)_pose
        dp_next.noalias() += b.P_u * du;
        a.dx[k + 1].noalias() += b.B_u * du;
        a.dx[k + 1] += a.defect[k];
      });
      dp = dp_next;
      const Vec<double, np> guess = w.p[k + 1] + dp;
      if (positive_definite(Covariance::template unpack<double>(guess))) w.p[k + 1] = guess;
    }
    bool ok = true;
    for (int k = 0; k <= N; ++k) {
      TeamT::for_each_agent([&](auto I) {
        using A = Agent<I>;
        w.x[k].template segment<A::nx>(TeamT::template x_offset<I>) += std::get<I>(w.agents).dx[k];
      });
      if (k < N) w.u[k] += du_.template segment<nu>(k * nu);
      ok = ok && w.x[k].allFinite();
    }
    w.x[0] = x0;
    normalize_quaternions();
    return ok && resimulate_covariance(p0);
  }

  /// p_0 = p0, p_k+1 = backward-Euler step with the information at the planned x_k+1.
  bool resimulate_covariance(const Vec<double, np>& p0) {
    Workspace& w = *ws_;
    w.p[0] = p0;
    CovarianceStep<Target> cov;
    for (int k = 0; k < N; ++k) {
      Mat3<double> W = Mat3<double>::Zero();
      TeamT::for_each_agent([&](auto I) {
        using A = Agent<I>;
        const auto xa = w.x[k + 1].template segment<A::nx>(TeamT::template x_offset<I>);
        W += team_.cameras[I].template information<double>(xa.template segment<3>(A::ip), xa.template segment<4>(A::iq),
                                                           target_.col(k + 1));
      });
      cov.solve(covariance_, w.p[k], W, h_, &w.p[k + 1], /*derivatives=*/false);
      if (!cov.converged) return false;
      w.p[k + 1] = cov.p_next;
    }
    return true;
  }

  /// True if the applied step Δu meets every rotor-force row of the QP to
  /// settings().plan_force_tolerance. Row (k, agent, r) is Σ_{j<k} h Δu_j,r: its
  /// non-zeros are the agent's column r of the earlier nodes, so this costs
  /// N²·nu/2 multiply-adds, not a pass over A.
  bool force_rows_hold() const {
    bool hold = true;
    const double tol = settings_.plan_force_tolerance;
    TeamT::for_each_agent([&](auto I) {
      constexpr int off = TeamT::template u_offset<I>;
      for (int k = 1; k <= N; ++k) {
        for (int r = 0; r < Agent<I>::nu; ++r) {
          const int row = (k - 1) * nu + off + r;
          double value = 0;
          for (int j = 0; j < k; ++j) value += A_(row, j * nu + off + r) * du_(j * nu + off + r);
          hold = hold && value >= lbA_(row) - tol && value <= ubA_(row) + tol;
        }
      }
    });
    return hold;
  }

  /// u_0 and the force command from the plan's first input, clipped to the bounds.
  void set_commands_from_plan(const State& x0) {
    commands_from(x0, ws_->u[0]);
  }

  void commands_from(const State& x0, const Input& u0) {
    TeamT::for_each_agent([&](auto I) {
      using A = Agent<I>;
      constexpr int au = A::nu;
      constexpr int off = TeamT::template u_offset<I>;
      const auto& a = std::get<I>(ws_->agents);
      Vec<double, au> gamma = x0.template segment<au>(TeamT::template x_offset<I> + A::ig);
      if (!gamma.allFinite()) gamma = a.hover;
      // Clip the force first, then take the rate that reaches it, so that
      // force = γ0 + τ·rate whenever γ0 is within its bounds; only a γ0 outside
      // them by more than τ·rate_max leaves the (bounded) force unreachable.
      const Vec<double, au> rate = u0.template segment<au>(off).cwiseMax(a.rate_min).cwiseMin(a.rate_max);
      const Vec<double, au> force = (gamma + tau_ * rate).cwiseMax(a.gamma_min).cwiseMin(a.gamma_max);
      rate_command_.template segment<au>(off) = ((force - gamma) / tau_).cwiseMax(a.rate_min).cwiseMin(a.rate_max);
      force_command_.template segment<au>(off) = force;
    });
  }

  /// Rejected input: the fallback, and the plan advances by one period at the
  /// next preparation as after a solved step, so that a run of rejected calls
  /// follows the stored plan instead of repeating one input.
  NmpcResult reject(const State& x0, NmpcStatus status, NmpcResult result, Clock::time_point t0) {
    pending_shift_ = initialized_;
    return fallback(x0, status, result, t0);
  }

  /// The documented fallback: the shifted previous plan's first input if a plan
  /// exists, else the rates that move the rotor forces towards hover, clipped.
  NmpcResult fallback(const State& x0, NmpcStatus status, NmpcResult result, Clock::time_point t0) {
    result.status = status;
    if (initialized_ && ws_->u[0].allFinite()) {
      result.source = InputSource::ShiftedPlan;
      commands_from(x0, ws_->u[0]);
    } else {
      result.source = InputSource::Hover;
      Input u = Input::Zero();
      TeamT::for_each_agent([&](auto I) {
        using A = Agent<I>;
        constexpr int off = TeamT::template u_offset<I>;
        const auto& a = std::get<I>(ws_->agents);
        const Vec<double, A::nu> gamma = x0.template segment<A::nu>(TeamT::template x_offset<I> + A::ig);
        if (gamma.allFinite()) u.template segment<A::nu>(off) = (a.hover - gamma) / tau_;
      });
      commands_from(x0, u);
    }
    result.feedback_us = micros(t0);
    return result;
  }

  TeamT team_;
  Covariance covariance_;
  NmpcSettings settings_;
  double h_;
  double tau_;
  int rows_per_node_;
  int distance_rows_per_node_;        // hard distance rows per node (0: constraints off)
  std::unique_ptr<Workspace> ws_;
  int qp_variables_;                  // Δu, plus the distance rows' slack when they are on
  ActiveSetQp<> qp_;
  TargetPrediction target_;
  bool target_valid_ = true;  // false after a rejected prediction, until a valid one
  std::vector<SphereObstacle> obstacles_;
  std::vector<DistanceLinearization> distance_lin_;  // per distance row, at the plan
  int num_obstacles_ = 0;
  // Row-major, so that a group of rows is, transposed, the column-major factor
  // of H's rank update (detail::lower_outer_product_update).
  using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajorMatrix coupling_rows_;  // condensed: wrt Δu
  RowMajorMatrix active_rows_;    // a group of nodes' non-zero coupling rows, gathered for the update of H
  std::vector<int> active_index_;  // their rows in coupling_rows_
  // Nodes per rank update of H (see condense()), measured at N = 20 with
  // -O3 -march=native: per node was 3 % slower than five for one and for four
  // agents; twenty tied with five for one agent and was 50 % slower for four;
  // four tied with five, ten was 4 % slower for four agents.
  static constexpr int kRankUpdateNodes = 5;
  Eigen::VectorXd coupling_now_ = Eigen::VectorXd::Zero(rows_per_node_);
  Eigen::MatrixXd H_, A_;
  Eigen::VectorXd g_, lb_, ub_, lbA_, ubA_, du_;
  Input rate_command_, force_command_;
  NmpcCost cost_{};
  double last_prepare_us_ = 0, last_linearize_us_ = 0, last_condense_us_ = 0;
  bool initialized_ = false;
  bool force_rows_built_ = false;
  bool matrices_loaded_ = false;
  bool rows_in_qp_ = false;  // the QP holds the current A_ (see linearize_and_condense)
  bool prepared_ = false;
  bool pending_shift_ = false;
};

// The entry points are defined outside the class, so that they are not inline:
// a translation unit that declares `extern template class TrackingNmpc<...>;`
// then compiles none of the solver and links the instantiation made elsewhere
// (README, Build time).

template <class TeamT, TargetMotionModel Target, int N>
TrackingNmpc<TeamT, Target, N>::TrackingNmpc(TeamT team, Target target, const NmpcSettings& settings)
    : team_(std::move(team)), covariance_{target}, settings_(checked(settings)),
      h_(settings.horizon / N),
      tau_(settings.control_period > 0 ? settings.control_period : settings.horizon / N),
      rows_per_node_(perception_rows() + K * (K - 1) / 2 + K * settings.max_obstacles),
      distance_rows_per_node_(settings.distance_constraints.enabled ? K * (K - 1) / 2 + K * settings.max_obstacles
                                                                    : 0),
      ws_(std::make_unique<Workspace>()),
      qp_variables_(num_variables + (distance_rows_per_node_ > 0 ? 1 : 0)),
      qp_(qp_variables_, num_force_rows + N * distance_rows_per_node_, settings.qp) {
  prepare_workspace(*ws_);
  coupling_rows_.setZero((N + 1) * rows_per_node_, num_variables);
  active_rows_.setZero(kRankUpdateNodes * rows_per_node_, num_variables);
  active_index_.assign(static_cast<std::size_t>(kRankUpdateNodes * rows_per_node_), 0);
  obstacles_.assign(static_cast<std::size_t>(settings.max_obstacles), SphereObstacle{});
  H_.setZero(qp_variables_, qp_variables_);
  g_.setZero(qp_variables_);
  A_.setZero(num_force_rows + N * distance_rows_per_node_, qp_variables_);
  distance_lin_.assign(static_cast<std::size_t>(N * distance_rows_per_node_), DistanceLinearization{});
  lb_.setZero(qp_variables_);
  ub_.setZero(qp_variables_);
  lbA_.setZero(A_.rows());
  ubA_.setZero(A_.rows());
  du_.setZero(num_variables);
  TeamT::for_each_agent([&](auto I) {
    using A = Agent<I>;
    auto& a = std::get<I>(ws_->agents);
    const auto& agent = team_.template agent<I>();
    a.hover = agent.hover_forces();
    a.gamma_min = agent.params.gamma_min;
    a.gamma_max = agent.params.gamma_max;
    a.rate_min = agent.params.rate_min;
    a.rate_max = agent.params.rate_max;
    a.sqrt_weights = ReferenceWeights{}.stacked().cwiseSqrt();
    a.sqrt_input_weight = std::sqrt(ReferenceWeights{}.input);
    for (auto& ref : a.reference) ref = AgentReference{};
    (void)sizeof(A);
  });
  target_.setZero();
  rate_command_.setZero();
  force_command_.setZero();
}

template <class TeamT, TargetMotionModel Target, int N>
NmpcStatus TrackingNmpc<TeamT, Target, N>::prepare() noexcept {
  const auto t0 = Clock::now();
  if (!initialized_) return NmpcStatus::Ok;
  if (pending_shift_) {
    shift();
    pending_shift_ = false;
  }
  const NmpcStatus s = linearize_and_condense();
  last_prepare_us_ = micros(t0);
  return s;
}

template <class TeamT, TargetMotionModel Target, int N>
NmpcResult TrackingNmpc<TeamT, Target, N>::feedback(const State& x0_in, const CovarianceMatrix& P0) noexcept {
  const auto t0 = Clock::now();
  NmpcResult result;
  result.prepare_us = last_prepare_us_;
  result.linearize_us = last_linearize_us_;
  result.condense_us = last_condense_us_;
  State x0 = x0_in;
  const NmpcStatus input_status = validate_input(x0, P0);
  if (input_status != NmpcStatus::Ok) return reject(x0_in, input_status, result, t0);
  const Vec<double, np> p0 = Covariance::pack(P0);

  if (!initialized_) {
    initialize(x0, p0);
    const auto tp = Clock::now();
    if (linearize_and_condense() != NmpcStatus::Ok) {
      initialized_ = false;
      return fallback(x0_in, NmpcStatus::NumericalFailure, result, t0);
    }
    result.prepare_us = micros(tp);
    result.linearize_us = last_linearize_us_;
    result.condense_us = last_condense_us_;
  } else if (!prepared_) {
    if (linearize_and_condense() != NmpcStatus::Ok) {
      initialized_ = false;
      return fallback(x0_in, NmpcStatus::NumericalFailure, result, t0);
    }
  }

  result.cost = cost_;
  for (int it = 0; it < settings_.sqp_iterations; ++it) {
    if (it > 0 && linearize_and_condense() != NmpcStatus::Ok) {
      initialized_ = false;
      return fallback(x0_in, NmpcStatus::NumericalFailure, result, t0);
    }
    const auto tq = Clock::now();
    result.bounds_relaxed = build_gradient_and_bounds(x0, p0) || result.bounds_relaxed;
    if (distance_rows_per_node_ > 0) result.distance_relaxed = distance_bounds() || result.distance_relaxed;
    auto solve_qp = [&] {
      return matrices_loaded_ ? qp_.resolve_same_matrices(g_, lb_, ub_, lbA_, ubA_)
                              : qp_.solve(H_, g_, A_, lb_, ub_, lbA_, ubA_);
    };
    QpInfo info = solve_qp();
    if (info.status == QpStatus::Infeasible && distance_rows_per_node_ > 0) {
      lbA_.tail(N * distance_rows_per_node_).setConstant(-std::numeric_limits<double>::infinity());
      const int first_iterations = info.iterations;
      info = solve_qp();
      info.iterations += first_iterations;
      result.distance_dropped = true;
    }
    result.qp_us += micros(tq);
    result.qp_iterations += info.iterations;
    result.qp_status = info.status;
    result.sqp_iterations = it + 1;
    const bool usable = (info.status == QpStatus::Solved || info.status == QpStatus::MaxIterations) &&
                        qp_.solution().allFinite();
    if (!usable) {
      // The plan that gave this QP is not trusted again: the fallback uses its
      // shifted input once, and the next call starts from a forward simulation.
      const NmpcResult out = fallback(x0_in, NmpcStatus::QpFailed, result, t0);
      reset();
      return out;
    }
    du_ = qp_.solution().head(num_variables).cwiseMax(lb_.head(num_variables)).cwiseMin(ub_.head(num_variables));
    if (qp_variables_ > num_variables) result.distance_violation = std::max(0.0, qp_.solution()(num_variables));
    result.step_norm = du_.norm();
    if (!apply_step(x0, p0)) {
      initialized_ = false;
      qp_.reset();
      matrices_loaded_ = false;
      return fallback(x0_in, NmpcStatus::NumericalFailure, result, t0);
    }
    result.cost = cost_;
    if (info.status == QpStatus::MaxIterations) result.status = NmpcStatus::QpIterationLimit;
    else if (!force_rows_hold()) result.status = NmpcStatus::QpInaccurate;
    prepared_ = false;
  }
  set_commands_from_plan(x0);
  result.source = InputSource::Plan;
  pending_shift_ = true;
  result.feedback_us = micros(t0);
  return result;
}

template <class TeamT, TargetMotionModel Target, int N>
NmpcResult TrackingNmpc<TeamT, Target, N>::step(const State& x0, const CovarianceMatrix& P0) noexcept {
  // Input first: bad input is not worth a linearisation. The plan still moves
  // on by one period, so that consecutive rejected calls follow it.
  State x = x0;
  const NmpcStatus input_status = validate_input(x, P0);
  if (input_status != NmpcStatus::Ok) {
    const auto t0 = Clock::now();
    if (initialized_ && pending_shift_) {
      shift();
      prepared_ = false;
    }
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
  auto scratch = std::make_unique<Workspace>();  // diagnostic: allocates
  Workspace& w = *scratch;
  prepare_workspace(w);
  w.x[0] = x0;
  w.p[0] = Covariance::pack(P0);
  w.u = inputs;
  for (int k = 0; k < N; ++k) {
    Step::step(team_, covariance_, w.x[k], w.u[k], w.p[k], target_.col(k + 1), h_, w.step);
    TeamT::for_each_agent([&](auto I) {
      w.x[k + 1].template segment<Agent<I>::nx>(TeamT::template x_offset<I>) = std::get<I>(w.step.agents).x_next;
    });
    w.p[k + 1] = w.step.p_next;
  }
  node_costs(w);
  return current_cost(w);
}

}  // namespace cotrack
