#pragma once
// The cooperative tracking problem (thesis sections 4.3-4.5) in multiple-shooting
// form, as the real-time iteration (solve/rti_driver.hpp) sees it: a plan that it
// can initialise, shift, linearise and condense into a dense QP in Δu, and a QP
// solution it can apply. Its parts:
//   plan.hpp             forward simulation, shift, covariance re-simulation
//   reference_cost.hpp   each agent's reference residual (Gauss-Newton pieces)
//   perception_cost.hpp  tr P / det P / tr R rows on the embedded covariance
//   avoidance_cost.hpp   soft inter-agent and obstacle hinges
//   lost_target_pull.hpp an agent's pull back over a target it has lost
//   coupling_rows.hpp    condensing of the perception and avoidance rows
//   force_rows.hpp       rotor force rows and rate bounds
//   distance_rows.hpp    hard minimum-distance rows with their slack
//   fov_rows.hpp         hard field-of-view rows with their slack
// The target's predicted positions at the nodes are a parameter; P at node 0 is
// the filter's covariance (Measurement::p0).

#include <cmath>
#include <limits>
#include <memory>
#include <tuple>
#include <utility>

#include "cotrack/math/fixed_cholesky.hpp"
#include "cotrack/nmpc/result.hpp"
#include "cotrack/nmpc/settings.hpp"
#include "cotrack/ocp/tracking/avoidance_cost.hpp"
#include "cotrack/ocp/tracking/coupling_rows.hpp"
#include "cotrack/ocp/tracking/distance_rows.hpp"
#include "cotrack/ocp/tracking/force_rows.hpp"
#include "cotrack/ocp/tracking/fov_rows.hpp"
#include "cotrack/ocp/tracking/lost_target_pull.hpp"
#include "cotrack/ocp/tracking/perception_cost.hpp"
#include "cotrack/ocp/tracking/plan.hpp"
#include "cotrack/ocp/tracking/reference_cost.hpp"
#include "cotrack/ocp/tracking/workspace.hpp"

namespace cotrack::tracking {

/// The tracking problem of team TeamT observing a target with motion model
/// Target over N shooting intervals: plan, linearisation and condensed QP data.
/// Storage is allocated at construction; no member used in the control step
/// allocates or throws.
template <class TeamT, TargetMotionModel Target, int N>
class TrackingProblem {
 public:
  using L = Layout<TeamT, Target, N>;
  using Covariance = typename L::Covariance;
  using State = typename L::State;
  using Input = typename L::Input;
  using Packed = typename L::Packed;
  using TargetPrediction = typename L::TargetPrediction;
  using Cost = NmpcCost;
  static constexpr int K = L::K, nu = L::nu, np = L::np, num_variables = L::num_variables;

  /// What a feedback starts from: the measured team state (quaternions
  /// normalised) and the filter's covariance, packed.
  struct Measurement {
    State x0;
    Packed p0;
  };

  /// What building the QP had to relax since clear_relaxations().
  struct Relaxations {
    bool bounds = false;            ///< a force row out of reach (NmpcResult::bounds_relaxed)
    bool distance = false;          ///< a distance row out of reach (NmpcResult::distance_relaxed)
    double distance_violation = 0;  ///< the slack of the last applied step [m]
    bool fov = false;               ///< a field-of-view row out of reach (NmpcResult::fov_relaxed)
    double fov_violation = 0;       ///< the field-of-view slack of the last applied step [cos α]
  };

