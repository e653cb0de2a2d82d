#pragma once
// Dense, strictly convex QP solver with warm start, for the condensed NMPC QP
//
//   min_x ½ xᵀ H x + gᵀ x   s.t.  lb ≤ x ≤ ub,  lbA ≤ A x ≤ ubA.
//
// Method: dual active set (Goldfarb & Idnani, "A numerically stable dual method
// for solving strictly convex quadratic programs", Math. Prog. 27, 1983), in the
// form of DAQP (Arnström, Bemporad & Axehill, "A dual active-set solver for
// embedded quadratic programming using recursive LDLᵀ updates", IEEE TAC 67(8),
// 2022). With H = L Lᵀ and u = Lᵀ x + L⁻¹ g the QP becomes a least-distance
// problem min ½‖u‖² s.t. n̂_kᵀ u ≤ e_k with unit normals n̂_k = L⁻¹c_k/‖L⁻¹c_k‖
// (c_k = e_i for a bound, a_kᵀ for a row; each constraint on its active side).
// The dual iterates are multipliers λ ≥ 0 on a working set W; the only
// factorisation kept besides L is LDLᵀ of the working set's Gram matrix
// G = [n̂_jᵀ n̂_k] (size |W|, detail/gram_ldl.hpp).
//
// This header is the solver's public face; its parts are layers under qp/,
// each built on the one before (docs/qp.md walks through them):
//   qp/qp_settings.hpp, qp/qp_info.hpp   settings; status and residuals
//   qp/constraint_rows.hpp               bounds, rows of A, their structure scan
//   qp/transformed_normals.hpp           Cholesky factor of H, normals n̂_k, y_k
//   qp/working_set.hpp                   W and its Gram-factor updates
//   qp/warm_start.hpp                    rebuilding / refreshing W at a solve
//   qp/infeasibility_certificate.hpp     Farkas certificate, checked before "Infeasible"
//   qp/dual_iteration.hpp                ratio test, pricing, KKT residuals
//
// Why this method for cotrack's NMPC:
// - It needs no feasible starting point: the unconstrained minimiser x₀ = -H⁻¹g
//   is the start, and each step adds the constraint that is most violated,
//   measured as distance in the u-space ((c_kᵀx - b_k)/‖L⁻¹c_k‖); on the
//   reference QPs that needs 87 instead of 251 changes (di_nu4) compared with
//   raw violations.
// - A Gauss-Newton Hessian changes every control step, so every solve pays one
//   Cholesky factorisation (n³/6 multiply-adds) anyway; a primal method such as
//   qpOASES would also have to rebuild its null-space factorisation. Here a warm
//   start rebuilds y_k for the |W| members in one blocked triangular solve and
//   the |W| x |W| Gram factor, then usually stops after one pricing pass.
// - Simple bounds are cheap: their values are entries of x (no matrix product
//   in the pricing), their Gram entries c_jᵀ y_k are single entries of y_k (rows
//   need one dot product), and L⁻¹ e_i is a substitution on the trailing block.
// - Normals are computed lazily and kept until H or A change;
//   `resolve_same_matrices` reuses L, those normals, the y_k and the Gram factor
//   outright (O(n² + mn) per change).
// - The vector kernels (detail/qp_kernels.hpp) fuse four columns per pass;
//   Eigen's dynamic-size routines spent more time in dispatch than arithmetic
//   at these sizes.
// - Degeneracy is handled as in DAQP: a constraint whose normal lies in the span
//   of the working set (duplicate or dependent rows) is added after the
//   multipliers are moved along the null direction until one working-set member
//   leaves; if none can leave, the problem is infeasible: the Farkas
//   certificate this gives is verified in the original data first, and one that
//   fails the check (a dependence that was numerical only) gives
//   NumericalFailure after one cold retry with H + εI, never Infeasible.
//   Equality rows (lbA = ubA) and fixed variables (lb = ub) enter first and never
//   leave; their multipliers may take either sign.
// - A singular or nearly singular H (an LP's zero block, a tiny diagonal
//   regularisation: x₀ = -H⁻¹g would lie beyond double precision's reach of the
//   solution) is factored with a diagonal shift ε and the shift's bias removed
//   by proximal-point iterations (warm re-solves with g - ε x_k), as DAQP does;
//   see QpSettings::hessian_regularization. The NMPC's positive definite QPs
//   (squared pivots ≥ 2.9e-6 of max(1, H_ii), per column) never take this path.
//
// Invariants between steps: λ ≥ 0 on the inequalities of W, the members'
// normals are linearly independent (Gram pivots > singular_tolerance), and the
// dual objective -½‖Σ λ_k side_k n̂_k‖² - e_Wᵀ λ never decreases, so the
// method terminates unless degenerate zero-length steps cycle. As a safeguard,
// after 8 such steps in a row the entering and leaving constraints are chosen
// by smallest index (Bland's rule) until the multipliers move again; the
// iteration cap stays the final bound.
//
// Sign convention of the multipliers (original units): H x + g + z_b + Aᵀ z_A = 0
// with z > 0 where an upper bound is active, z < 0 where a lower bound is, 0 else.

