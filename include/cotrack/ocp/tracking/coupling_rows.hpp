#pragma once
// Condensing of the residual rows that couple agents (perception and
// avoidance) into the dense QP in Δu: rows R_k = L_P Γ_P(k, ·) + Σ_a L_a Γ_a(k, ·)
// (node 0 has no Δu), then H += Σ R_kᵀ R_k and g += Σ R_kᵀ c_k, with c_k the
// linearised residual along the zero-input prediction. The per-agent part of
// the condensing is solve/condense.hpp's.

#include <algorithm>
#include <cstddef>
#include <tuple>
#include <type_traits>
#include <vector>

#include "cotrack/nmpc/settings.hpp"
#include "cotrack/ocp/tracking/workspace.hpp"
#include "cotrack/solve/detail/dense_cholesky.hpp"
#include "cotrack/solve/detail/fixed_rows_product.hpp"

namespace cotrack::tracking {

/// The condensed coupling rows of one linearisation and their contribution to
/// the QP's Hessian and gradient; storage allocated at construction.
template <class L>
class CouplingRows {
 public:
  static constexpr int N = L::horizon, nu = L::nu, dim = L::dim;
  // Row-major, so that a group of rows is, transposed, the column-major factor
  // of H's rank update (detail::lower_outer_product_update).
  using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  /// Storage for rows_per_node coupling rows at each of the N + 1 nodes.
  explicit CouplingRows(int rows_per_node)
      : rows_per_node_(rows_per_node), coupling_now_(Eigen::VectorXd::Zero(rows_per_node)) {
    rows_.setZero((N + 1) * rows_per_node_, L::num_variables);
    active_rows_.setZero(kRankUpdateNodes * rows_per_node_, L::num_variables);
    active_index_.assign(static_cast<std::size_t>(kRankUpdateNodes * rows_per_node_), 0);
  }

  /// Coupling rows per node.
  int rows_per_node() const { return rows_per_node_; }