  /// Allocates all storage; `settings` must be valid (NmpcSettings::validate).
  TrackingProblem(TeamT team, Target target, const NmpcSettings& settings)
      : team_(std::move(team)), covariance_{target}, settings_(settings), h_(settings.horizon / N),
        tau_(settings.control_period > 0 ? settings.control_period : settings.horizon / N), limits_(team_),
        obstacles_(settings.max_obstacles),
        distance_(settings.distance_constraints.enabled, settings.max_obstacles, L::num_force_rows, num_variables),
        fov_(settings.fov_constraints, L::num_force_rows + distance_.rows(),
             num_variables + (distance_.per_node() > 0 ? 1 : 0)),
        rows_per_node_(L::perception_rows + K * (K - 1) / 2 + K * settings.max_obstacles), coupling_(rows_per_node_),
        ws_(std::make_unique<Workspace<L>>()),
        qp_variables_(num_variables + (distance_.per_node() > 0 ? 1 : 0) + (fov_.per_node() > 0 ? 1 : 0)) {
    ws_->size_coupling(rows_per_node_);
    H_.setZero(qp_variables_, qp_variables_);
    g_.setZero(qp_variables_);
    A_.setZero(L::num_force_rows + distance_.rows() + fov_.rows(), qp_variables_);
    lb_.setZero(qp_variables_);
    ub_.setZero(qp_variables_);
    lbA_.setZero(A_.rows());
    ubA_.setZero(A_.rows());
    du_.setZero(num_variables);
    TeamT::for_each_agent([&](auto I) {
      auto& a = std::get<I>(ws_->agents);
      a.sqrt_weights = ReferenceWeights{}.stacked().cwiseSqrt();
      a.sqrt_input_weight = std::sqrt(ReferenceWeights{}.input);
      for (auto& ref : a.reference) ref = AgentReference{};
    });
    target_.setZero();
  }

  // ---------------------------------------------------------------- set-up

  /// Calls f(agent work) for agent `index` (0..K-1).
  template <class F>
  void with_agent(int index, F&& f) {
    TeamT::for_each_agent([&](auto I) {
      if (I == index) f(std::get<I>(ws_->agents));
    });
  }
  /// Calls f(agent work) for agent `index` (0..K-1), read only.
  template <class F>
  void with_agent(int index, F&& f) const {
    TeamT::for_each_agent([&](auto I) {
      if (I == index) f(std::get<I>(ws_->agents));
    });
  }
  /// Calls f(agent model) for agent `index` (0..K-1), writable: its parameters
  /// enter the next linearisation.
  template <class F>
  void with_agent_model(int index, F&& f) {
    TeamT::for_each_agent([&](auto I) {
      if (I == index) f(team_.template agent<I>());
    });
  }
  /// Perception objective and weight (a weight < 0 or non-finite is ignored).
  void set_perception(PerceptionObjective objective, double weight) {
    settings_.perception = objective;
    if (weight >= 0 && std::isfinite(weight)) settings_.perception_weight = weight;
  }
  /// See ObstacleSet::set.
  bool set_obstacles(const SphereObstacle* obstacles, int count) { return obstacles_.set(obstacles, count); }
  /// Target positions at the N + 1 nodes (world [m]); the caller checks them.
  void set_target(const TargetPrediction& positions) { target_ = positions; }

  // ------------------------------------------------ the real-time iteration's interface

  /// First guess by forward simulation from the measurement, each rotor force
  /// ramped towards its hover force as fast as the rate bounds allow (held, u =
  /// 0, when it is there already, as at a start from hover): no
  /// multiple-shooting gaps. Holding the forces of a state caught mid-manoeuvre
  /// would hold its torque for the whole horizon, a spinning first guess.
  void initialize(const Measurement& m) {
    Workspace<L>& w = *ws_;
    w.x[0] = m.x0;
    w.p[0] = m.p0;
    for (int k = 0; k < N; ++k) {
      w.u[k] = rates_towards_hover(w.x[k]);
      L::Step::step(team_, covariance_, w.x[k], w.u[k], w.p[k], target_.col(k + 1), h_, w.step);
      TeamT::for_each_agent([&](auto I) {
        w.x[k + 1].template segment<L::template Agent<decltype(I)::value>::nx>(L::template x_offset<I>) =
            std::get<I>(w.step.agents).x_next;
      });
      w.p[k + 1] = w.step.p_next;
    }
  }
  /// Moves the plan forward by one control period τ.
  void shift() { shift_plan(team_, covariance_, target_, h_, tau_, *ws_); }

