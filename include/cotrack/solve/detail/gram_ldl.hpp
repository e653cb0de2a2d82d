#pragma once
// LDLᵀ factorisation of the Gram matrix G = Nᵀ N of the working set's
// constraint normals (columns of N, in the transformed space of the dual
// active-set solver), updated when a constraint joins or leaves the set.

#include "cotrack/solve/detail/qp_kernels.hpp"
#include "cotrack/solve/detail/qp_storage.hpp"

#include <Eigen/Core>

#include <algorithm>

namespace cotrack::detail {

/// G = L D Lᵀ with L unit lower triangular, D > 0, for up to `capacity` members.
/// Also keeps a right-hand side b (one entry per member) and the forward
/// substitution y = L⁻¹ b of its leading entries, so that repeated solves
/// G λ = b after appending members cost one backward substitution
/// (the forward part of the unchanged leading block is reused).
template <int NMax>
class GramLdl {
 public:
  using Matrix = QpMatrix<NMax, NMax>;
  using Vector = Eigen::Matrix<double, NMax, 1>;

  explicit GramLdl(int capacity)
      : l_(capacity, capacity), d_(capacity), b_(capacity), y_(capacity), pending_(capacity),
        work_(capacity) {
    l_.setZero();
    d_.setZero();
    b_.setZero();
    y_.setZero();
  }

  /// Number of members q.
  int size() const noexcept { return q_; }
  /// Forgets every member.
  void clear() noexcept {
    q_ = 0;
    y_valid_ = 0;
  }

  /// First half of an append: r = Nᵀ n_new (Gram column against the current
  /// members, length q), gamma = n_newᵀ n_new. Computes l = D⁻¹ L⁻¹ r and returns
  /// the new pivot gamma - lᵀ D l; a pivot near zero means n_new is linearly
  /// dependent on the members (then `pending_direction` gives the combination).
  template <class R>
  double prepare_append(const Eigen::MatrixBase<R>& r, double gamma) noexcept {
    auto y = work_.head(q_);
    y = r;
    forward_solve(l_.data(), l_.outerStride(), nullptr, y.data(), 0, q_);
    pending_.head(q_) = y.cwiseQuotient(d_.head(q_));
    return gamma - y.dot(pending_.head(q_));
  }

  /// Second half of an append: makes the prepared member number q with the
  /// given pivot and right-hand-side entry.
  void commit_append(double pivot, double rhs) noexcept {
    l_.row(q_).head(q_) = pending_.head(q_).transpose();
    d_(q_) = pivot;
    b_(q_) = rhs;
    ++q_;
  }

  /// After prepare_append: z = G⁻¹ r, the coefficients with N z = n_new when
  /// n_new lies in the span of the members.
  template <class Z>
  void pending_direction(Eigen::MatrixBase<Z>& z) noexcept {
    work_.head(q_) = pending_.head(q_);
    backward_solve(l_.data(), l_.outerStride(), nullptr, work_.data(), q_);
    z = work_.head(q_);
  }

  /// Sets the right-hand-side entry of member i.
  void set_rhs(int i, double value) noexcept {
    b_(i) = value;
    y_valid_ = std::min(y_valid_, i);
  }
  double rhs(int i) const noexcept { return b_(i); }

  /// lambda = G⁻¹ b for the stored right-hand side.
  template <class V>
  void solve_rhs(Eigen::MatrixBase<V>& lambda) noexcept {
    const long ld = l_.outerStride();
    if (y_valid_ < q_) {
      // forward substitution of the entries f..q-1 only (appends keep the rest)
      const int f = y_valid_, k = q_ - f;
      double* y = y_.data();
      for (int i = f; i < q_; ++i) y[i] = b_(i);
      const double* lf = l_.data() + f;  // row f of column 0
      int c = 0;
      for (; c + 4 <= f; c += 4)
        fused_axpy4(y + f, lf + c * ld, lf + (c + 1) * ld, lf + (c + 2) * ld, lf + (c + 3) * ld, -y[c], -y[c + 1],
                    -y[c + 2], -y[c + 3], k);
      for (; c < f; ++c) axpy1(y + f, lf + c * ld, -y[c], k);
      forward_solve(l_.data() + f * ld + f, ld, nullptr, y + f, 0, k);
      y_valid_ = q_;
    }
    work_.head(q_) = y_.head(q_).cwiseQuotient(d_.head(q_));
    backward_solve(l_.data(), ld, nullptr, work_.data(), q_);
    lambda = work_.head(q_);
  }

