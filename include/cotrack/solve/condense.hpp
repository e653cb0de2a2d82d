#pragma once
// Structure-exploiting condensing of the tracking NMPC's multiple-shooting QP
// into a dense QP in the input increments Δu (O(N²) in the horizon).
//
// Linearised dynamics per interval k (docs/architecture.md; ocp/coupled_step.hpp):
//   Δx_a,k+1 = A_a,k Δx_a,k + B_a,k Δu_a,k + d_a,k                     (each agent alone)
//   Δp_k+1   = A_PP,k Δp_k + Σ_a (A_Pa,k Δx_a,k + B_Pa,k Δu_a,k) + d_P,k (the coupling)
// so Δx_a,k depends on agent a's inputs only, through Γ_a(k, j) = ∂Δx_a,k/∂Δu_a,j,
// and Δp_k on everyone's, through Γ_Pa(k, j). Per agent the cost is the
// block-diagonal Gauss-Newton Hessian Q_a,k = J_aᵀ J_a of its reference
// residuals, condensed through the cost-to-go S_i = Q_i + A_iᵀ S_i+1 A_i (the
// backward "Riccati-like" condensing of Frison's HPIPM; it replaces the two
// NX x NX by NX x NU·k products per node of Andersson's 2013 recursion by one
// NX³ Lyapunov step, half the work at N = 20). The terms that couple agents
// (perception, avoidance) are few residual rows per node and are condensed as
// rows R_k = L_P Γ_P(k, ·) + Σ_a L_a Γ_a(k, ·), then H += Σ R_kᵀ R_k.
// Cost per agent is O(N² nx_a² nu_a) for Γ, O(N nx_a³) for S; coupling adds
// O(N³ nu² rows) through the staircase of R.
// The packed blocks Γ(k, 0..k-1) of one node are adjacent in memory, so every
// recursion runs as one product per node over all earlier inputs at once. The
// per-agent products (Γ, Γ_P, the cost-to-go and H's block rows) have
// compile-time row counts and go through a register-blocked kernel
// (solve/detail/fixed_rows_product.hpp), which has no packing overhead at these
// sizes: sensitivities and add_hessian run 1.7x and 2.1-2.5x as fast as with
// Eigen's GEMM (quadrotor, N = 20, -O3 -march=native). The coupling rows, whose
// count is known at run time only, reach the kernel through a switch over 1-16
// rows, 16 rows at a time (ocp/tracking/coupling_rows.hpp), and the rank update
// H += RᵀR through the same lower-triangular update as the QP's Cholesky
// factorisation (solve/detail/dense_cholesky.hpp), in chunks of its largest
// depth: nothing allocates at any team size (tests/nmpc_allocation_test.cpp
// counts at the malloc level for 1, 2, 4 and 8 agents).

#include <algorithm>
#include <array>
#include <utility>
#include <vector>

#include "cotrack/math/types.hpp"
#include "cotrack/solve/detail/fixed_rows_product.hpp"

namespace cotrack {

/// Index of the block (k, j), 0 ≤ j < k ≤ N, in a packed lower-triangular array.
constexpr int lower_block_index(int k, int j) { return k * (k - 1) / 2 + j; }

/// Storage and algorithms of one agent's share of the condensing: agent state
/// size NX, input size NU, packed covariance size NP, horizon N.
template <int NX, int NU, int NP, int N>
class AgentCondensing {
 public:
  using MatXU = Mat<double, NX, NU>;
  using MatPU = Mat<double, NP, NU>;

  AgentCondensing() : gamma_(N * (N + 1) / 2), gamma_p_(N * (N + 1) / 2) {}

  /// Γ_a(k, j) for 0 ≤ j < k ≤ N (agent state sensitivity to its own input j).
  const MatXU& gamma(int k, int j) const { return gamma_[lower_block_index(k, j)]; }
  /// Γ_a(k, 0..k-1) side by side (NX x NU·k).
  Eigen::Map<const Mat<double, NX, Eigen::Dynamic>> gamma_row(int k) const {
    return {gamma_[lower_block_index(k, 0)].data(), NX, NU * k};
  }
  /// Γ_Pa(k, 0..k-1) side by side (NP x NU·k).
  Eigen::Map<const Mat<double, NP, Eigen::Dynamic>> gamma_p_row(int k) const {
    return {gamma_p_[lower_block_index(k, 0)].data(), NP, NU * k};
  }
  /// Γ_Pa(k, j): covariance sensitivity to this agent's input j.
  const MatPU& gamma_p(int k, int j) const { return gamma_p_[lower_block_index(k, j)]; }