  /// Linearises every shooting interval (RK4 + exact sensitivities, agents and
  /// covariance together) and the costs at the nodes. False if an embedded
  /// covariance step did not converge.
  bool linearize() {
    Workspace<L>& w = *ws_;
    for (int k = 0; k < N; ++k) {
      auto& node = w.nodes[static_cast<std::size_t>(k)];
      L::Step::step(team_, covariance_, w.x[k], w.u[k], w.p[k], target_.col(k + 1), h_, node, &w.p[k + 1]);
      w.p_defect[k] = node.p_next - w.p[k + 1];
      TeamT::for_each_agent([&](auto I) {
        using A = typename L::template Agent<decltype(I)::value>;
        auto& a = std::get<I>(w.agents);
        const auto& b = std::get<I>(node.agents);
        a.defect[k] = b.x_next - w.x[k + 1].template segment<A::nx>(L::template x_offset<I>);
      });
      if (node.status != CovarianceStepStatus::Converged) return false;
    }
    node_costs(w);
    cost_ = current_cost(w);
    return true;
  }

  /// Condenses the linearisation into H (lower triangle) and the QP's rows.
  void condense() {
    Workspace<L>& w = *ws_;
    H_.setZero();
    TeamT::for_each_agent([&](auto I) {
      using A = typename L::template Agent<decltype(I)::value>;
      constexpr int au = A::nu;
      constexpr int off = L::template u_offset<I>;
      using B = typename L::template Blocks<decltype(I)::value>;
      auto& a = std::get<I>(w.agents);
      const auto A_x = node_blocks<L, I>(w, &B::A_x);
      const auto B_u = node_blocks<L, I>(w, &B::B_u);
      const auto P_z = node_blocks<L, I>(w, &B::P_z);
      const auto P_u = node_blocks<L, I>(w, &B::P_u);
      a.condensing.template sensitivities<A::ip, A::iq, A::ig>(A_x, B_u, P_z, P_u, covariance_blocks(w));
      a.condensing.template add_hessian<A::ig>(A_x, B_u, a.Q, nu, off, H_);
      const double wu = a.sqrt_input_weight * a.sqrt_input_weight;
      for (int j = 0; j < N; ++j)
        for (int r = 0; r < au; ++r) H_(j * nu + off + r, j * nu + off + r) += wu;
    });
    // Built once, from a finite linearisation: rows taken from a non-finite one
    // would stay in every later QP (fuzz/findings/nmpc_cold_step_poisons_rows).
    if (!force_rows_built_) {
      build_force_rows(w, A_);
      force_rows_built_ = std::isfinite(A_.topRows(L::num_force_rows).sum());
    }
    coupling_.condense(settings_, w, H_);
    if (distance_.per_node() > 0) {
      const int s = distance_.block().slack;
      H_(s, s) = settings_.distance_constraints.violation_weight;
      distance_.build(w, obstacles_, A_);
    }
    if (fov_.per_node() > 0) {
      const int s = fov_.block().slack;
      H_(s, s) = settings_.fov_constraints.violation_weight;
      fov_.build(w, team_, target_, A_);
    }
  }

  /// The condensed Hessian (lower triangle) and rows.
  const Eigen::MatrixXd& hessian() const { return H_; }
  const Eigen::MatrixXd& constraints() const { return A_; }
  /// True when the rows never change between linearisations (only force rows).
  bool constraint_rows_fixed() const { return distance_.per_node() == 0 && fov_.per_node() == 0; }
  /// False if the linearisation produced non-finite numbers. A non-finite
  /// coupling row reaches H through the rank update, and a sum is non-finite if
  /// any term is: one pass instead of Eigen's allFinite.
  bool linearization_finite() const {
    return std::isfinite(H_.sum()) && ws_->coupling_r.allFinite() && std::isfinite(cost_.total());
  }

