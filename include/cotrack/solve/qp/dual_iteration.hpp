#pragma once
// The dual active-set iteration of the dense QP solver (Goldfarb & Idnani 1983
// in the form of DAQP, Arnström, Bemporad & Axehill 2022): the ratio test that
// decides which member leaves W, the pricing that decides which violated
// constraint joins, the degenerate (linearly dependent) additions, and the
// residuals of the result.
//
// One step: solve G λ* = -e_W; if an inequality's λ* < 0, move λ towards λ*
// until the first one reaches zero and drop it; otherwise x = x₀ - Σ side_k λ_k
// y_k and the most violated constraint, measured as distance in the u-space
// ((c_kᵀx - b_k)/‖L⁻¹c_k‖), joins W. A constraint whose normal lies in the span
// of W is added after the multipliers are moved along the null direction until
// one member leaves; if none can leave, the problem is infeasible, provided
// the Farkas certificate this yields checks out in the original data
// (qp/infeasibility_certificate.hpp). If it does not, the dependence was
// numerical only (nearly parallel rows met where the dual iterates' x is far
// from the solution, or an ill-conditioned Gram factor): the exit is then a
// NumericalFailure flagged `uncertified_`, never an Infeasible. (Setting such
// a constraint aside and going on was tried: it solved one more of the 240
// generated problems of tests/qp_hard_classes_test.cpp and hit the iteration
// cap on 38 more.)

#include "cotrack/solve/detail/qp_kernels.hpp"
#include "cotrack/solve/detail/qp_storage.hpp"
#include "cotrack/solve/qp/qp_info.hpp"
#include "cotrack/solve/qp/infeasibility_certificate.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace cotrack::detail {

/// Fifth layer of ActiveSetQp: the iteration from a built W to a status, and
/// the multipliers and KKT residuals of its result.
template <int NV, int NC>
class QpDualIteration : public QpInfeasibilityCertificate<NV, NC> {
 protected:
  using Base = QpInfeasibilityCertificate<NV, NC>;
  using Types = QpSolverTypes<NV, NC>;
  using Vector = typename Types::Vector;
  using TotalVector = typename Types::TotalVector;
  using Base::a_;
  using Base::base_;
  using Base::cached_;
  using Base::cand_;
  using Base::cand_lam_;
  using Base::cand_side_;
  using Base::cert_;
  using Base::certificate_from_dependence;
  using Base::certificate_from_zero_row;
  using Base::dense_rows_;
  using Base::ensure_inverse;
  using Base::ensure_normal;
  using Base::finite_bound;
  using Base::g_;
  using Base::h_;
  using Base::hi_;
  using Base::is_equality;
  using Base::lam_;
  using Base::ldl_;
  using Base::lo_;
  using Base::m_;
  using Base::mnorm_;
  using Base::n_;
  using Base::q_;
  using Base::remove_member;
  using Base::rend_;
  using Base::row_values;
  using Base::rstart_;
  using Base::scale_;
  using Base::settings_;
  using Base::state_;
  using Base::thresh_;
  using Base::try_append;
  using Base::verify_certificate;
  using Base::ws_;
  using Base::x0_;
  using Base::yw_;
  using Base::zb_;
  using Base::zr_;

  QpDualIteration(int n, int m, const QpSettings& settings)
      : Base(n, m, settings), x_(n), work_(n), lamstar_(n), v_(n + m), viol_(n + m) {
    x_.setZero();
    work_.setZero();
    lamstar_.setZero();
    v_.setZero();
    viol_.setZero();
  }

