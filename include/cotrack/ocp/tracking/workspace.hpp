#pragma once
// The tracking problem's sizes (Layout) and its preallocated storage
// (Workspace): the plan at the nodes, every interval's linearisation, and each
// agent's Gauss-Newton pieces. Everything the tracking problem's parts
// (ocp/tracking/*.hpp) read and write lives here, allocated once.
//
// NMPC state per node: every agent's state and the packed embedded Kalman-Bucy
// covariance p. Agent I's block of the stacked team state x is
// x.segment<Agent<I>::nx>(x_offset<I>), of the stacked input u.segment<Agent<I>::nu>(u_offset<I>).

#include <array>
#include <cstddef>
#include <tuple>
#include <utility>

#include "cotrack/estimate/kalman_bucy.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/ocp/costs.hpp"
#include "cotrack/ocp/coupled_step.hpp"
#include "cotrack/ocp/team.hpp"
#include "cotrack/solve/condense.hpp"

namespace cotrack::tracking {

/// Compile-time sizes and types of the tracking problem of team TeamT observing
/// a target with motion model Target over N shooting intervals.
template <class TeamT, TargetMotionModel Target, int N>
struct Layout {
  using Team = TeamT;
  using TargetModel = Target;
  using Covariance = KalmanBucy<Target>;
  using Step = CoupledStep<TeamT, Target>;
  static constexpr int horizon = N;
  static constexpr int K = TeamT::size;
  static constexpr int nx = TeamT::nx;      ///< stacked team state
  static constexpr int nu = TeamT::nu;      ///< stacked team input
  static constexpr int dim = Target::dim;
  static constexpr int np = Covariance::n;  ///< packed covariance entries
  static constexpr int num_variables = N * nu;  ///< Δu; the QP adds one slack with distance rows
  static constexpr int num_force_rows = N * nu;
  /// Perception residual rows per node (tr P and det P use the first dim or 1).
  static constexpr int perception_rows = dim > 3 ? dim : 3;
  template <int I>
  using Agent = typename TeamT::template Agent<I>;
  template <int I>
  using Blocks = typename Step::template Blocks<I>;
  template <int I>
  static constexpr int x_offset = TeamT::template x_offset<I>;
  template <int I>
  static constexpr int u_offset = TeamT::template u_offset<I>;
  using State = Vec<double, nx>;
  using Input = Vec<double, nu>;
  using Packed = Vec<double, np>;
  using TargetPrediction = Mat<double, 3, N + 1>;
};

/// One agent's share of the workspace (agent model A, N intervals, np packed
/// covariance entries).
template <class A, int N, int np>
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
  // Coupling rows' Jacobian wrt this agent's pose z = (p, q), columns [p | q]:
  // perception and avoidance see an agent only through its pose.
  Eigen::Matrix<double, Eigen::Dynamic, 7> coupling_z;
  Eigen::Matrix<double, Eigen::Dynamic, au * N> coupling_rows;  // one node's rows wrt this agent's Δu
  AgentCondensing<ax, au, np, N> condensing;
  AgentWork() : coupling_z(0, 7) {}
};

namespace detail {
template <class L, int... I>
auto agent_work_tuple(std::integer_sequence<int, I...>)
    -> std::tuple<AgentWork<typename L::template Agent<I>, L::horizon, L::np>...>;
}  // namespace detail

/// Everything of the tracking problem too large for the stack, allocated once.
template <class L>
struct Workspace {
  static constexpr int N = L::horizon;
  using AgentTuple = decltype(detail::agent_work_tuple<L>(std::make_integer_sequence<int, L::K>{}));
  std::array<typename L::State, N + 1> x;
  std::array<typename L::Packed, N + 1> p;
  std::array<typename L::Input, N> u;
  std::array<typename L::Packed, N> p_defect;
  std::array<typename L::Packed, N + 1> zp;
  AgentTuple agents;
  std::array<typename L::Step::Result, N> nodes;  // the linearisation: every interval's blocks
  typename L::Step::Result step;                  // a forward simulation's scratch
  Eigen::VectorXd coupling_r;     // coupling residual values, (N+1)·rows_per_node
  Eigen::Matrix<double, Eigen::Dynamic, L::np> coupling_p;  // their Jacobian wrt the packed covariance
  std::array<std::array<double, L::K>, N + 1> reference_cost{};
  std::array<std::array<double, L::K>, N + 1> pull_cost{};  // the lost-target pull's ‖r‖²

  /// Sizes the coupling rows' storage for rows_per_node rows per node.
  void size_coupling(int rows_per_node) {
    const int rows = (N + 1) * rows_per_node;
    coupling_r.setZero(rows);
    coupling_p.setZero(rows, L::np);
    L::Team::for_each_agent([&](auto I) {
      auto& a = std::get<I>(agents);
      a.coupling_z.setZero(rows, 7);
      a.coupling_rows.setZero(rows_per_node, L::template Agent<I>::nu * N);
    });
  }

  /// Copies the references and weights of `other` (a live workspace).
  void copy_references(const Workspace& other) {
    L::Team::for_each_agent([&](auto I) {
      auto& a = std::get<I>(agents);
      const auto& live = std::get<I>(other.agents);
      a.reference = live.reference;
      a.sqrt_weights = live.sqrt_weights;
      a.sqrt_input_weight = live.sqrt_input_weight;
    });
  }
};

/// Agent I's position (world [m]) in the stacked team state x.
template <class L, int I>
Vec3<double> agent_position(const typename L::State& x) {
  return x.template segment<3>(L::template x_offset<I> + L::template Agent<I>::ip);
}

/// One block of the linearisation at every node, indexed like an array
/// (condense.hpp's recursions take any such `[k]`): the blocks stay where the
/// coupled step wrote them.
template <class Nodes, class Get>
struct NodeView {
  const Nodes* nodes;
  Get get;
  decltype(auto) operator[](int k) const { return get((*nodes)[static_cast<std::size_t>(k)]); }
};

/// Agent I's block `member` (&Blocks<I>::A_x, ...) at every node of w.
template <class L, int I, class Block>
auto node_blocks(const Workspace<L>& w, Block L::template Blocks<I>::*member) {
  const auto get = [member](const typename L::Step::Result& r) -> const Block& {
    return std::get<I>(r.agents).*member;
  };
  return NodeView<decltype(w.nodes), decltype(get)>{&w.nodes, get};
}

/// ∂p+/∂p at every node of w.
template <class L>
auto covariance_blocks(const Workspace<L>& w) {
  const auto get = [](const typename L::Step::Result& r) -> const Mat<double, L::np, L::np>& { return r.P_p; };
  return NodeView<decltype(w.nodes), decltype(get)>{&w.nodes, get};
}

/// P_z v_pose: the covariance change from agent I's end-pose change, the pose
/// rows (p, q) of its state change v.
template <class L, int I>
typename L::Packed pose_to_covariance(const Mat<double, L::np, 7>& P_z,
                                      const Vec<double, L::template Agent<I>::nx>& v) {
  using A = typename L::template Agent<I>;
  typename L::Packed out;
  out.noalias() = P_z.template leftCols<3>() * v.template segment<3>(A::ip);
  out.noalias() += P_z.template rightCols<4>() * v.template segment<4>(A::iq);
  return out;
}

}  // namespace cotrack::tracking