  /// g(Δx0) and the bounds for the measurement: propagates the zero-input
  /// prediction z (initial change plus the multiple-shooting gaps) and the cost
  /// slopes along it, then bounds the force, distance and field-of-view rows.
  void set_qp_vectors(const Measurement& m) {
    relaxations_.bounds = build_gradient_and_bounds(m) || relaxations_.bounds;
    if (distance_.per_node() > 0)
      relaxations_.distance =
          distance_.bounds(settings_.distance_constraints, *ws_, obstacles_, h_, A_, lb_, ub_, lbA_, ubA_) ||
          relaxations_.distance;
    if (fov_.per_node() > 0)
      relaxations_.fov =
          fov_.bounds(settings_.fov_constraints, *ws_, team_, target_, h_, A_, lb_, ub_, lbA_, ubA_) ||
          relaxations_.fov;
  }
  const Eigen::VectorXd& gradient() const { return g_; }
  const Eigen::VectorXd& lower_bounds() const { return lb_; }
  const Eigen::VectorXd& upper_bounds() const { return ub_; }
  const Eigen::VectorXd& row_lower_bounds() const { return lbA_; }
  const Eigen::VectorXd& row_upper_bounds() const { return ubA_; }

  /// Drops the soft (distance and field-of-view) rows after an infeasible QP;
  /// false if there are none.
  bool drop_soft_rows() {
    if (constraint_rows_fixed()) return false;
    distance_.block().drop(lbA_);
    fov_.block().drop(lbA_);
    return true;
  }
  /// Whether the problem has distance rows and field-of-view rows.
  bool has_distance_rows() const { return distance_.per_node() > 0; }
  bool has_fov_rows() const { return fov_.per_node() > 0; }
  /// Takes Δu from a QP solution, clipped to the simple bounds and, if it
  /// misses a force row by more than NmpcSettings::plan_force_tolerance (a
  /// capped QP's iterate, or a badly rounded one), moved onto the force rows
  /// (move_onto_force_rows). The distance and field-of-view slacks are the
  /// solution's, or, for a moved step, the least slack its rows need.
  void take_step(const Eigen::VectorXd& solution) {
    du_ = solution.head(num_variables).cwiseMax(lb_.head(num_variables)).cwiseMin(ub_.head(num_variables));
    force_rows_missed_ = !force_rows_hold<L>(A_, du_, lbA_, ubA_, settings_.plan_force_tolerance);
    if (force_rows_missed_) move_onto_force_rows<L>(lb_, ub_, lbA_, ubA_, h_, du_);
    const auto slack = [&](const SoftRowBlock& b) {
      return force_rows_missed_ ? b.least_slack(A_, du_, lbA_) : std::max(0.0, solution(b.slack));
    };
    if (distance_.per_node() > 0) relaxations_.distance_violation = slack(distance_.block());
    if (fov_.per_node() > 0) relaxations_.fov_violation = slack(fov_.block());
  }
  /// The last QP step Δu (node-major, then agents).
  const Eigen::VectorXd& last_step() const { return du_; }