#include "cotrack/solve/detail/qp_storage.hpp"
#include "cotrack/solve/qp/dual_iteration.hpp"
#include "cotrack/solve/qp/qp_info.hpp"
#include "cotrack/solve/qp/qp_settings.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cotrack {

/// Dense dual active-set QP solver (see the file comment for the method).
/// NV, NC: compile-time numbers of variables and general rows, or Eigen::Dynamic;
/// matrices too large for the stack are heap-allocated once, in the constructor.
/// solve(), set_matrices() and resolve_same_matrices() never allocate and never
/// throw; the object is not thread-safe (one solver per thread).
template <int NV = Eigen::Dynamic, int NC = Eigen::Dynamic>
class ActiveSetQp : private detail::QpDualIteration<NV, NC> {
  using Base = detail::QpDualIteration<NV, NC>;
  static constexpr int NT = detail::qp_size_sum(NV, NC);

 public:
  using Vector = Eigen::Matrix<double, NV, 1>;     ///< one entry per variable
  using RowVector = Eigen::Matrix<double, detail::qp_vector_size(NC), 1>;  ///< one entry per general row
  /// Per constraint (n bounds first, then m rows): +1 upper side in the working
  /// set, -1 lower side, 0 not in it.
  using StateVector = Eigen::Matrix<int, NT, 1>;
  /// Per constraint (n bounds first, then m rows): a Farkas weight.
  using CertificateVector = Eigen::Matrix<double, NT, 1>;

  /// Allocates all storage for n variables and m general rows. Throws
  /// std::invalid_argument on bad settings or sizes (n ≥ 1, m ≥ 0, and equal to
  /// NV, NC where those are fixed). Construction is the only place that throws.
  explicit ActiveSetQp(int n = NV, int m = NC, const QpSettings& settings = {})
      : Base(check_n(n), check_m(m), checked(settings)), prev_(n) {
    prev_.setZero();
  }

  /// Solves the QP with new H and A (copied: the arguments need not outlive the
  /// call). H is symmetric and only its lower triangle is read (the strict upper
  /// triangle may hold anything). ±kQpInfinity or ±inf mean no bound;
  /// lb = ub and lbA = ubA are equalities; lb > ub, a lower bound at +∞ or an
  /// upper bound at -∞ (beyond ∓kQpInfinity) gives Infeasible. Warm-starts
  /// from the working set left by the previous solve (or given with
  /// set_working_set), with its multipliers as the dual start; cold on the first
  /// call and after reset(). Cost: one Cholesky factorisation, then per
  /// active-set change O(n² + mn) (see the file comment).
  QpInfo solve(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::VectorXd>& g,
               const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::VectorXd>& lb,
               const Eigen::Ref<const Eigen::VectorXd>& ub, const Eigen::Ref<const Eigen::VectorXd>& lbA,
               const Eigen::Ref<const Eigen::VectorXd>& ubA) noexcept {
    const QpStatus mats = load_matrices(H, A);
    if (mats != QpStatus::Solved) return fail(mats);
    const QpStatus data = load_vectors(g, lb, ub, lbA, ubA);
    if (data != QpStatus::Solved) return fail(data);
    rebuild_working_set();
    return run_checked();
  }

  /// Preparation phase of a real-time iteration: takes new H and A, factorises
  /// H and rebuilds the warm working set's factors for them (with the previous
  /// bounds), so that the following resolve_same_matrices(g, bounds) — the
  /// feedback phase, once the new state is known — costs only its O(n² + mn)
  /// per active-set change. Returns Solved when the matrices are accepted, else
  /// InvalidInput (sizes, NaN/inf) or NumericalFailure (H indefinite even after
  /// regularisation); then resolve_same_matrices() returns InvalidInput.
  QpStatus set_matrices(const Eigen::Ref<const Eigen::MatrixXd>& H,
                        const Eigen::Ref<const Eigen::MatrixXd>& A) noexcept {
    const QpStatus mats = load_matrices(H, A);
    if (mats != QpStatus::Solved) {
      fail(mats);
      return mats;
    }
    rebuild_working_set();  // right-hand sides are refreshed by the resolve
    return QpStatus::Solved;
  }

