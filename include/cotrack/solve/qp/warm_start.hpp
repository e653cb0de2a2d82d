#pragma once
// Warm start of the dense QP solver: the working set of the previous solve (or
// one given by the user) is rebuilt for new matrices, with the previous
// multipliers as the dual start, or refreshed for new g and bounds when the
// matrices are unchanged. Any λ ≥ 0 on a set of independent constraints is a
// valid dual start, so the rebuild may drop members but never needs a check
// of primal feasibility.

#include "cotrack/solve/detail/qp_storage.hpp"
#include "cotrack/solve/qp/working_set.hpp"

#include <Eigen/Core>

#include <cmath>

namespace cotrack::detail {

/// Fourth layer of ActiveSetQp: building W at the start of a solve.
template <int NV, int NC>
class QpWarmStart : public QpWorkingSet<NV, NC> {
 protected:
  using Base = QpWorkingSet<NV, NC>;
  using Types = QpSolverTypes<NV, NC>;
  using TotalVector = typename Types::TotalVector;
  using TotalInts = typename Types::TotalInts;
  using IndexVector = typename Types::IndexVector;
  using Base::a_;
  using Base::bound_of;
  using Base::cached_;
  using Base::clear_working_set;
  using Base::ensure_normal;
  using Base::finite_bound;
  using Base::hi_;
  using Base::is_equality;
  using Base::lam_;
  using Base::ldl_;
  using Base::m_;
  using Base::mnorm_;
  using Base::n_;
  using Base::q_;
  using Base::remove_member;
  using Base::state_;
  using Base::store_columns;
  using Base::transformed_rhs;
  using Base::try_append;
  using Base::ws_;
  using Base::yw_;
  using Base::ycached_;
  using Base::zb_;
  using Base::zr_;

  QpWarmStart(int n, int m, const QpSettings& settings)
      : Base(n, m, settings), queue_(n), user_state_(n + m), cand_(n + m), cand_side_(n + m), cand_lam_(n + m) {
    queue_.setZero();
    user_state_.setZero();
    cand_.setZero();
    cand_side_.setZero();
    cand_lam_.setZero();
  }

  // Builds W and its Gram factor from the previous working set (with its
  // multipliers as the dual start) or the user's; equalities always enter first.
  void rebuild_working_set() noexcept {
    int count = 0;
    if (user_set_) {
      for (int k = 0; k < n_ + m_; ++k) {
        if (user_state_(k) == 0) continue;
        cand_(count) = k;
        cand_side_(count) = user_state_(k);
        cand_lam_(count) = 0.0;  // unknown: start at 1 below
        ++count;
      }
    } else {
      for (int j = 0; j < q_; ++j) {
        const int k = ws_(j);
        cand_(count) = k;
        cand_side_(count) = state_(k);
        cand_lam_(count) = k < n_ ? zb_(k) : zr_(k - n_);  // original units
        ++count;
      }
    }
    clear_working_set();
    user_set_ = false;
    // Normals and dual-Hessian columns of every member-to-be in one batch
    // (matrix-matrix products instead of one triangular solve per member).
    int batch = 0;
    for (int k = 0; k < n_ + m_; ++k)
      if (is_equality(k) && finite_bound(hi_(k))) batch = queue_column(k, batch);
    for (int c = 0; c < count; ++c) {
      const int k = cand_(c), side = cand_side_(c);
      if (!is_equality(k) && finite_bound(bound_of(k, side))) batch = queue_column(k, batch);
    }
    flush_columns(batch);
    // Equalities: their multipliers are free, so their start value is irrelevant.
    for (int k = 0; k < n_ + m_ && q_ < n_; ++k)
      if (is_equality(k) && finite_bound(hi_(k))) try_append(k, +1, 0.0);
    for (int c = 0; c < count && q_ < n_; ++c) {
      const int k = cand_(c), side = cand_side_(c);
      if (state_(k) != 0 || is_equality(k) || !finite_bound(bound_of(k, side))) continue;
      ensure_normal(k);
      // previous multiplier in the scaled units λ̂ = side·z·‖m_k‖; unknown or
      // wrong-signed → 1 (any λ ≥ 0 is a valid dual start)
      double lam0 = side * cand_lam_(c) * mnorm_(k);
      if (!(lam0 > 0.0) || !std::isfinite(lam0)) lam0 = 1.0;
      try_append(k, side, lam0);
    }
  }

  // Batch computation of normals and y columns: queue_column puts c_k into the
  // scratch block (yw_, rebuilt afterwards anyway; it has n columns, so a full
  // batch is flushed first) and returns the new count.
  // Candidates are distinct (equalities and inequalities are queued apart).
  int queue_column(int k, int batch) noexcept {
    if (cached_(k) && ycached_(k)) return batch;
    if (batch == n_) {
      flush_columns(batch);
      batch = 0;
    }
    auto col = yw_.col(batch);
    if (k < n_) {
      col.setZero();
      col(k) = 1.0;
    } else {
      col = a_.row(k - n_).transpose();
    }
    queue_(batch) = k;
    return batch + 1;
  }

  void flush_columns(int batch) noexcept {
    if (batch == 0) return;
    auto t = yw_.leftCols(batch);
    store_columns(t, queue_, batch);
  }

  // After new g / bounds with the same matrices: drop members whose bound
  // vanished, fix sides of former equalities, refresh the right-hand sides.
  void refresh_working_set() noexcept {
    for (int j = q_ - 1; j >= 0; --j) {
      const int k = ws_(j);
      int side = state_(k);
      if (!is_equality(k) && lam_(j) < 0.0) {  // former equality released on its other side
        side = -side;
        state_(k) = side;
        yw_.col(j) *= -1.0;
        ldl_.flip_sign(j);
        lam_(j) = -lam_(j);
      }
      if (!finite_bound(bound_of(k, side))) remove_member(j);
    }
    for (int j = 0; j < q_; ++j) ldl_.set_rhs(j, -transformed_rhs(ws_(j), state_(ws_(j))));
  }

  // The user's working set for the next rebuild (+1 upper, -1 lower, 0 inactive).
  template <class S>
  void set_user_working_set(const S& state) noexcept {
    for (int k = 0; k < n_ + m_; ++k) user_state_(k) = state(k) > 0 ? 1 : (state(k) < 0 ? -1 : 0);
    user_set_ = true;
  }

  IndexVector queue_;           // constraints whose columns are in the batch
  TotalInts user_state_;        // the user's working set (when user_set_)
  TotalInts cand_, cand_side_;  // rebuild candidates; in the iteration, the violated constraints
  TotalVector cand_lam_;        // their multipliers; in the iteration, their violations
  bool user_set_ = false;
};

}  // namespace cotrack::detail
