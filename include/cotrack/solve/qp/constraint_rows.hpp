#pragma once
// Row storage of the dense QP solver: the bounds of all n + m constraints, the
// general rows A with their structure scan (packed non-zeros, base-row
// differences), and the products with A that the pricing needs.
//
// Condensed-MPC rows (cumulative sums of the inputs) are sparse and each is an
// earlier row plus one entry; A's non-zeros are packed per row and such rows
// are stored as that difference, so A x costs about one multiply-add per row.

#include "cotrack/solve/detail/qp_kernels.hpp"
#include "cotrack/solve/detail/qp_storage.hpp"
#include "cotrack/solve/qp/qp_settings.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>

namespace cotrack::detail {

/// Bottom layer of ActiveSetQp: sizes, settings, bounds lo ≤ [x; A x] ≤ hi and
/// the rows of A in the forms that make c_kᵀ y and A x cheap. Constraint k is
/// the simple bound on x_k for k < n, row k - n of A otherwise.
template <int NV, int NC>
class QpConstraintRows {
 protected:
  using Types = QpSolverTypes<NV, NC>;
  using MatMN = typename Types::MatMN;
  using IndexMatMN = typename Types::IndexMatMN;
  using RowInts = typename Types::RowInts;
  using RowVector = typename Types::RowVector;
  using TotalVector = typename Types::TotalVector;
  using IndexVector = typename Types::IndexVector;

  /// Storage for n variables and m rows; sizes and settings are checked by the caller.
  QpConstraintRows(int n, int m, const QpSettings& settings)
      : n_(n),
        m_(m),
        settings_(settings),
        a_(m, n),
        avals_(m, n),
        aidx_(m, n),
        dvals_(m, n),
        didx_(m, n),
        lo_(n + m),
        hi_(n + m),
        scale_(n + m),
        thresh_(n + m),
        norm1_(n + m),
        rstart_(m),
        rend_(m),
        annz_(m),
        sparse_(m),
        base_(m),
        dnnz_(m),
        dot_cost_(m),
        chain_scale_(m),
        first_row_(n) {
    a_.setZero();
    avals_.setZero();
    aidx_.setZero();
    dvals_.setZero();
    didx_.setZero();
    lo_.setConstant(-std::numeric_limits<double>::infinity());
    hi_.setConstant(std::numeric_limits<double>::infinity());
    scale_.setOnes();
    thresh_.setConstant(settings_.primal_tolerance);
    norm1_.setOnes();
    rstart_.setZero();
    rend_.setZero();
    annz_.setZero();
    sparse_.setZero();
    base_.setConstant(-1);
    dnnz_.setZero();
    dot_cost_.setZero();
    chain_scale_.setZero();
    first_row_.setConstant(-1);
  }

  static bool finite_bound(double b) noexcept { return std::abs(b) < kQpInfinity; }
  bool is_equality(int k) const noexcept { return lo_(k) == hi_(k); }
  double bound_of(int k, int side) const noexcept { return side > 0 ? hi_(k) : lo_(k); }

  // Per row: largest |coefficient| (tolerance scale), the first and one past
  // the last non-zero column, and the non-zeros packed (values and columns).
  // Condensed MPC rows (cumulative sums of the inputs) have one non-zero per
  // input and step, a quarter or less of their profile; such rows use the
  // packed form in dot products. Moreover each such row is the previous
  // cumulative sum plus one entry: a row that differs from the last row with
  // the same first column in at most half its non-zeros keeps that difference
  // (base_, dvals_, didx_), so that A x costs about one entry per row.
  void scan_rows() noexcept {
    long covered = 0;
    bool any_sparse = false;
    first_row_.setConstant(-1);
    chain_cost_ = m_;
    for (int r = 0; r < m_; ++r) {
      const double* row = a_.row(r).data();
      int first = 0, last = n_;
      while (first < n_ && row[first] == 0.0) ++first;
      while (last > first && row[last - 1] == 0.0) --last;
      double s = 0.0, s1 = 0.0;
      int nnz = 0;
      double* vals = avals_.row(r).data();
      int* idx = aidx_.row(r).data();
      for (int j = first; j < last; ++j) {
        const double a = row[j];
        if (a == 0.0) continue;
        s = std::max(s, std::abs(a));
        s1 += std::abs(a);
        vals[nnz] = a;
        idx[nnz] = j;
        ++nnz;
      }
      if (nnz == 0) first = last = 0;
      scale_(n_ + r) = s > 0.0 ? s : 1.0;
      norm1_(n_ + r) = s1;
      rstart_(r) = first;
      rend_(r) = last;
      annz_(r) = nnz;
      sparse_(r) = 2 * nnz < last - first ? 1 : 0;
      // rough cost of one dot product with the row (a gathered entry costs
      // about four contiguous ones)
      dot_cost_(r) = sparse_(r) ? nnz : (last - first + 3) / 4;
      covered += last - first;
      any_sparse = any_sparse || sparse_(r);
      base_(r) = -1;
      chain_scale_(r) = scale_(n_ + r);
      if (nnz == 0) continue;
      const int p = first_row_(first);
      first_row_(first) = r;
      // A difference from p is kept only if no row on p's chain has a
      // coefficient beyond twice this row's largest: out[r] = out[p] + (a_r -
      // a_p) x then rounds like the direct product (times the chain's length),
      // while a base row's huge entries that a_r lacks would cancel in it and
      // leave garbage (a fuzzed row with -5e303 beside rows of 0.05).
      if (p < 0 || chain_scale_(p) > 2.0 * s) continue;
      const double* prow = a_.row(p).data();
      const int lo = std::min(first, rstart_(p)), hi = std::max(last, rend_(p));
      double* dv = dvals_.row(r).data();
      int* di = didx_.row(r).data();
      int d = 0;
      for (int j = lo; j < hi && 2 * d <= nnz; ++j) {
        if (row[j] == prow[j]) continue;
        dv[d] = row[j] - prow[j];
        di[d] = j;
        ++d;
      }
      if (2 * d <= nnz) {
        base_(r) = p;
        dnnz_(r) = d;
        chain_scale_(r) = std::max(s, chain_scale_(p));
      }
    }
    for (int r = 0; r < m_; ++r) chain_cost_ += base_(r) >= 0 ? dnnz_(r) : dot_cost_(r);
    thresh_.head(n_).setConstant(settings_.primal_tolerance);
    thresh_.tail(m_) = settings_.primal_tolerance * scale_.tail(m_);
    dense_rows_ = !any_sparse && 4 * covered >= 3 * static_cast<long>(m_) * n_;
    noisy_thresholds_ = false;
  }