  /// set_matrices(H, A) with the general rows A of the last set_matrices() or
  /// solve() that passed its size checks: their copy and structure scan, O(mn)
  /// and memory-bound, are reused (the NMPC's rotor-force rows never change).
  /// InvalidInput if no rows were loaded before, or for set_matrices()'s reasons.
  QpStatus set_hessian(const Eigen::Ref<const Eigen::MatrixXd>& H) noexcept {
    const QpStatus mats = rows_loaded_ ? load_hessian(H) : QpStatus::InvalidInput;
    if (mats != QpStatus::Solved) {
      matrices_valid_ = false;
      fail(mats);
      return mats;
    }
    rebuild_working_set();
    return QpStatus::Solved;
  }

  /// Same as solve() for new g and bounds, with H and A declared identical to
  /// the previous solve's: the Cholesky factor, the transformed normals and the
  /// working set's Gram factor are reused, so a warm re-solve costs O(n² + mn)
  /// per active-set change and nothing else. InvalidInput if there was no
  /// successful factorisation before.
  QpInfo resolve_same_matrices(const Eigen::Ref<const Eigen::VectorXd>& g,
                               const Eigen::Ref<const Eigen::VectorXd>& lb,
                               const Eigen::Ref<const Eigen::VectorXd>& ub,
                               const Eigen::Ref<const Eigen::VectorXd>& lbA,
                               const Eigen::Ref<const Eigen::VectorXd>& ubA) noexcept {
    if (!matrices_valid_) return fail(QpStatus::InvalidInput);
    const QpStatus data = load_vectors(g, lb, ub, lbA, ubA);
    if (data != QpStatus::Solved) return fail(data);
    if (user_set_ || ldl_.size() != working_set_size()) {
      rebuild_working_set();
    } else {
      refresh_working_set();
    }
    return run_checked();
  }

  /// Forgets the working set: the next solve starts cold.
  void reset() noexcept {
    clear_working_set();
    user_set_ = false;
  }

  /// The last solution (or best iterate, see QpStatus).
  const Vector& solution() const noexcept { return x_; }
  /// Multipliers of the simple bounds (sign convention in the file comment).
  const Vector& bound_multipliers() const noexcept { return zb_; }
  /// Multipliers of the general rows.
  const RowVector& row_multipliers() const noexcept { return zr_; }
  /// The working set after the last solve, per constraint (bounds, then rows).
  const StateVector& working_set() const noexcept { return state_; }

  /// Sets the working set the next solve starts from (same layout as
  /// working_set(): +1 upper, -1 lower, 0 inactive). Entries whose bound is
  /// infinite, and members linearly dependent on earlier ones, are dropped then.
  /// Returns false (and changes nothing) if the size is wrong.
  bool set_working_set(const Eigen::Ref<const Eigen::VectorXi>& state) noexcept {
    if (state.size() != n_ + m_) return false;
    this->set_user_working_set(state);
    return true;
  }

  /// n, the number of variables (and of simple bounds).
  int num_variables() const noexcept { return n_; }
  /// m, the number of general rows.
  int num_constraints() const noexcept { return m_; }
  /// The settings validated at construction.
  const QpSettings& settings() const noexcept { return settings_; }
  /// True if the last factorisation had to regularise H (it was singular or
  /// nearly so; the proximal-point iterations then solve the QP with H itself).
  bool hessian_was_regularized() const noexcept { return regularized_; }

  /// After a solve that returned Infeasible: a Farkas certificate y, one entry
  /// per constraint (bounds, then rows), y_k > 0 on the upper side, y_k < 0 on
  /// the lower side, with Σ_k y_k c_k = 0 (to rounding) and Σ_{y_k>0} y_k ub_k +
  /// Σ_{y_k<0} y_k lb_k < 0, checked by the solver before it said Infeasible
  /// (docs/qp.md). Zero after any other status, and when the infeasibility is
  /// lb_k > ub_k for one constraint k, or a side at the wrong infinity
  /// (lb_k ≥ kQpInfinity, ub_k ≤ -kQpInfinity): those bounds prove it alone.
  const CertificateVector& infeasibility_certificate() const noexcept { return this->cert_; }

