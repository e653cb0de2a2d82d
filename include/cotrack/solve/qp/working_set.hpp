#pragma once
// The dense QP solver's working set W: its members with their sides and
// multipliers, the x-space directions of their multipliers, and the LDLᵀ
// factor of their Gram matrix G = [n̂_jᵀ n̂_k] (detail/gram_ldl.hpp), updated
// when a constraint joins (one new column of G) or leaves (a rank-one update).

#include "cotrack/solve/detail/gram_ldl.hpp"
#include "cotrack/solve/detail/qp_storage.hpp"
#include "cotrack/solve/qp/transformed_normals.hpp"

#include <Eigen/Core>

namespace cotrack::detail {

/// Third layer of ActiveSetQp: W and its factor updates. Invariant: the
/// members' normals are linearly independent (Gram pivots > singular_tolerance),
/// state_(k) is the side of k in W (0: not a member), and yw_ holds
/// side_j · y_{ws_(j)} for the members in order.
template <int NV, int NC>
class QpWorkingSet : public QpTransformedNormals<NV, NC> {
 protected:
  using Base = QpTransformedNormals<NV, NC>;
  using Types = QpSolverTypes<NV, NC>;
  using MatNN = typename Types::MatNN;
  using Vector = typename Types::Vector;
  using RowVector = typename Types::RowVector;
  using TotalVector = typename Types::TotalVector;
  using TotalInts = typename Types::TotalInts;
  using IndexVector = typename Types::IndexVector;
  using Base::chain_cost_;
  using Base::dot_cost_;
  using Base::ensure_normal;
  using Base::ensure_ycol;
  using Base::m_;
  using Base::mnorm_;
  using Base::n_;
  using Base::normal_dot;
  using Base::row_values;
  using Base::settings_;
  using Base::transformed_rhs;
  using Base::ycache_;

  QpWorkingSet(int n, int m, const QpSettings& settings)
      : Base(n, m, settings),
        yw_(n, n),
        ldl_(n),
        gram_(n),
        lam_(n),
        zb_(n),
        zr_(m),
        ay_(n + m),
        state_(n + m),
        ws_(n) {
    yw_.setZero();
    gram_.setZero();
    lam_.setZero();
    zb_.setZero();
    zr_.setZero();
    ay_.setZero();
    state_.setZero();
    ws_.setZero();
  }

  int working_set_size() const noexcept { return q_; }

  void clear_working_set() noexcept {
    for (int j = 0; j < q_; ++j) state_(ws_(j)) = 0;
    q_ = 0;
    ldl_.clear();
  }

  // Tries to append constraint k (side) to W with multiplier lam0; false if its
  // normal is dependent on W (then ldl_ holds the pending direction).
  bool try_append(int k, int side, double lam0) noexcept {
    ensure_normal(k);
    ensure_ycol(k);
    const auto y = ycache_.col(k);
    // Gram column n̂_jᵀ n̂_k (signed) = side_j · side · c_jᵀ y_k / ‖m_j‖: free for
    // bounds, one dot product per row, or all of A y_k at once through the
    // base-row recurrence (row_values) when the members' rows cost more
    auto r = gram_.head(q_);
    long direct = 0;
    for (int j = 0; j < q_; ++j)
      if (ws_(j) >= n_) direct += dot_cost_(ws_(j) - n_);
    if (direct > chain_cost_) {
      row_values(y, ay_);
      for (int j = 0; j < q_; ++j) {
        const int w = ws_(j);
        r(j) = side * state_(w) * (w < n_ ? y(w) : ay_(w)) / mnorm_(w);
      }
    } else {
      for (int j = 0; j < q_; ++j) {
        const int w = ws_(j);
        r(j) = side * state_(w) * normal_dot(w, y) / mnorm_(w);
      }
    }
    const double pivot = ldl_.prepare_append(r, normal_dot(k, y) / mnorm_(k));
    // n independent members span the space: anything more is dependent
    if (!(pivot > settings_.singular_tolerance) || q_ == n_) return false;
    yw_.col(q_) = side * y;
    ldl_.commit_append(pivot, -transformed_rhs(k, side));
    ws_(q_) = k;
    lam_(q_) = lam0;
    state_(k) = side;
    ++q_;
    return true;
  }

  void remove_member(int j) noexcept {
    state_(ws_(j)) = 0;
    ldl_.remove(j);
    for (int i = j; i + 1 < q_; ++i) {
      ws_(i) = ws_(i + 1);
      lam_(i) = lam_(i + 1);
      yw_.col(i) = yw_.col(i + 1);
    }
    --q_;
  }

  MatNN yw_;  // columns of ycache_ for the working set, times the member's side
  GramLdl<NV> ldl_;
  Vector gram_, lam_;  // Gram column scratch; the members' (scaled) multipliers λ̂
  Vector zb_;          // multipliers of the bounds in original units (after a solve)
  RowVector zr_;       // multipliers of the rows in original units (after a solve)
  TotalVector ay_;     // scratch: A y_k (tail)
  TotalInts state_;    // per constraint: +1 upper side in W, -1 lower, 0 not in W
  IndexVector ws_;     // the members, in order of entry
  int q_ = 0;          // |W|
};

}  // namespace cotrack::detail
