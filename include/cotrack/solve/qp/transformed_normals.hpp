#pragma once
// The dense QP solver's Cholesky factor H = L Lᵀ and, per constraint, the
// quantities of the least-distance form: the unit normal n̂_k = L⁻¹c_k/‖L⁻¹c_k‖
// and the x-space direction y_k = H⁻¹c_k/‖L⁻¹c_k‖ = L⁻ᵀn̂_k, each computed
// lazily (only for constraints that are ever violated or in the working set)
// and kept until H or A change. When many normals are needed (a cold start),
// L⁻¹ is formed once (n³/6): then a bound's normal is a column of L⁻¹ and a
// row's is a combination of the columns of its non-zeros, instead of a
// substitution each.

#include "cotrack/solve/detail/dense_cholesky.hpp"
#include "cotrack/solve/detail/qp_kernels.hpp"
#include "cotrack/solve/detail/qp_storage.hpp"
#include "cotrack/solve/qp/constraint_rows.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

namespace cotrack::detail {

/// Second layer of ActiveSetQp: H, g and the factor of H (or of H + εI), the
/// unconstrained minimiser x₀ = -H⁻¹g with its constraint values, and the cache
/// of transformed normals (see the file comment).
template <int NV, int NC>
class QpTransformedNormals : public QpConstraintRows<NV, NC> {
 protected:
  using Base = QpConstraintRows<NV, NC>;
  using Types = QpSolverTypes<NV, NC>;
  using MatNN = typename Types::MatNN;
  using MatNT = typename Types::MatNT;
  using Vector = typename Types::Vector;
  using TotalVector = typename Types::TotalVector;
  using TotalInts = typename Types::TotalInts;
  using IndexVector = typename Types::IndexVector;
  using Base::a_;
  using Base::aidx_;
  using Base::annz_;
  using Base::avals_;
  using Base::bound_of;
  using Base::m_;
  using Base::n_;
  using Base::rend_;
  using Base::row_values;
  using Base::rstart_;
  using Base::settings_;

  QpTransformedNormals(int n, int m, const QpSettings& settings)
      : Base(n, m, settings),
        h_(n, n),
        l_(n, n),
        linv_(n, n),
        inv_diag_(n),
        mcache_(n, n + m),
        ycache_(n, n + m),
        g_(n),
        gq_(n),
        x0_(n),
        v0_(n + m),
        mnorm_(n + m),
        cached_(n + m),
        ycached_(n + m) {
    h_.setZero();
    l_.setZero();
    linv_.setZero();
    inv_diag_.setZero();
    mcache_.setZero();
    ycache_.setZero();
    g_.setZero();
    gq_.setZero();
    x0_.setZero();
    v0_.setZero();
    mnorm_.setOnes();
    cached_.setZero();
    ycached_.setZero();
  }

  // L Lᵀ = H, or H + εI when H is singular or nearly so (or `shift` asks for
  // it; see QpSettings::hessian_regularization); false if that fails too.
  bool factorize(bool shift = false) noexcept {
    const double dmax = std::max(1.0, h_.diagonal().cwiseAbs().maxCoeff());
    const double reg = settings_.hessian_regularization;
    regularized_ = false;
    eps_ = 0.0;
    shift = shift && reg > 0.0;
    if (!shift) {
      l_.template triangularView<Eigen::Lower>() = h_;
      if (cholesky_in_place(l_, settings_.pivot_tolerance * dmax) >= 0) {
        if (reg <= 0.0) return false;
        shift = true;
      } else if (reg > 0.0 && nearly_singular()) {
        shift = true;  // x₀ = -H⁻¹g would be beyond double precision's reach
      }
    }
    if (shift) {
      eps_ = reg * dmax;
      l_.template triangularView<Eigen::Lower>() = h_;
      l_.diagonal().array() += eps_;
      regularized_ = true;
      if (cholesky_in_place(l_, settings_.pivot_tolerance * eps_) >= 0) return false;
    } else if (this->noisy_thresholds_) {
      this->set_noise_thresholds(0.0);
    }
    inv_diag_ = l_.diagonal().cwiseInverse();
    linv_valid_ = false;
    lazy_normals_ = 0;
    return true;
  }

  // Some squared pivot of L below proximal_pivot_ratio · max(1, H_ii) of its
  // own column: that column of H is nearly dependent on the ones before it, or
  // tiny on the unit scale. Per column, not against max_i H_ii: a variable of
  // its own with a large weight (the NMPC's slack, H_ii = 1e4) must not make
  // the other columns count as singular (a diagonal scaling of the variables
  // leaves the dual method unchanged).
  bool nearly_singular() const noexcept {
    for (int i = 0; i < n_; ++i) {
      const double pivot = l_(i, i);
      if (pivot * pivot < settings_.proximal_pivot_ratio * std::max(1.0, std::abs(h_(i, i)))) return true;
    }
    return false;
  }