  QpInfo run() noexcept {
    const int N = n_ + m_;
    int iter = 0;
    uncertified_ = false;
    this->clear_certificate();

    QpStatus status = QpStatus::MaxIterations;
    // Anti-cycling safeguard: cycling needs a run of zero-length dual steps
    // (degenerate removals); after kStallLimit of them in a row, the entering
    // and leaving constraints are chosen by smallest index (Bland's rule of the
    // simplex method) until the multipliers move again.
    constexpr int kStallLimit = 8;
    int stalled = 0;
    for (;;) {
      const bool bland = stalled >= kStallLimit;
      // 1. multipliers λ* of the equality-constrained problem on W
      auto ls = lamstar_.head(q_);
      ldl_.solve_rhs(ls);
      // 2. an inequality whose multiplier would turn negative blocks the step λ → λ*
      int block = -1;
      double alpha = 1.0;
      for (int j = 0; j < q_; ++j) {
        if (lamstar_(j) >= -settings_.dual_tolerance || is_equality(ws_(j))) continue;
        const double a = lam_(j) / (lam_(j) - lamstar_(j));
        if (a < alpha || (bland && a == alpha && block >= 0 && ws_(j) < ws_(block))) {
          alpha = a;
          block = j;
        }
      }
      if (block >= 0) {
        if (iter >= settings_.max_iterations) break;
        lam_.head(q_) += alpha * (lamstar_.head(q_) - lam_.head(q_));
        remove_member(block);
        ++iter;
        stalled = alpha > 0.0 ? 0 : stalled + 1;
        continue;
      }
      // full step to λ*
      bool moved = false;
      for (int j = 0; j < q_; ++j) {
        const double l = is_equality(ws_(j)) ? lamstar_(j) : std::max(0.0, lamstar_(j));
        moved = moved || l != lam_(j);
        lam_(j) = l;
      }
      if (moved) stalled = 0;
      // 3. primal iterate and the most violated constraint (scaled distance):
      //    first the violated ones (normals of new ones computed together, so
      //    that L⁻¹ is formed when many are needed), then their scores
      primal_from_multipliers();
      int violated = 0, missing = 0;
      // excess over the threshold, vectorised; NaN exactly where v is NaN
      viol_.array() = (v_.array() - hi_.array()).max(lo_.array() - v_.array()) - thresh_.array();
      for (int k = 0; k < N; ++k) {
        const double excess = viol_(k);
        if (!(excess > 0.0)) {
          if (std::isnan(excess) && state_(k) == 0) return finish(QpStatus::NumericalFailure, iter);
          continue;
        }
        if (state_(k) != 0) continue;
        const double up = v_(k) - hi_(k), lo = lo_(k) - v_(k);
        cand_(violated) = k;
        cand_side_(violated) = up >= lo ? 1 : -1;
        cand_lam_(violated) = std::max(up, lo);
        ++violated;
        missing += 1 - cached_(k);
      }
      if (missing > 0) {
        ensure_inverse(missing);
        for (int c = 0; c < violated; ++c) ensure_normal(cand_(c));
      }
      int add = -1, add_side = 0;
      double best = 0.0;
      int zero_row = -1, zero_side = 0;
      for (int c = 0; c < violated; ++c) {
        const int k = cand_(c);
        if (!(mnorm_(k) > 1e-150)) {
          zero_row = k;
          zero_side = cand_side_(c);
          continue;
        }
        const double score = cand_lam_(c) / mnorm_(k);
        if (score > best) {
          best = score;
          add = k;
          add_side = cand_side_(c);
          if (bland) break;  // candidates are in ascending order
        }
      }
      if (add < 0) {
        status = QpStatus::Solved;
        if (zero_row >= 0) {
          certificate_from_zero_row(zero_row, zero_side);
          status = certified();
        }
        break;
      }
      if (iter >= settings_.max_iterations) break;
      // 4. add it; while it depends on W, move λ along the null direction until a
      //    member leaves (no member can leave: infeasible)
      double lam_add = 0.0;
      bool infeasible = false;
      while (!try_append(add, add_side, lam_add)) {
        auto z = lamstar_.head(q_);
        ldl_.pending_direction(z);
        int out = -1;
        double t = std::numeric_limits<double>::infinity();
        for (int j = 0; j < q_; ++j) {
          if (z(j) <= 0.0 || is_equality(ws_(j))) continue;
          const double tj = lam_(j) / z(j);
          if (tj < t || (bland && tj == t && out >= 0 && ws_(j) < ws_(out))) {
            t = tj;
            out = j;
          }
        }
        if (out < 0) {
          certificate_from_dependence(add, add_side, z);
          infeasible = true;
          break;
        }
        lam_.head(q_) -= t * z;
        lam_add += t;
        remove_member(out);
        ++iter;
        stalled = t > 0.0 ? 0 : stalled + 1;
      }
      if (infeasible) {
        status = certified();
        break;
      }
      ++iter;
    }
    primal_from_multipliers();
    return finish(status, iter);
  }

  // Infeasible if the certificate just built checks out, else a flagged
  // NumericalFailure.
  QpStatus certified() noexcept {
    if (verify_certificate()) return QpStatus::Infeasible;
    uncertified_ = true;
    return QpStatus::NumericalFailure;
  }

  // x = x₀ - H⁻¹ Σ_j z_j c_j = x₀ - Σ_j side_j λ̂_j y_j, v = [x; A x].
  void primal_from_multipliers() noexcept {
    x_ = x0_;
    if (q_ > 0) x_.noalias() -= yw_.leftCols(q_) * lam_.head(q_);
    v_.head(n_) = x_;
    row_values(x_, v_);
  }

