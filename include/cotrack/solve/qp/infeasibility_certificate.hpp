#pragma once
// Farkas certificates of the dense QP solver. The constraints lo ≤ c_kᵀx ≤ hi
// admit no x exactly when weights y (one per constraint; y_k > 0 on the upper
// side, y_k < 0 on the lower side) exist with Σ_k y_k c_k = 0 and
// s = Σ_{y_k>0} y_k hi_k + Σ_{y_k<0} y_k lo_k < 0: the weighted sum of the
// constraints then reads 0 ≤ s. The dual iteration finds such y when a
// violated constraint's normal is a combination of the working set's with no
// member able to leave; this layer forms y from that combination and checks
// it numerically in the original data before the solver may say Infeasible,
// so that an ill-conditioned Gram factor can never turn a feasible problem
// into a claim of infeasibility.

#include "cotrack/solve/detail/qp_kernels.hpp"
#include "cotrack/solve/detail/qp_storage.hpp"
#include "cotrack/solve/qp/warm_start.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

namespace cotrack::detail {

/// Sixth layer of ActiveSetQp: the certificate y (see the file comment), built
/// and verified on the solve's infeasible exits.
template <int NV, int NC>
class QpInfeasibilityCertificate : public QpWarmStart<NV, NC> {
 protected:
  using Base = QpWarmStart<NV, NC>;
  using Types = QpSolverTypes<NV, NC>;
  using Vector = typename Types::Vector;
  using TotalVector = typename Types::TotalVector;
  using Base::a_;
  using Base::finite_bound;
  using Base::hi_;
  using Base::lo_;
  using Base::m_;
  using Base::mnorm_;
  using Base::n_;
  using Base::q_;
  using Base::rend_;
  using Base::rstart_;
  using Base::scale_;
  using Base::state_;
  using Base::ws_;

  QpInfeasibilityCertificate(int n, int m, const QpSettings& settings)
      : Base(n, m, settings), cert_(n + m), resid_(n) {
    cert_.setZero();
    resid_.setZero();
  }

  // Constraint k (side) is violated and side_k n̂_k = Σ_j z_j side_j n̂_j over W
  // with z_j ≤ 0 on every inequality member: in x-space side_k c_k / ‖m_k‖ =
  // Σ_j z_j side_j c_j / ‖m_j‖, so y_k = side_k / ‖m_k‖, y_j = -z_j side_j / ‖m_j‖.
  template <class Z>
  void certificate_from_dependence(int k, int side, const Z& z) noexcept {
    cert_.setZero();
    cert_set_ = true;
    cert_(k) = side / mnorm_(k);
    for (int j = 0; j < q_; ++j) cert_(ws_(j)) -= z(j) * state_(ws_(j)) / mnorm_(ws_(j));
  }

  // A (numerically) zero row violated on the given side is its own certificate.
  void certificate_from_zero_row(int k, int side) noexcept {
    cert_.setZero();
    cert_set_ = true;
    cert_(k) = side;
  }

  // Checks y in the original data. r = Σ y_k c_k is formed; wherever the
  // simple bound of x_i on the side opposite to r_i is finite, y_i -= r_i
  // removes r_i (the weighted box), so what remains of r lies on directions
  // in which x is unbounded and must vanish to rounding: ‖r‖∞ ≤ 1e-9 Σ|y_k|
  // ‖c_k‖∞. Then s must be negative beyond rounding: s < -1e-12 (Σ|y_k b_k| +
  // Σ|y_k| ‖c_k‖∞). Every weight must sit on a finite bound. On success y is
  // kept (infeasibility_certificate()); on failure it is cleared.
  bool verify_certificate() noexcept {
    if (!cert_.allFinite()) return reject();
    resid_ = cert_.head(n_);
    double weight = 0.0;
    for (int k = 0; k < n_ + m_; ++k) {
      const double w = cert_(k);
      if (w == 0.0) continue;
      weight += std::abs(w) * scale_(k);
      if (k < n_) continue;
      const int r = k - n_, s = rstart_(r);
      axpy1(resid_.data() + s, a_.row(r).data() + s, w, rend_(r) - s);
    }
    if (!(weight > 0.0)) return reject();
    for (int i = 0; i < n_; ++i) {
      const double ri = resid_(i);
      if (ri == 0.0) continue;
      const double w = cert_(i) - ri;
      if (finite_bound(w > 0.0 ? hi_(i) : lo_(i))) {
        cert_(i) = w;
        resid_(i) = 0.0;
      }
    }
    if (resid_.cwiseAbs().maxCoeff() > 1e-9 * weight) return reject();
    double s = 0.0, size = weight;
    for (int k = 0; k < n_ + m_; ++k) {
      const double w = cert_(k);
      if (w == 0.0) continue;
      const double b = w > 0.0 ? hi_(k) : lo_(k);
      if (!finite_bound(b)) return reject();
      s += w * b;
      size += std::abs(w * b);
    }
    if (!(s < -1e-12 * size)) return reject();
    return true;
  }

  bool reject() noexcept {
    clear_certificate();
    return false;
  }

  // Zero y (at the start of every solve; a no-op unless y was set).
  void clear_certificate() noexcept {
    if (!cert_set_) return;
    cert_.setZero();
    cert_set_ = false;
  }

  TotalVector cert_;  // the certificate y of the last Infeasible exit (else zero)
  bool cert_set_ = false;
  Vector resid_;      // Σ y_k c_k while verifying
};

}  // namespace cotrack::detail