  /// Removes member j (0 ≤ j < q). Deleting row and column j of G leaves the
  /// trailing block as L₃₃ D₃ L₃₃ᵀ + d_j l₃₂ l₃₂ᵀ, a rank-one update done with
  /// method C1 of Gill, Golub, Murray and Saunders (1974), O((q - j)²).
  void remove(int j) noexcept {
    const int t = q_ - j - 1;  // members after j
    if (t > 0) {
      auto w = work_.head(t);
      w = l_.col(j).segment(j + 1, t);
      double alpha = d_(j);
      for (int i = 0; i < t; ++i) {
        const int c = j + 1 + i;  // column of L in the trailing block
        const double p = w(i);
        const double dnew = d_(c) + alpha * p * p;
        const double beta = p * alpha / dnew;
        alpha = d_(c) * alpha / dnew;
        d_(c) = dnew;
        const int len = t - i - 1;
        if (len > 0) rank_one_step(w.data() + i + 1, l_.col(c).data() + c + 1, p, beta, len);
      }
      // Shift rows j+1..q-1 up by one in the columns before j ...
      for (int c = 0; c < j; ++c) {
        double* col = l_.col(c).data();
        std::copy(col + j + 1, col + q_, col + j);
      }
      // ... and the trailing block up and left by one.
      for (int c = j + 1; c < q_; ++c) {
        const double* src = l_.col(c).data();
        double* dst = l_.col(c - 1).data();
        std::copy(src + c + 1, src + q_, dst + c);
      }
      std::copy(d_.data() + j + 1, d_.data() + q_, d_.data() + j);
      std::copy(b_.data() + j + 1, b_.data() + q_, b_.data() + j);
    }
    --q_;
    y_valid_ = std::min(y_valid_, j);
  }

  /// Replaces member j's normal n_j by -n_j: G → S G S with S = diag(±1), so
  /// row and column j of L change sign, D stays.
  void flip_sign(int j) noexcept {
    l_.row(j).head(j) *= -1.0;
    l_.col(j).segment(j + 1, q_ - j - 1) *= -1.0;
    y_valid_ = std::min(y_valid_, j);
  }

  /// Smallest pivot of D (1 for an empty set): a conditioning indicator.
  double min_pivot() const noexcept { return q_ > 0 ? d_.head(q_).minCoeff() : 1.0; }

 private:
  // w -= p l, then l += beta w (the updated w), over len entries.
  static void rank_one_step(double* w, double* l, double p, double beta, int len) noexcept {
    using namespace Eigen::internal;
    const QpPacket pp = pset1<QpPacket>(-p), pb = pset1<QpPacket>(beta);
    int i = 0;
    for (; i + kQpPacket <= len; i += kQpPacket) {
      const QpPacket li = ploadu<QpPacket>(l + i);
      const QpPacket wi = pmadd(li, pp, ploadu<QpPacket>(w + i));
      pstoreu(w + i, wi);
      pstoreu(l + i, pmadd(wi, pb, li));
    }
    for (; i < len; ++i) {
      w[i] -= p * l[i];
      l[i] += beta * w[i];
    }
  }

  Matrix l_;
  Vector d_, b_, y_, pending_, work_;
  int q_ = 0;
  int y_valid_ = 0;
};

}  // namespace cotrack::detail