  // Multipliers in original units and the KKT residuals, absolute and
  // relative (docs/qp.md, "Solved only after a final check").
  QpInfo finish(QpStatus status, int iter) noexcept {
    QpInfo info;
    info.status = status;
    info.iterations = iter;
    zb_.setZero();
    zr_.setZero();
    double z_max = 0.0;
    for (int j = 0; j < q_; ++j) {
      const int k = ws_(j);
      const double z = state_(k) * lam_(j) / mnorm_(k);
      z_max = std::max(z_max, std::abs(z));
      if (k < n_) {
        zb_(k) = z;
        ++info.active_bounds;
      } else {
        zr_(k - n_) = z;
        ++info.active_rows;
      }
    }
    work_.noalias() = h_.template selfadjointView<Eigen::Lower>() * x_;
    info.objective = 0.5 * x_.dot(work_) + g_.dot(x_);
    const auto inf_norm = [](const auto& v) { return v.size() > 0 ? v.cwiseAbs().maxCoeff() : 0.0; };
    const double terms = inf_norm(work_) + inf_norm(g_) + inf_norm(zb_);
    // Aᵀ z_A over the working set's rows only (every other z_A is zero), each over
    // its non-zero profile, instead of a pass over all of A; into lamstar_,
    // free once the iteration has ended.
    auto atz = lamstar_.head(n_);
    atz.setZero();
    for (int j = 0; j < q_; ++j) {
      const int r = ws_(j) - n_;
      if (r < 0) continue;
      const int s = rstart_(r);
      axpy1(atz.data() + s, a_.row(r).data() + s, zr_(r), rend_(r) - s);
    }
    work_ += g_ + zb_ + atz;
    info.stationarity_residual = inf_norm(work_);
    double relative = info.stationarity_residual / (1.0 + terms + inf_norm(atz));
    // The rows that the pricing formed from a base row's value (scan_rows)
    // carry that recursion's rounding: with no row on a chain beyond twice
    // the row's largest coefficient s_r, about 4u·s_r·‖x‖∞ per step, at most
    // m steps. Where that could reach a hundredth of acceptance_tolerance
    // (large x, e.g. a proximal subproblem's), they are formed once more as
    // direct products, O(their non-zeros).
    const double tol = settings_.acceptance_tolerance;
    if (!dense_rows_ && 4.0 * std::numeric_limits<double>::epsilon() * m_ * inf_norm(x_) > 1e-2 * tol)
      for (int r = 0; r < m_; ++r)
        if (base_(r) >= 0) v_(n_ + r) = this->row_dot(r, x_.data());
    // A violation or complementarity gap of constraint k counts against
    // ‖c_k‖∞ + Σ_j |c_kj x_j| + |b_k| (what rounding c_kᵀx - b_k can lose).
    // The row sum costs a pass over the row, so it is formed only where the
    // ratio with |c_kᵀx| in its place (never smaller) exceeds the tolerance:
    // the decision is the same, and a re-solve's check stays one vectorised
    // pass over the n + m constraints plus O(|W|).
    const auto ratio = [&](int k, double residual, double b) {
      const double cheap = residual / (scale_(k) + std::abs(v_(k)) + std::abs(b));
      if (!(cheap > tol) || k < n_) return cheap;
      return residual / (scale_(k) + this->row_abs_dot(k - n_, x_.data()) + std::abs(b));
    };
    // Violations: all at once, and |b_k| dropped too (a larger ratio still),
    // so that only constraints beyond the tolerance are looked at one by one.
    viol_.array() = (v_.array() - hi_.array()).max(lo_.array() - v_.array());
    info.primal_residual = std::max(0.0, viol_.maxCoeff());
    viol_.array() /= scale_.array() + v_.array().abs();
    const double cheap_primal = viol_.maxCoeff();
    if (!(cheap_primal <= tol)) {  // beyond the tolerance at first sight, or some v is NaN
      if (!v_.allFinite()) relative = std::numeric_limits<double>::infinity();  // overflow in A x
      for (int k = 0; k < n_ + m_; ++k) {
        if (!(viol_(k) > tol)) {
          relative = std::max(relative, viol_(k));
          continue;
        }
        const double v = v_(k), lo = lo_(k), hi = hi_(k);
        if (finite_bound(hi) && v > hi) relative = std::max(relative, ratio(k, v - hi, hi));
        if (finite_bound(lo) && v < lo) relative = std::max(relative, ratio(k, lo - v, lo));
      }
    } else {
      relative = std::max(relative, cheap_primal);
    }
    // Multipliers live on the working set only: a wrong side (an absent
    // bound) against 1 + the largest multiplier, complementarity as above.
    const double z_scale = 1.0 + z_max;
    double dual = 0.0, comp = 0.0;
    for (int j = 0; j < q_; ++j) {
      const int k = ws_(j);
      const double z = k < n_ ? zb_(k) : zr_(k - n_);
      if (z == 0.0) continue;
      const double b = z > 0.0 ? hi_(k) : lo_(k), v = v_(k);
      if (!finite_bound(b)) {
        dual = std::max(dual, std::abs(z));
        relative = std::max(relative, std::abs(z) / z_scale);
      } else if (v != b) {
        const double gap = std::abs(z * (b - v));
        comp = std::max(comp, gap);
        relative = std::max(relative, ratio(k, gap / z_scale, b));
      }
    }
    info.dual_residual = dual;
    info.complementarity_residual = comp;
    info.relative_residual = relative;
    if (status == QpStatus::Solved && !(x_.allFinite() && std::isfinite(info.objective)))
      info.status = QpStatus::NumericalFailure;
    return info;
  }

  Vector x_, work_;     // primal iterate; residual scratch
  Vector lamstar_;      // λ* of the equality-constrained problem on W; null directions
  TotalVector v_;       // [x; A x]
  TotalVector viol_;    // pricing scratch: excess of each constraint over its threshold; finish: violations
  bool uncertified_ = false;  // the last run() found an infeasibility it could not certify
};

}  // namespace cotrack::detail