  // Violation thresholds raised by the rounding noise of computing c_kᵀx for
  // |x| up to `magnitude` (the proximal subproblems' unconstrained minimiser
  // is far from their solution, ‖g‖/ε): a constraint is violated only when it
  // exceeds its bound by more than primal_tolerance · scale_k +
  // 1e-15 · magnitude · ‖c_k‖₁. magnitude 0 restores scan_rows' thresholds.
  void set_noise_thresholds(double magnitude) noexcept {
    const double noise = 1e-15 * magnitude;
    thresh_.head(n_).setConstant(settings_.primal_tolerance + noise);
    thresh_.tail(m_) = settings_.primal_tolerance * scale_.tail(m_) + noise * norm1_.tail(m_);
    noisy_thresholds_ = magnitude > 0.0;
  }

  // a_rᵀ y over the row's non-zeros (packed when sparse, else its profile).
  double row_dot(int r, const double* y) const noexcept {
    if (sparse_(r)) {
      const double* v = avals_.row(r).data();
      const int* idx = aidx_.row(r).data();
      const int nnz = annz_(r);
      double sum = 0.0;
      for (int t = 0; t < nnz; ++t) sum += v[t] * y[idx[t]];
      return sum;
    }
    const int s = rstart_(r);
    return dot1(y + s, a_.row(r).data() + s, rend_(r) - s);
  }

  // Σ_j |a_rj y_j| over the row's non-zeros: the size of the terms whose
  // rounding a_rᵀy carries.
  double row_abs_dot(int r, const double* y) const noexcept {
    double sum = 0.0;
    if (sparse_(r)) {
      const double* v = avals_.row(r).data();
      const int* idx = aidx_.row(r).data();
      for (int t = 0, nnz = annz_(r); t < nnz; ++t) sum += std::abs(v[t] * y[idx[t]]);
      return sum;
    }
    const double* a = a_.row(r).data();
    for (int j = rstart_(r), e = rend_(r); j < e; ++j) sum += std::abs(a[j] * y[j]);
    return sum;
  }

  // c_kᵀ y for constraint k (a unit vector for a bound).
  template <class V>
  double normal_dot(int k, const V& y) const noexcept {
    if (k < n_) return y(k);
    return row_dot(k - n_, y.data());
  }

  // v.tail(m) = A x, skipping zeros and reusing the base rows' values.
  template <class X, class V>
  void row_values(const X& x, V& v) const noexcept {
    if (m_ == 0) return;
    if (dense_rows_) {
      v.tail(m_).noalias() = a_ * x;
      return;
    }
    const double* xd = x.data();
    double* out = v.data() + n_;
    const int* base = base_.data();
    const int* dnnz = dnnz_.data();
    const long ldd = dvals_.outerStride(), ldi = didx_.outerStride();
    for (int r = 0; r < m_; ++r) {
      const int p = base[r];
      if (p < 0) {
        out[r] = row_dot(r, xd);
        continue;
      }
      const double* dv = dvals_.data() + r * ldd;
      const int* di = didx_.data() + r * ldi;
      double sum = out[p];
      for (int t = 0, d = dnnz[r]; t < d; ++t) sum += dv[t] * xd[di[t]];
      out[r] = sum;
    }
  }

  int n_, m_;
  QpSettings settings_;
  MatMN a_;
  MatMN avals_;       // row r: A's non-zeros of row r, packed (annz_(r) of them)
  IndexMatMN aidx_;   // their columns
  MatMN dvals_;       // row r: a_r - a_base(r), packed (dnnz_(r) entries) ...
  IndexMatMN didx_;   // ... and their columns
  TotalVector lo_, hi_;      // [lb; lbA], [ub; ubA]
  TotalVector scale_;        // largest |coefficient| per constraint (1 for a bound)
  TotalVector thresh_;       // violation thresholds: primal_tolerance · scale_ (+ noise, see above)
  TotalVector norm1_;        // ‖c_k‖₁ per constraint (1 for a bound)
  bool noisy_thresholds_ = false;
  RowInts rstart_, rend_;    // non-zero column range per row
  RowInts annz_, sparse_;    // non-zeros; 1: use the packed form
  RowInts base_, dnnz_;      // earlier row r differs from (-1: none)
  RowInts dot_cost_;         // cost estimate of a_rᵀy
  RowVector chain_scale_;    // largest |coefficient| over a row and its chain of base rows
  long chain_cost_ = 0;      // cost estimate of all of A y through row_values
  IndexVector first_row_;    // scan_rows scratch: last row with a given first column
  bool dense_rows_ = false;  // products with A as one dense matrix-vector product
};

}  // namespace cotrack::detail