  /// Forward recursions Γ(j+1, j) = B_j, Γ(k+1, j) = A_k Γ(k, j) and
  /// Γ_P(j+1, j) = B_P,j, Γ_P(k+1, j) = A_PP,k Γ_P(k, j) + A_P,k Γ(k, j),
  /// one product per node over all earlier inputs j at once. The covariance sees
  /// the agent only through its pose z = (p, q) at the interval's end (rows IP and
  /// IQ of the state), A_P,k = P_z,k ∂z_k+1/∂x_k, so A_P,k Γ(k, j) = P_z,k Γ(k+1, j)
  /// restricted to the pose rows: 7 instead of NX columns.
  /// The rotor forces γ (rows IG) obey γ̇ = u exactly (TrackingAgent), so A_k's γ
  /// rows are [0 I 0] and Γ(k+1, j) keeps Γ(k, j)'s γ rows: when they are the last
  /// rows, only the others (rounded up to a multiple of 8 rows) are multiplied, in
  /// registers, and the rest are copied.
  template <int IP, int IQ, int IG, class ArrA, class ArrB, class ArrPZ, class ArrBP, class ArrAPP>
  void sensitivities(const ArrA& A, const ArrB& B, const ArrPZ& P_z, const ArrBP& B_P, const ArrAPP& A_PP) {
    for (int k = 0; k < N; ++k) {
      if (k > 0) {
        auto G_next = row_of_gamma(k + 1, k);
        if constexpr (IG + NU == NX) {
          // The rows other than γ, rounded up to a multiple of 8 with γ rows (which
          // A's rows [0 I] reproduce exactly), by the register-blocked kernel; the
          // remaining γ rows are copied.
          constexpr int R = std::min(NX, (NX - NU + 7) / 8 * 8);
          detail::fixed_rows_product<R, NX>(A[k].data(), NX, gamma_row(k).data(), NX, NU * k, G_next.data(), NX);
          G_next.template bottomRows<NX - R>() = gamma_row(k).template bottomRows<NX - R>();
        } else {
          G_next.noalias() = A[k] * gamma_row(k);
        }
        auto GP_next = row_of_gamma_p(k + 1, k);
        const int cols = NU * k;
        detail::fixed_rows_product<NP, NP>(A_PP[k].data(), NP, gamma_p_row(k).data(), NP, cols, GP_next.data(), NP);
        if constexpr (IQ == IP + 3) {
          detail::fixed_rows_product_add<NP, 7>(P_z[k].data(), NP, G_next.data() + IP, NX, cols, GP_next.data(), NP);
        } else {
          detail::fixed_rows_product_add<NP, 3>(P_z[k].data(), NP, G_next.data() + IP, NX, cols, GP_next.data(), NP);
          detail::fixed_rows_product_add<NP, 4>(P_z[k].data() + 3 * NP, NP, G_next.data() + IQ, NX, cols,
                                                GP_next.data(), NP);
        }
      }
      gamma_[lower_block_index(k + 1, k)] = B[k];
      gamma_p_[lower_block_index(k + 1, k)] = B_P[k];
    }
  }

  /// Adds this agent's block-diagonal reference Hessian Σ_k Γ(k,i)ᵀ Q_k Γ(k,j) into
  /// the lower triangle of H (the only part the NMPC builds and factorises) at input
  /// columns j·nu_total + offset. With the cost-to-go
  /// S_N = Q_N, S_i = Q_i + A_iᵀ S_i+1 A_i, every later node's cost seen from node
  /// i+1, the block row is H(i, j) = B_iᵀ S_i+1 Γ(i+1, j) for j ≤ i.
  /// When the rotor forces γ (rows IG) are the last rows, A = [Ā C; 0 I] and the
  /// Lyapunov step is done by blocks, its lower-left block by symmetry: about
  /// 30 % fewer operations than two dense NX³ products.
  template <int IG, class ArrA, class ArrB, class ArrQ, class Hessian>
  void add_hessian(const ArrA& A, const ArrB& B, const ArrQ& Q, int nu_total, int offset, Hessian& H) {
    cost_to_go_ = Q[N];
    for (int i = N - 1; i >= 0; --i) {
      const int cols = NU * (i + 1);
      b_t_ = B[i].transpose();
      detail::fixed_rows_product<NU, NX>(b_t_.data(), NU, cost_to_go_.data(), NX, NX, b_s_.data(), NU);
      detail::fixed_rows_product<NU, NX>(b_s_.data(), NU, gamma_row(i + 1).data(), NX, cols, h_row_.data(), NU);
      for (int j = 0; j <= i; ++j)
        H.template block<NU, NU>(i * nu_total + offset, j * nu_total + offset) += h_row_.template middleCols<NU>(NU * j);
      if (i > 0) lyapunov_step<IG>(A[i], Q[i]);
    }
  }