  // x₀ = -(L Lᵀ)⁻¹ gq and v₀ = [x₀; A x₀]; false if not finite.
  bool unconstrained_minimizer() noexcept {
    x0_ = -gq_;
    forward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), x0_.data(), 0, n_);
    backward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), x0_.data(), n_);
    v0_.head(n_) = x0_;
    row_values(x0_, v0_);
    return v0_.allFinite();
  }

  // Unit normal n̂_k = L⁻¹c_k / ‖L⁻¹c_k‖ into column k of the cache, once per H:
  // a column of L⁻¹ for a bound, a combination of the row's non-zero columns of
  // L⁻¹ for a row, once L⁻¹ is formed (see ensure_inverse); substitution before.
  void ensure_normal(int k) noexcept {
    if (cached_(k)) return;
    auto col = mcache_.col(k);
    double* c = col.data();
    if (k < n_) {
      col.head(k).setZero();
      if (linv_valid_) {
        col.tail(n_ - k) = linv_.col(k).tail(n_ - k);
      } else {
        col.tail(n_ - k).setZero();
        c[k] = 1.0;
        forward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), c, k, n_);
        ++lazy_normals_;
      }
      auto t = col.tail(n_ - k);
      const double norm = t.norm();
      t /= norm;
      mnorm_(k) = norm;
    } else {
      const int r = k - n_;
      col.setZero();
      if (linv_valid_) {
        lower_columns_combination(linv_.data(), linv_.outerStride(), aidx_.row(r).data(), avals_.row(r).data(),
                                  annz_(r), c, n_);
      } else {
        const int s = rstart_(r);
        col.segment(s, rend_(r) - s) = a_.row(r).segment(s, rend_(r) - s).transpose();
        forward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), c, s, n_);
        ++lazy_normals_;
      }
      const double norm = col.norm();
      if (norm > 1e-150) col /= norm;
      mnorm_(k) = norm;
    }
    cached_(k) = 1;
  }

  // Forms L⁻¹ (n³/6 multiply-adds) once the substitutions it saves would
  // cost more: each normal by substitution costs up to n²/2, one from L⁻¹ is a
  // copy for a bound and nnz(row) short column combinations for a sparse row.
  // `pending` is the number of normals about to be needed.
  void ensure_inverse(int pending) noexcept {
    if (linv_valid_ || 4 * (lazy_normals_ + pending) < n_) return;
    lower_inverse(l_.data(), l_.outerStride(), inv_diag_.data(), linv_.data(), linv_.outerStride(), n_);
    linv_valid_ = true;
  }

  // y_k = H⁻¹ c_k / ‖m_k‖ = L⁻ᵀ n̂_k, the x-space direction of constraint k's
  // (scaled) multiplier; c_jᵀ y_k / ‖m_j‖ = n̂_jᵀ n̂_k are its Gram entries.
  // Once per (H, A).
  void ensure_ycol(int k) noexcept {
    if (ycached_(k)) return;
    auto y = ycache_.col(k);
    y = mcache_.col(k);
    backward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), y.data(), n_);
    ycached_(k) = 1;
  }

  // Normals and y columns of `batch` constraints at once (matrix-matrix
  // triangular solves instead of one substitution each): column j of `t`
  // holds c_k for k = queue(j) on entry and is scratch afterwards.
  template <class Block>
  void store_columns(Block& t, const IndexVector& queue, int batch) noexcept {
    lower_solve_matrix_in_place(l_, t);
    for (int j = 0; j < batch; ++j) {
      const int k = queue(j);
      const double norm = t.col(j).norm();
      if (norm > 1e-150) t.col(j) /= norm;
      mcache_.col(k) = t.col(j);
      mnorm_(k) = norm;
      cached_(k) = 1;
    }
    lower_transpose_solve_matrix_in_place(l_, t);
    for (int j = 0; j < batch; ++j) {
      const int k = queue(j);
      ycache_.col(k) = t.col(j);
      ycached_(k) = 1;
    }
  }

  // Right-hand side of constraint k on the given side in the u-space:
  // side·n̂_kᵀ u ≤ side·(b_k - c_kᵀx₀)/‖m_k‖.
  double transformed_rhs(int k, int side) const noexcept {
    return side * (bound_of(k, side) - v0_(k)) / mnorm_(k);
  }

  MatNN h_, l_;        // H (lower triangle, strict upper zero); its factor L
  MatNN linv_;         // L⁻¹ (lower triangular) when linv_valid_
  Vector inv_diag_;    // 1 / L_jj
  MatNT mcache_;       // column k: unit normal n̂_k = L⁻¹c_k/‖L⁻¹c_k‖ (when cached_(k))
  MatNT ycache_;       // column k: y_k = H⁻¹ c_k / ‖L⁻¹c_k‖ = L⁻ᵀ n̂_k (when ycached_(k))
  Vector g_, gq_, x0_;  // g; g of the (proximal) subproblem; x₀ = -(L Lᵀ)⁻¹ gq
  TotalVector v0_;     // [x₀; A x₀]
  TotalVector mnorm_;  // ‖L⁻¹c_k‖ (when cached_(k))
  TotalInts cached_, ycached_;
  bool linv_valid_ = false;
  int lazy_normals_ = 0;  // normals computed by substitution since the factorisation
  bool regularized_ = false;
  double eps_ = 0.0;  // regularisation added to H's diagonal (0: none)
};

}  // namespace cotrack::detail