  /// Full step: u += Δu and agent states x += Δx from the linear rollout
  /// Δx_k+1 = A Δx_k + B Δu_k + d_k. The covariance is not stepped linearly (that
  /// can leave the positive definite cone): it is re-simulated along the new
  /// agent trajectory from the measured P0, so its nodes stay SPD and gap-free.
  /// False if the new plan is not finite.
  bool apply_step(const Measurement& m) {
    Workspace<L>& w = *ws_;
    TeamT::for_each_agent([&](auto I) {
      auto& a = std::get<I>(w.agents);
      a.dx[0] = a.z[0];
    });
    // The linearised covariance change too: only as the guess of the implicit
    // steps in resimulate_covariance, which then need fewer Newton iterations.
    // A guess that is not positive definite is not taken: Newton-Kleinman
    // converges to the filter's root only from positive definite guesses.
    Packed dp = w.zp[0];
    for (int k = 0; k < N; ++k) {
      Packed dp_next = w.p_defect[k];
      const auto& node = w.nodes[static_cast<std::size_t>(k)];
      dp_next.noalias() += node.P_p * dp;
      TeamT::for_each_agent([&](auto I) {
        using A = typename L::template Agent<decltype(I)::value>;
        constexpr int off = L::template u_offset<I>;
        auto& a = std::get<I>(w.agents);
        const Vec<double, A::nu> du = du_.template segment<A::nu>(k * nu + off);
        const auto& b = std::get<I>(node.agents);
        a.dx[k + 1].noalias() = b.A_x * a.dx[k];
        dp_next.noalias() += pose_to_covariance<L, I>(b.P_z, a.dx[k + 1]);  // ∂p+/∂x dx = P_z (A_x dx)_pose
        dp_next.noalias() += b.P_u * du;
        a.dx[k + 1].noalias() += b.B_u * du;
        a.dx[k + 1] += a.defect[k];
      });
      dp = dp_next;
      const Packed guess = w.p[k + 1] + dp;
      if (is_positive_definite(Covariance::template unpack<double>(guess))) w.p[k + 1] = guess;
    }
    bool ok = true;
    for (int k = 0; k <= N; ++k) {
      TeamT::for_each_agent([&](auto I) {
        using A = typename L::template Agent<decltype(I)::value>;
        w.x[k].template segment<A::nx>(L::template x_offset<I>) += std::get<I>(w.agents).dx[k];
      });
      if (k < N) w.u[k] += du_.template segment<nu>(k * nu);
      ok = ok && w.x[k].allFinite();
    }
    w.x[0] = m.x0;
    normalize_quaternions(w);
    return ok && resimulate_covariance(team_, covariance_, target_, h_, m.p0, w);
  }

  /// True if the QP's step met every rotor-force row to
  /// NmpcSettings::plan_force_tolerance (before take_step moved it onto them).
  bool step_accurate() const { return !force_rows_missed_; }

  /// True if at every node every agent's body rate is within rate_limit
  /// [rad/s] and its speed within speed_limit [m/s] (NmpcSettings::plan_rate_limit).
  bool plan_within(double rate_limit, double speed_limit) const {
    bool ok = true;
    for (const State& x : ws_->x)
      TeamT::for_each_agent([&](auto I) {
        using A = typename L::template Agent<decltype(I)::value>;
        constexpr int off = L::template x_offset<I>;
        ok = ok && x.template segment<3>(off + A::iw).norm() <= rate_limit &&
             x.template segment<3>(off + A::iv).norm() <= speed_limit;
      });
    return ok;
  }

  /// Cost of the plan at the last linearisation.
  const NmpcCost& cost() const { return cost_; }
  /// Resets relaxations() (at the start of a feedback).
  void clear_relaxations() { relaxations_ = Relaxations{}; }
  const Relaxations& relaxations() const { return relaxations_; }

  // ------------------------------------------------------------------ inspection

  int num_qp_variables() const { return qp_variables_; }
  int num_qp_rows() const { return static_cast<int>(A_.rows()); }
  const TeamT& team() const { return team_; }
  const NmpcSettings& settings() const { return settings_; }
  const RotorLimits<TeamT>& limits() const { return limits_; }
  double interval() const { return h_; }
  double control_period() const { return tau_; }
  const std::array<State, N + 1>& planned_states() const { return ws_->x; }
  const std::array<Input, N>& planned_inputs() const { return ws_->u; }
  const Packed& planned_covariance(int k) const { return ws_->p[static_cast<std::size_t>(k)]; }

  /// Nonlinear objective of `inputs` from (x0, p0) by forward simulation (no
  /// gaps). Diagnostic and test oracle: allocates a scratch workspace.
  NmpcCost evaluate_cost(const State& x0, const Packed& p0, const std::array<Input, N>& inputs) const {
    auto scratch = std::make_unique<Workspace<L>>();
    Workspace<L>& w = *scratch;
    w.size_coupling(rows_per_node_);
    w.copy_references(*ws_);
    w.x[0] = x0;
    w.p[0] = p0;
    w.u = inputs;
    forward_simulate(team_, covariance_, target_, h_, w);
    node_costs(w);
    return current_cost(w);
  }