 private:
  using Base::a_;
  using Base::clear_working_set;
  using Base::eps_;
  using Base::factorize;
  using Base::g_;
  using Base::gq_;
  using Base::h_;
  using Base::hi_;
  using Base::ldl_;
  using Base::lo_;
  using Base::m_;
  using Base::n_;
  using Base::rebuild_working_set;
  using Base::refresh_working_set;
  using Base::regularized_;
  using Base::run;
  using Base::scan_rows;
  using Base::settings_;
  using Base::state_;
  using Base::unconstrained_minimizer;
  using Base::user_set_;
  using Base::working_set_size;
  using Base::x0_;
  using Base::x_;
  using Base::zb_;
  using Base::zr_;
  using Base::cached_;
  using Base::ycached_;

  static int check_n(int n) {
    if (n < 1) throw std::invalid_argument("ActiveSetQp: the number of variables must be >= 1");
    if (NV != Eigen::Dynamic && n != NV)
      throw std::invalid_argument("ActiveSetQp: n differs from the compile-time size NV");
    return n;
  }
  static int check_m(int m) {
    if (m < 0) throw std::invalid_argument("ActiveSetQp: the number of rows must be >= 0");
    if (NC != Eigen::Dynamic && m != NC)
      throw std::invalid_argument("ActiveSetQp: m differs from the compile-time size NC");
    return m;
  }
  static QpSettings checked(const QpSettings& s) {
    if (const char* msg = s.validate()) throw std::invalid_argument(msg);
    return s;
  }

  // ---- setup ---------------------------------------------------------------

  // Copies and factorises H, copies A, invalidates the normals' caches.
  QpStatus load_matrices(const Eigen::Ref<const Eigen::MatrixXd>& H, const Eigen::Ref<const Eigen::MatrixXd>& A) noexcept {
    matrices_valid_ = false;
    if (H.rows() != n_ || H.cols() != n_ || A.rows() != m_ || (m_ > 0 && A.cols() != n_))
      return QpStatus::InvalidInput;
    a_ = A;
    scan_rows();
    rows_loaded_ = true;
    return load_hessian(H);
  }

  // H into h_ and its factorisation, with the rows already loaded.
  QpStatus load_hessian(const Eigen::Ref<const Eigen::MatrixXd>& H) noexcept {
    matrices_valid_ = false;
    if (H.rows() != n_ || H.cols() != n_) return QpStatus::InvalidInput;
    // The lower triangle only: the factorisation needs no more and the residuals
    // use it as a selfadjoint view; h_'s strict upper triangle stays zero.
    h_.template triangularView<Eigen::Lower>() = H;
    // NaN or inf in H stops the factorisation; only then is H scanned for them
    if (!factorize()) return h_.allFinite() ? QpStatus::NumericalFailure : QpStatus::InvalidInput;
    cached_.setZero();
    ycached_.setZero();
    matrices_valid_ = true;
    return QpStatus::Solved;
  }

  // Copies g and the bounds, checks them, and computes x₀ = -H⁻¹g and the
  // constraint values v₀ there.
  QpStatus load_vectors(const Eigen::Ref<const Eigen::VectorXd>& g, const Eigen::Ref<const Eigen::VectorXd>& lb,
                        const Eigen::Ref<const Eigen::VectorXd>& ub, const Eigen::Ref<const Eigen::VectorXd>& lbA,
                        const Eigen::Ref<const Eigen::VectorXd>& ubA) noexcept {
    if (g.size() != n_ || lb.size() != n_ || ub.size() != n_ || lbA.size() != m_ || ubA.size() != m_)
      return QpStatus::InvalidInput;
    if (!g.allFinite()) return QpStatus::InvalidInput;
    g_ = g;
    gq_ = g;
    lo_.head(n_) = lb;
    hi_.head(n_) = ub;
    lo_.tail(m_) = lbA;
    hi_.tail(m_) = ubA;
    // A lower bound at +∞ (≥ kQpInfinity) or an upper bound at -∞ excludes
    // every x, as crossing bounds do: Infeasible, proved by that side alone.
    bool infeasible = false;
    for (int k = 0; k < n_ + m_; ++k) {
      const double lo = lo_(k), hi = hi_(k);
      if (std::isnan(lo) || std::isnan(hi)) return QpStatus::InvalidInput;
      if (lo > hi || lo >= kQpInfinity || hi <= -kQpInfinity) infeasible = true;
    }
    // NaN or inf in A shows up in A x₀; only then is A scanned
    if (!unconstrained_minimizer()) return a_.allFinite() ? QpStatus::NumericalFailure : QpStatus::InvalidInput;
    return infeasible ? QpStatus::Infeasible : QpStatus::Solved;
  }