  /// Condenses the coupling rows of w's linearisation (after each agent's
  /// sensitivities) and adds RᵀR to the lower triangle of H.
  void condense(const NmpcSettings& settings, Workspace<L>& w, Eigen::MatrixXd& H) {
    using Covariance = typename L::Covariance;
    constexpr int perception_rows = L::perception_rows;
    // Entries right of node k's first k·nu columns stay zero from construction.
    // Under tr P, perception row i touches only the covariance entry P_ii: it is
    // that entry's row of Γ_P, scaled, written straight into place. The other
    // rows are products: avoidance rows see positions only, so their L_P is zero.
    const bool trace_rows = settings.perception == PerceptionObjective::TraceP;
    const int first_product_row = trace_rows ? perception_rows : 0;
    const int product_rows = rows_per_node_ - first_product_row;
    for (int k = 1; k <= N; ++k) {
      const int row0 = k * rows_per_node_;
      L::Team::for_each_agent([&](auto I) {
        using A = typename L::template Agent<decltype(I)::value>;
        constexpr int off = L::template u_offset<I>;
        auto& a = std::get<I>(w.agents);
        const auto Gp = a.condensing.gamma_p_row(k);
        if (trace_rows) {
          for (int i = 0; i < perception_rows; ++i) {
            const int e = Covariance::diagonal_index(std::min(i, dim - 1));
            const double scale = i < dim ? w.coupling_p(row0 + i, e) : 0.0;
            double* out = rows_.row(row0 + i).data() + off;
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
            cotrack::detail::dynamic_rows_product<depth, add, kRowsPerCall>(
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
        if (settings.avoidance.weight > 0 || settings.perception == PerceptionObjective::TraceR)
          product(Jz.template leftCols<3>(), G.template middleRows<3>(A::ip));
        if (settings.perception == PerceptionObjective::TraceR)
          product(Jz.template rightCols<4>(), G.template middleRows<4>(A::iq));
        // Scattered by plain loops: Eigen's dynamic blocks of one or a few rows
        // cost more in set-up than in copying.
        for (int r = 0; r < product_rows; ++r) {
          double* out = rows_.row(row0 + first_product_row + r).data() + off;
          for (int j = 0; j < k; ++j)
            for (int c = 0; c < A::nu; ++c) out[j * nu + c] = written ? rows_k(r, A::nu * j + c) : 0.0;
        }
      });
    }
    add_rank_updates(w, H);
  }

  /// g += Σ_k R_kᵀ c_k over the nodes k = 1..N, c_k the linearised coupling
  /// residual along w's zero-input prediction.
  void add_gradient(const Workspace<L>& w, Eigen::VectorXd& g) {
    for (int k = 1; k <= N; ++k) {
      const int row0 = k * rows_per_node_;
      update_residual(w, k);
      g.head(k * nu).noalias() += rows_.middleRows(row0, rows_per_node_).leftCols(k * nu).transpose() * coupling_now_;
    }
  }

 private:
  /// H += RᵀR. Node k's rows depend on the inputs before k only, the first k·nu
  /// columns: a staircase. The rows of kRankUpdateNodes consecutive nodes share
  /// one update over the last one's columns (the others' rows are zero there):
  /// a few thick updates run nearer GEMM speed than one thin update per node,
  /// at the price of some multiplications by zero. Avoidance rows are zero while
  /// their hinge is inactive (agents far apart, no obstacle near) and are left
  /// out: a row is zero where its Jacobian in p and in every pose is, which is
  /// np + 7K numbers to look at instead of the k·nu of the condensed row. A group
  /// whose rows are all active (perception alone) is used in place; else its
  /// active rows are gathered first.
  void add_rank_updates(const Workspace<L>& w, Eigen::MatrixXd& H) {
    for (int first = 1; first <= N;) {
      const int last = std::min(N, (first + kRankUpdateNodes - 1) / kRankUpdateNodes * kRankUpdateNodes);
      const int cols = last * nu;
      const int row0 = first * rows_per_node_, rows = (last - first + 1) * rows_per_node_;
      int active = 0;
      for (int r = row0; r < row0 + rows; ++r)
        if (jacobian_nonzero(w, r)) active_index_[static_cast<std::size_t>(active++)] = r;
      const RowMajorMatrix* source = &rows_;
      int source_row = row0;
      if (active < rows) {
        for (int i = 0; i < active; ++i)
          active_rows_.row(i).head(cols) = rows_.row(active_index_[static_cast<std::size_t>(i)]).head(cols);
        source = &active_rows_;
        source_row = 0;
      }
      // H += RᵀR for the group's rows R (active × cols): Rᵀ is column-major. In
      // chunks of the kernel's largest depth, so that no team size allocates.
      for (int r0 = 0; r0 < active; r0 += cotrack::detail::kMaxOuterProductDepth)
        cotrack::detail::lower_outer_product_update<cotrack::detail::kRunTimeDepth, true>(
            source->data() + (source_row + r0) * source->outerStride(), static_cast<int>(source->outerStride()), cols,
            H.data(), static_cast<int>(H.outerStride()), std::min(cotrack::detail::kMaxOuterProductDepth, active - r0));
      first = last + 1;
    }
  }

  /// False only if coupling row `row` has a zero Jacobian in p and in every
  /// agent's pose, so that its condensed row is zero too.
  static bool jacobian_nonzero(const Workspace<L>& w, int row) {
    bool nonzero = !w.coupling_p.row(row).isZero(0.0);
    L::Team::for_each_agent(
        [&](auto I) { nonzero = nonzero || !std::get<I>(w.agents).coupling_z.row(row).isZero(0.0); });
    return nonzero;
  }

  /// coupling_now_ = linearised coupling residual at node k along the zero-input prediction.
  void update_residual(const Workspace<L>& w, int k) {
    const int row0 = k * rows_per_node_;
    auto& c = coupling_now_;
    c = w.coupling_r.segment(row0, rows_per_node_);
    c.noalias() += w.coupling_p.middleRows(row0, rows_per_node_) * w.zp[k];
    L::Team::for_each_agent([&](auto I) {
      const auto& a = std::get<I>(w.agents);
      using A = typename L::template Agent<decltype(I)::value>;
      const auto Jz = a.coupling_z.middleRows(row0, rows_per_node_);
      c.noalias() += Jz.template leftCols<3>() * a.z[k].template segment<3>(A::ip);
      c.noalias() += Jz.template rightCols<4>() * a.z[k].template segment<4>(A::iq);
    });
  }

  // Nodes per rank update of H (see add_rank_updates), measured at N = 20 with
  // -O3 -march=native: per node was 3 % slower than five for one and for four
  // agents; twenty tied with five for one agent and was 50 % slower for four;
  // four tied with five, ten was 4 % slower for four agents.
  static constexpr int kRankUpdateNodes = 5;
  int rows_per_node_;
  RowMajorMatrix rows_;         // condensed: wrt Δu
  RowMajorMatrix active_rows_;  // a group of nodes' non-zero coupling rows, gathered for the update of H
  std::vector<int> active_index_;  // their rows in rows_
  Eigen::VectorXd coupling_now_;
};

}  // namespace cotrack::tracking