 private:
  /// Residuals and their Gauss-Newton pieces at every node of the plan in w. The
  /// reference term needs f and ∂f/∂x (accelerations); node N reuses u_{N-1},
  /// which the accelerations do not depend on (γ is state).
  void node_costs(Workspace<L>& w) const {
    // The lost-target pull's gates, fixed by node 0 (LostTargetPull).
    std::array<double, K> gate{};
    TeamT::for_each_agent([&](auto I) {
      using A = typename L::template Agent<decltype(I)::value>;
      const Vec<double, A::nx> x0 = w.x[0].template segment<A::nx>(L::template x_offset<I>);
      gate[I] = lost_target_gate(settings_.lost_target_pull, team_.cameras[I], x0.template segment<3>(A::ip),
                                 x0.template segment<4>(A::iq), target_.col(0));
    });
    for (int k = 0; k <= N; ++k) {
      TeamT::for_each_agent([&](auto I) {
        using A = typename L::template Agent<decltype(I)::value>;
        auto& a = std::get<I>(w.agents);
        const Vec<double, A::nx> xa = w.x[k].template segment<A::nx>(L::template x_offset<I>);
        const Vec<double, A::nu> ua = w.u[std::min(k, N - 1)].template segment<A::nu>(L::template u_offset<I>);
        w.reference_cost[k][I] = reference_residual<A>(a.reference[k], a.sqrt_weights, xa,
                                                       team_.template agent<I>().linearize(xa, ua), a.Q[k], a.q[k]);
        w.pull_cost[k][I] = add_lost_target_pull<A::ip, A::nx>(settings_.lost_target_pull, gate[I],
                                                               xa.template segment<3>(A::ip), target_.col(k), a.Q[k],
                                                               a.q[k]);
        if (settings_.perception == PerceptionObjective::TraceR)
          a.info[k] = camera_information(team_.cameras[I], xa.template segment<3>(A::ip),
                                         xa.template segment<4>(A::iq), target_.col(k));
      });
    }
    // Rows that couple agents: perception, inter-agent and obstacle avoidance.
    w.coupling_r.setZero();
    w.coupling_p.setZero();
    std::apply([](auto&... a) { (a.coupling_z.setZero(), ...); }, w.agents);
    const double weight = perception_weight_at<L>(settings_, w.p[0]);
    for (int k = 0; k <= N; ++k) {
      const int row0 = k * rows_per_node_;
      perception_rows(settings_, weight, w, k, row0);
      if (settings_.avoidance.weight > 0) avoidance_rows(settings_.avoidance, obstacles_, w, k, row0 + L::perception_rows);
    }
  }

  NmpcCost current_cost(const Workspace<L>& w) const {
    NmpcCost c;
    for (int k = 0; k <= N; ++k)
      for (int i = 0; i < K; ++i) {
        c.reference += w.reference_cost[k][i];
        c.lost_target_pull += w.pull_cost[k][i];
      }
    TeamT::for_each_agent([&](auto I) {
      const auto& a = std::get<I>(w.agents);
      for (int k = 0; k < N; ++k) {
        const double s = a.sqrt_input_weight;
        c.input += s * s * w.u[k].template segment<L::template Agent<decltype(I)::value>::nu>(L::template u_offset<I>).squaredNorm();
      }
    });
    constexpr int perception = L::perception_rows;
    for (int k = 0; k <= N; ++k) {
      const int row0 = k * rows_per_node_;
      c.perception += w.coupling_r.segment(row0, perception).squaredNorm();
      c.avoidance += w.coupling_r.segment(row0 + perception, rows_per_node_ - perception).squaredNorm();
    }
    return c;
  }

  /// Per rotor, (hover force − γ) / h clipped to the rate bounds: the rates
  /// that bring the forces of state x to hover soonest [N/s].
  Input rates_towards_hover(const State& x) const {
    Input u;
    TeamT::for_each_agent([&](auto I) {
      using A = typename L::template Agent<decltype(I)::value>;
      constexpr int off = L::template u_offset<I>;
      const auto gamma = x.template segment<A::nu>(L::template x_offset<I> + A::ig);
      u.template segment<A::nu>(off) = ((limits_.hover.template segment<A::nu>(off) - gamma) / h_)
                                           .cwiseMax(limits_.rate_min.template segment<A::nu>(off))
                                           .cwiseMin(limits_.rate_max.template segment<A::nu>(off));
    });
    return u;
  }