  // run_proximal() and the final check: Solved only if the result's relative
  // KKT residual (QpDualIteration::finish, in the original data) is within
  // acceptance_tolerance.
  QpInfo run_checked() noexcept {
    QpInfo info = run_proximal();
    if (info.status == QpStatus::Solved && !(info.relative_residual <= settings_.acceptance_tolerance))
      info.status = QpStatus::NumericalFailure;
    return info;
  }

  // run(), then for a regularised (nearly singular) H the proximal-point
  // iterations x_{k+1} = argmin ½xᵀ(H + εI)x + (g - εx_k)ᵀx s.t. constraints,
  // each a warm re-solve with the same factorisation; their fixed point solves
  // the QP with H itself. An infeasibility that run() could not certify is
  // retried once, cold, with H + εI (better conditioned normals, the cure
  // when a nearly dependent working set misled the dual iteration); if that
  // does not settle it the status stays NumericalFailure.
  QpInfo run_proximal() noexcept {
    if (eps_ > 0.0) set_proximal_thresholds();
    QpInfo info = run();
    int total = info.iterations;
    if (this->uncertified_ && !regularized_ && settings_.hessian_regularization > 0.0) {
      if (!factorize(true)) return info;
      cached_.setZero();
      ycached_.setZero();
      gq_ = g_;
      if (!unconstrained_minimizer()) return info;
      clear_working_set();
      set_proximal_thresholds();
      info = run();
      total += info.iterations;
      info.iterations = total;
    }
    if (eps_ <= 0.0 || info.status != QpStatus::Solved) return info;
    for (int k = 0; k < settings_.max_proximal_iterations; ++k) {
      prev_ = x_;
      gq_ = g_ - eps_ * prev_;
      if (!unconstrained_minimizer()) {
        info.status = QpStatus::NumericalFailure;
        return info;
      }
      set_proximal_thresholds();
      refresh_working_set();
      info = run();
      total += info.iterations;
      info.iterations = total;
      if (info.status != QpStatus::Solved) return info;
      // stationarity residual of the original QP, ε (x_k - x_{k+1}), entry by
      // entry against its own scale (a single large |g_i| must not hide the
      // others' residuals); the iterate may also stop moving (an LP's vertex)
      if (proximal_converged()) return info;
    }
    info.status = QpStatus::MaxIterations;
    return info;
  }

  // ε |x_{k+1,i} - x_{k,i}| ≤ proximal_tolerance · max(1, |g_i|, |(H x_{k+1})_i|)
  // for every i.
  bool proximal_converged() noexcept {
    this->work_.noalias() = h_.template selfadjointView<Eigen::Lower>() * x_;
    const double tol = settings_.proximal_tolerance;
    for (int i = 0; i < n_; ++i) {
      const double scale = std::max({1.0, std::abs(g_(i)), std::abs(this->work_(i))});
      if (eps_ * std::abs(x_(i) - prev_(i)) > tol * scale) return false;
    }
    return true;
  }

  // The proximal subproblem's pricing thresholds, raised by the rounding
  // noise of x = x₀ - Σ λ y for its far-away x₀ (see set_noise_thresholds).
  void set_proximal_thresholds() noexcept {
    this->set_noise_thresholds(std::max(x0_.cwiseAbs().maxCoeff(), x_.cwiseAbs().maxCoeff()));
  }

  // Early exit on bad data: lb > ub or a side at the wrong infinity
  // (Infeasible, solution() = x₀, those bounds being their own certificate)
  // or invalid input (working set dropped, solution() unchanged).
  QpInfo fail(QpStatus status) noexcept {
    QpInfo info;
    info.status = status;
    this->clear_certificate();
    if (status == QpStatus::Infeasible) {
      x_ = x0_;
    } else {
      clear_working_set();
    }
    return info;
  }

  Vector prev_;                  // proximal-point scratch: the previous iterate
  bool matrices_valid_ = false;  // H factorised and A loaded: resolve_same_matrices may run
  bool rows_loaded_ = false;     // a_ and its scan are consistent (see set_hessian)
};

}  // namespace cotrack