  /// Gradient of the block-diagonal reference cost: g(j) = B_jᵀ λ_{j+1} with
  /// λ_N = ∇_N, λ_k = ∇_k + A_kᵀ λ_{k+1}, ∇_k = q_k + Q_k z_k the cost slope at
  /// the zero-input prediction z_k.
  template <class ArrA, class ArrB, class ArrGrad, class Gradient>
  void add_gradient(const ArrA& A, const ArrB& B, const ArrGrad& slope, int nu_total, int offset,
                    Gradient& g) const {
    Vec<double, NX> lambda = slope[N];
    for (int j = N - 1; j >= 0; --j) {
      g.template segment<NU>(j * nu_total + offset).noalias() += B[j].transpose() * lambda;
      if (j > 0) {
        const Vec<double, NX> next = slope[j] + A[j].transpose() * lambda;
        lambda = next;
      }
    }
  }

 private:
  // S ← Q + Aᵀ S A for the cost-to-go S (cost_to_go_).
  template <int IG>
  void lyapunov_step(const Mat<double, NX, NX>& A, const Mat<double, NX, NX>& Q) {
    if constexpr (IG + NU == NX) {
      constexpr int M = NX - NU;  // rows and columns other than γ
      const double* S = cost_to_go_.data();
      // S A = [S₁ Ā, S₁ C + S₂] with S = [S₁ S₂] split after column M and
      // A = [Ā C; 0 I] after row and column M (column-major: Ā at A, C at A + M·NX).
      detail::fixed_rows_product<NX, M>(S, NX, A.data(), NX, M, s_a_.data(), NX);
      s_a_.template rightCols<NU>() = cost_to_go_.template rightCols<NU>();
      detail::fixed_rows_product_add<NX, M>(S, NX, A.data() + M * NX, NX, NU, s_a_.data() + M * NX, NX);
      // Aᵀ (S A) = [Āᵀ T; Cᵀ T + U] with S A = [T; U] split after row M: the first
      // M rows and the lower-right block by the kernel (Āᵀ and Cᵀ from one
      // transposed copy of A's first M rows), the lower-left block as the
      // transpose of the upper-right, so S stays exactly symmetric.
      a_top_t_ = A.template topRows<M>().transpose();
      cost_to_go_.template topRows<M>() = Q.template topRows<M>();
      detail::fixed_rows_product_add<M, M>(a_top_t_.data(), NX, s_a_.data(), NX, NX, cost_to_go_.data(), NX);
      cost_to_go_.template bottomRightCorner<NU, NU>() =
          Q.template bottomRightCorner<NU, NU>() + s_a_.template bottomRightCorner<NU, NU>();
      detail::fixed_rows_product_add<NU, M>(a_top_t_.data() + M, NX, s_a_.data() + M * NX, NX, NU,
                                            cost_to_go_.data() + M * NX + M, NX);
      cost_to_go_.template bottomLeftCorner<NU, M>() = cost_to_go_.template topRightCorner<M, NU>().transpose();
    } else {
      s_a_.noalias() = cost_to_go_ * A;
      cost_to_go_ = Q;
      cost_to_go_.noalias() += A.transpose() * s_a_;
    }
  }

  // Γ(k, 0..k-1) as one NX x NU·k matrix: the packed blocks of a node are adjacent.
  Eigen::Map<Mat<double, NX, Eigen::Dynamic>> row_of_gamma(int k, int count = -1) {
    return {gamma_[lower_block_index(k, 0)].data(), NX, NU * (count < 0 ? k : count)};
  }
  Eigen::Map<Mat<double, NP, Eigen::Dynamic>> row_of_gamma_p(int k, int count = -1) {
    return {gamma_p_[lower_block_index(k, 0)].data(), NP, NU * (count < 0 ? k : count)};
  }

  std::vector<MatXU> gamma_;
  std::vector<MatPU> gamma_p_;
  // Scratch of add_hessian: S_i+1, S_i+1 A_i, A_i's first NX - NU rows
  // transposed, B_iᵀ, B_iᵀ S_i+1 and H(i, 0..i).
  Mat<double, NX, NX> cost_to_go_, s_a_;
  Mat<double, NX, NX - NU> a_top_t_;
  Mat<double, NU, NX> b_t_, b_s_;
  Mat<double, NU, NU * N> h_row_;
};

}  // namespace cotrack