  /// The gradient and the simple and force-row bounds (see set_qp_vectors).
  /// Returns whether a force row was relaxed.
  bool build_gradient_and_bounds(const Measurement& m) {
    Workspace<L>& w = *ws_;
    w.zp[0] = m.p0 - w.p[0];
    TeamT::for_each_agent([&](auto I) {
      using A = typename L::template Agent<decltype(I)::value>;
      auto& a = std::get<I>(w.agents);
      a.z[0] = (m.x0 - w.x[0]).template segment<A::nx>(L::template x_offset<I>);
    });
    for (int k = 0; k < N; ++k) {
      const auto& node = w.nodes[static_cast<std::size_t>(k)];
      w.zp[k + 1].noalias() = node.P_p * w.zp[k];
      w.zp[k + 1] += w.p_defect[k];
      TeamT::for_each_agent([&](auto I) {
        auto& a = std::get<I>(w.agents);
        const auto& b = std::get<I>(node.agents);
        a.z[k + 1].noalias() = b.A_x * a.z[k];
        w.zp[k + 1].noalias() += pose_to_covariance<L, I>(b.P_z, a.z[k + 1]);  // ∂p+/∂x z = P_z (A_x z)_pose
        a.z[k + 1] += a.defect[k];
      });
    }
    g_.setZero();
    TeamT::for_each_agent([&](auto I) {
      using A = typename L::template Agent<decltype(I)::value>;
      using B = typename L::template Blocks<decltype(I)::value>;
      constexpr int off = L::template u_offset<I>;
      auto& a = std::get<I>(w.agents);
      for (int k = 0; k <= N; ++k) {
        a.slope[k] = a.q[k];
        a.slope[k].noalias() += a.Q[k] * a.z[k];
      }
      a.condensing.add_gradient(node_blocks<L, I>(w, &B::A_x), node_blocks<L, I>(w, &B::B_u), a.slope, nu, off, g_);
      const double wu = a.sqrt_input_weight * a.sqrt_input_weight;
      for (int j = 0; j < N; ++j)
        g_.template segment<A::nu>(j * nu + off) += wu * w.u[j].template segment<A::nu>(off);
    });
    coupling_.add_gradient(w, g_);
    const bool relaxed = force_bounds(w, limits_, h_, lb_, ub_, lbA_, ubA_);
    // The soft rows' slacks s ≥ 0 at cost ρs + ½ρs².
    const auto slack_bounds = [&](const SoftRowBlock& b, double weight) {
      g_(b.slack) = weight;
      lb_(b.slack) = 0;
      ub_(b.slack) = std::numeric_limits<double>::infinity();
    };
    if (distance_.per_node() > 0) slack_bounds(distance_.block(), settings_.distance_constraints.violation_weight);
    if (fov_.per_node() > 0) slack_bounds(fov_.block(), settings_.fov_constraints.violation_weight);
    return relaxed;
  }

  TeamT team_;
  Covariance covariance_;
  NmpcSettings settings_;
  double h_;
  double tau_;
  RotorLimits<TeamT> limits_;
  ObstacleSet obstacles_;
  DistanceRows<L> distance_;
  FovRows<L> fov_;
  int rows_per_node_;
  CouplingRows<L> coupling_;
  std::unique_ptr<Workspace<L>> ws_;
  int qp_variables_;  // Δu, plus the distance rows' and the field-of-view rows' slacks when they are on
  TargetPrediction target_;
  Eigen::MatrixXd H_, A_;
  Eigen::VectorXd g_, lb_, ub_, lbA_, ubA_, du_;
  NmpcCost cost_{};
  Relaxations relaxations_{};
  bool force_rows_built_ = false;
  bool force_rows_missed_ = false;  // the last QP step missed a force row (take_step moved it)
};

}  // namespace cotrack::tracking
