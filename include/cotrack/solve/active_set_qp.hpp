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
// G = [n̂_jᵀ n̂_k] (size |W|, detail/gram_ldl.hpp). One step: solve G λ* = -e_W;
// if an inequality's λ* < 0, move λ towards λ* until the first one reaches zero
// and drop it; otherwise x = x₀ - Σ side_k λ_k y_k (y_k = H⁻¹c_k/‖L⁻¹c_k‖), and
// the most violated constraint joins W.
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
// - Normals are computed lazily, only for constraints that are ever violated or
//   in W, and kept until H or A change; `resolve_same_matrices` reuses L, those
//   normals, the y_k and the Gram factor outright (O(n² + mn) per change).
//   When many normals are needed (a cold start), L⁻¹ is formed once (n³/6):
//   then a bound's normal is a column of L⁻¹ and a row's is a combination of
//   the columns of its non-zeros, instead of a substitution each.
// - Condensed-MPC rows (cumulative sums of the inputs) are sparse and each is
//   an earlier row plus one entry; A's non-zeros are packed per row and such
//   rows are stored as that difference, so A x costs about one multiply-add
//   per row (scan_rows).
// - The vector kernels (detail/qp_kernels.hpp) fuse four columns per pass;
//   Eigen's dynamic-size routines spent more time in dispatch than arithmetic
//   at these sizes.
// - Degeneracy is handled as in DAQP: a constraint whose normal lies in the span
//   of the working set (duplicate or dependent rows) is added after the
//   multipliers are moved along the null direction until one working-set member
//   leaves; if none can leave, the problem is infeasible (a Farkas certificate).
//   Equality rows (lbA = ubA) and fixed variables (lb = ub) enter first and never
//   leave; their multipliers may take either sign.
// - A positive semi-definite H is factored with a small diagonal shift ε and
//   the shift's bias removed by proximal-point iterations (warm re-solves with
//   g - ε x_k), as DAQP does; see QpSettings::hessian_regularization.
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

#include "cotrack/solve/detail/dense_cholesky.hpp"
#include "cotrack/solve/detail/gram_ldl.hpp"
#include "cotrack/solve/detail/qp_kernels.hpp"
#include "cotrack/solve/detail/qp_storage.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cotrack {

/// Bounds with |b| ≥ kQpInfinity (or ±inf) are absent.
inline constexpr double kQpInfinity = 1e20;

/// Settings of ActiveSetQp, validated once by its constructor.
struct QpSettings {
  /// Most active-set changes (additions plus removals of a constraint) in one
  /// solve; when reached, the solve returns MaxIterations with its last iterate.
  /// The warm-start rebuild of a given working set is not counted. Default 10000.
  int max_iterations = 10000;
  /// A constraint is violated when it exceeds its bound by more than
  /// primal_tolerance x (its row's largest |coefficient|; 1 for a simple bound),
  /// i.e. by more than primal_tolerance in the units of x. Default 1e-9.
  double primal_tolerance = 1e-9;
  /// A working-set inequality leaves when its (scaled) multiplier λ_k ‖L⁻¹c_k‖
  /// would drop below -dual_tolerance. Default 1e-12.
  double dual_tolerance = 1e-12;
  /// When H is not numerically positive definite (a Cholesky pivot below
  /// pivot_tolerance · max(1, max_i H_ii)), the solver factors
  /// H + ε I with ε = hessian_regularization · max(1, max_i H_ii) instead and
  /// removes the bias by proximal-point iterations: it re-solves (warm, same
  /// factorisation) with g - ε x_k until the original QP's stationarity
  /// residual ε ‖x_{k+1} - x_k‖∞ is at most 1e-3 · primal_tolerance ·
  /// max(1, ‖g‖∞), so the result solves the positive semi-definite QP itself.
  /// 0 disables this: such an H then gives
  /// NumericalFailure. Default 1e-7: a larger ε conditions the factorisation
  /// better but needs more proximal iterations.
  double hessian_regularization = 1e-7;
  /// Most proximal-point re-solves for a positive semi-definite H; if they do
  /// not settle, the status is MaxIterations. Default 200.
  int max_proximal_iterations = 200;
  /// Relative Cholesky pivot size below which H counts as singular. Default 1e-13.
  double pivot_tolerance = 1e-13;
  /// A new constraint whose unit normal (in the transformed space) has squared
  /// distance below this from the span of the working set counts as linearly
  /// dependent on it. Default 1e-12.
  double singular_tolerance = 1e-12;

  /// nullptr if every field is valid, else a message naming the bad field.
  const char* validate() const {
    if (max_iterations < 0) return "QpSettings: max_iterations must be >= 0";
    if (max_proximal_iterations < 0) return "QpSettings: max_proximal_iterations must be >= 0";
    if (!(primal_tolerance > 0.0) || !std::isfinite(primal_tolerance))
      return "QpSettings: primal_tolerance must be positive and finite";
    if (!(dual_tolerance > 0.0) || !std::isfinite(dual_tolerance))
      return "QpSettings: dual_tolerance must be positive and finite";
    if (!(hessian_regularization >= 0.0) || !std::isfinite(hessian_regularization))
      return "QpSettings: hessian_regularization must be >= 0 and finite";
    if (!(pivot_tolerance > 0.0) || !(pivot_tolerance < 1.0))
      return "QpSettings: pivot_tolerance must lie in (0, 1)";
    if (!(singular_tolerance > 0.0) || !(singular_tolerance < 1.0))
      return "QpSettings: singular_tolerance must lie in (0, 1)";
    return nullptr;
  }
};

/// Outcome of a solve.
enum class QpStatus {
  Solved,            ///< KKT conditions hold within the tolerances.
  MaxIterations,     ///< Iteration cap reached; solution() is the last dual iterate.
  Infeasible,        ///< The constraints admit no x (incl. lb > ub); solution() is the last iterate.
  NumericalFailure,  ///< H is indefinite even after regularisation, or the data produce NaN.
  InvalidInput,      ///< Wrong sizes, NaN/inf in H, g or A, NaN bounds, or no matrices to reuse.
};

/// Human-readable name of a status.
inline const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::Solved: return "Solved";
    case QpStatus::MaxIterations: return "MaxIterations";
    case QpStatus::Infeasible: return "Infeasible";
    case QpStatus::NumericalFailure: return "NumericalFailure";
    case QpStatus::InvalidInput: return "InvalidInput";
  }
  return "Unknown";
}

/// What a solve did and how well the result satisfies the KKT conditions
/// (residuals in original units, with the original H, computed after the solve).
struct QpInfo {
  QpStatus status = QpStatus::InvalidInput;
  int iterations = 0;                     ///< active-set changes (adds + removes)
  double objective = 0.0;                 ///< ½ xᵀ H x + gᵀ x
  double stationarity_residual = 0.0;     ///< ‖H x + g + z_b + Aᵀ z_A‖∞
  double primal_residual = 0.0;           ///< largest bound or row violation (constraint units)
  double dual_residual = 0.0;             ///< largest wrong-signed multiplier
  double complementarity_residual = 0.0;  ///< largest |z_k| · distance of c_kᵀx to its active bound
  int active_bounds = 0;                  ///< simple bounds in the final working set
  int active_rows = 0;                    ///< general rows in the final working set
};

/// Dense dual active-set QP solver (see the file comment for the method).
/// NV, NC: compile-time numbers of variables and general rows, or Eigen::Dynamic;
/// matrices too large for the stack are heap-allocated once, in the constructor.
/// solve(), set_matrices() and resolve_same_matrices() never allocate and never
/// throw; the object is not thread-safe (one solver per thread).
template <int NV = Eigen::Dynamic, int NC = Eigen::Dynamic>
class ActiveSetQp {
  static constexpr int NT = detail::qp_size_sum(NV, NC);

 public:
  using Vector = Eigen::Matrix<double, NV, 1>;     ///< one entry per variable
  using RowVector = Eigen::Matrix<double, detail::qp_vector_size(NC), 1>;  ///< one entry per general row
  /// Per constraint (n bounds first, then m rows): +1 upper side in the working
  /// set, -1 lower side, 0 not in it.
  using StateVector = Eigen::Matrix<int, NT, 1>;

  /// Allocates all storage for n variables and m general rows. Throws
  /// std::invalid_argument on bad settings or sizes (n ≥ 1, m ≥ 0, and equal to
  /// NV, NC where those are fixed). Construction is the only place that throws.
  explicit ActiveSetQp(int n = NV, int m = NC, const QpSettings& settings = {})
      : n_(check_n(n)),
        m_(check_m(m)),
        settings_(checked(settings)),
        h_(n, n),
        l_(n, n),
        linv_(n, n),
        inv_diag_(n),
        a_(m, n),
        avals_(m, n),
        aidx_(m, n),
        dvals_(m, n),
        didx_(m, n),
        mcache_(n, n + m),
        ycache_(n, n + m),
        yw_(n, n),
        ldl_(n),
        g_(n),
        gq_(n),
        prev_(n),
        x0_(n),
        x_(n),
        work_(n),
        gram_(n),
        lam_(n),
        lamstar_(n),
        zb_(n),
        zr_(m),
        lo_(n + m),
        hi_(n + m),
        v0_(n + m),
        v_(n + m),
        mnorm_(n + m),
        scale_(n + m),
        thresh_(n + m),
        viol_(n + m),
        ay_(n + m),
        cached_(n + m),
        ycached_(n + m),
        state_(n + m),
        ws_(n),
        queue_(n),
        rstart_(m),
        rend_(m),
        annz_(m),
        sparse_(m),
        base_(m),
        dnnz_(m),
        dot_cost_(m),
        first_row_(n),
        user_state_(n + m),
        cand_(n + m),
        cand_side_(n + m),
        cand_lam_(n + m) {
    h_.setZero();
    l_.setZero();
    linv_.setZero();
    inv_diag_.setZero();
    a_.setZero();
    avals_.setZero();
    aidx_.setZero();
    dvals_.setZero();
    didx_.setZero();
    mcache_.setZero();
    ycache_.setZero();
    yw_.setZero();
    g_.setZero();
    gq_.setZero();
    prev_.setZero();
    x0_.setZero();
    x_.setZero();
    work_.setZero();
    gram_.setZero();
    lam_.setZero();
    lamstar_.setZero();
    zb_.setZero();
    lo_.setConstant(-std::numeric_limits<double>::infinity());
    hi_.setConstant(std::numeric_limits<double>::infinity());
    zr_.setZero();
    v0_.setZero();
    v_.setZero();
    mnorm_.setOnes();
    scale_.setOnes();
    thresh_.setConstant(settings_.primal_tolerance);
    viol_.setZero();
    ay_.setZero();
    cached_.setZero();
    ycached_.setZero();
    state_.setZero();
    ws_.setZero();
    queue_.setZero();
    rstart_.setZero();
    rend_.setZero();
    annz_.setZero();
    sparse_.setZero();
    base_.setConstant(-1);
    dnnz_.setZero();
    dot_cost_.setZero();
    first_row_.setConstant(-1);
    user_state_.setZero();
    cand_.setZero();
    cand_side_.setZero();
    cand_lam_.setZero();
  }

  /// Solves the QP with new H and A (copied: the arguments need not outlive the
  /// call). H is symmetric and only its lower triangle is read (the strict upper
  /// triangle may hold anything). ±kQpInfinity or ±inf mean no bound;
  /// lb = ub and lbA = ubA are equalities, lb > ub gives Infeasible. Warm-starts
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
    return run_proximal();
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
    return run_proximal();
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
    for (int k = 0; k < n_ + m_; ++k) user_state_(k) = state(k) > 0 ? 1 : (state(k) < 0 ? -1 : 0);
    user_set_ = true;
    return true;
  }

  /// n, the number of variables (and of simple bounds).
  int num_variables() const noexcept { return n_; }
  /// m, the number of general rows.
  int num_constraints() const noexcept { return m_; }
  /// The settings validated at construction.
  const QpSettings& settings() const noexcept { return settings_; }
  /// True if the last factorisation had to regularise H.
  bool hessian_was_regularized() const noexcept { return regularized_; }

 private:
  using MatNN = detail::QpMatrix<NV, NV>;
  using MatMN = detail::QpRowMajorMatrix<NC, NV>;  // rows contiguous: dot products with a_k
  using MatNT = detail::QpMatrix<NV, NT>;

  using TotalVector = Eigen::Matrix<double, NT, 1>;
  using TotalInts = Eigen::Matrix<int, NT, 1>;
  using IndexVector = Eigen::Matrix<int, NV, 1>;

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

  static bool finite_bound(double b) noexcept { return std::abs(b) < kQpInfinity; }
  bool is_equality(int k) const noexcept { return lo_(k) == hi_(k); }
  double bound_of(int k, int side) const noexcept { return side > 0 ? hi_(k) : lo_(k); }
  int working_set_size() const noexcept { return q_; }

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

  // L Lᵀ = H (or H + εI); false if that fails too.
  bool factorize() noexcept {
    const double dmax = std::max(1.0, h_.diagonal().cwiseAbs().maxCoeff());
    l_.template triangularView<Eigen::Lower>() = h_;
    regularized_ = false;
    eps_ = 0.0;
    if (detail::cholesky_in_place(l_, settings_.pivot_tolerance * dmax) >= 0) {
      if (settings_.hessian_regularization <= 0.0) return false;
      eps_ = settings_.hessian_regularization * dmax;
      l_.template triangularView<Eigen::Lower>() = h_;
      l_.diagonal().array() += eps_;
      regularized_ = true;
      if (detail::cholesky_in_place(l_, settings_.pivot_tolerance * eps_) >= 0) return false;
    }
    inv_diag_ = l_.diagonal().cwiseInverse();
    linv_valid_ = false;
    lazy_normals_ = 0;
    return true;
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
    bool infeasible = false;
    for (int k = 0; k < n_ + m_; ++k) {
      const double lo = lo_(k), hi = hi_(k);
      if (std::isnan(lo) || std::isnan(hi) || lo >= kQpInfinity || hi <= -kQpInfinity) return QpStatus::InvalidInput;
      if (lo > hi) infeasible = true;
    }
    // NaN or inf in A shows up in A x₀; only then is A scanned
    if (!unconstrained_minimizer()) return a_.allFinite() ? QpStatus::NumericalFailure : QpStatus::InvalidInput;
    return infeasible ? QpStatus::Infeasible : QpStatus::Solved;
  }

  // x₀ = -(L Lᵀ)⁻¹ gq and v₀ = [x₀; A x₀]; false if not finite.
  bool unconstrained_minimizer() noexcept {
    x0_ = -gq_;
    detail::forward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), x0_.data(), 0, n_);
    detail::backward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), x0_.data(), n_);
    v0_.head(n_) = x0_;
    row_values(x0_, v0_);
    return v0_.allFinite();
  }

  // run(), then for a regularised (semi-definite) H the proximal-point
  // iterations x_{k+1} = argmin ½xᵀ(H + εI)x + (g - εx_k)ᵀx s.t. constraints,
  // each a warm re-solve with the same factorisation; their fixed point solves
  // the QP with H itself.
  QpInfo run_proximal() noexcept {
    QpInfo info = run();
    if (eps_ <= 0.0 || info.status != QpStatus::Solved) return info;
    int total = info.iterations;
    const double stop = 1e-3 * settings_.primal_tolerance * std::max(1.0, g_.cwiseAbs().maxCoeff());
    for (int k = 0; k < settings_.max_proximal_iterations; ++k) {
      prev_ = x_;
      gq_ = g_ - eps_ * prev_;
      if (!unconstrained_minimizer()) {
        info.status = QpStatus::NumericalFailure;
        return info;
      }
      refresh_working_set();
      info = run();
      total += info.iterations;
      info.iterations = total;
      if (info.status != QpStatus::Solved) return info;
      // stationarity residual of the original QP: ε ‖x_{k+1} - x_k‖∞
      if (eps_ * (x_ - prev_).cwiseAbs().maxCoeff() <= stop) return info;
    }
    info.status = QpStatus::MaxIterations;
    return info;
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
        detail::forward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), c, k, n_);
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
        detail::lower_columns_combination(linv_.data(), linv_.outerStride(), aidx_.row(r).data(),
                                          avals_.row(r).data(), annz_(r), c, n_);
      } else {
        const int s = rstart_(r);
        col.segment(s, rend_(r) - s) = a_.row(r).segment(s, rend_(r) - s).transpose();
        detail::forward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), c, s, n_);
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
    detail::lower_inverse(l_.data(), l_.outerStride(), inv_diag_.data(), linv_.data(), linv_.outerStride(), n_);
    linv_valid_ = true;
  }

  // y_k = H⁻¹ c_k / ‖m_k‖ = L⁻ᵀ n̂_k, the x-space direction of constraint k's
  // (scaled) multiplier; c_jᵀ y_k / ‖m_j‖ = n̂_jᵀ n̂_k are its Gram entries.
  // Once per (H, A).
  void ensure_ycol(int k) noexcept {
    if (ycached_(k)) return;
    auto y = ycache_.col(k);
    y = mcache_.col(k);
    detail::backward_solve(l_.data(), l_.outerStride(), inv_diag_.data(), y.data(), n_);
    ycached_(k) = 1;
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
    return detail::dot1(y + s, a_.row(r).data() + s, rend_(r) - s);
  }

  // c_kᵀ y for constraint k (a unit vector for a bound).
  template <class V>
  double normal_dot(int k, const V& y) const noexcept {
    if (k < n_) return y(k);
    return row_dot(k - n_, y.data());
  }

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
      double s = 0.0;
      int nnz = 0;
      double* vals = avals_.row(r).data();
      int* idx = aidx_.row(r).data();
      for (int j = first; j < last; ++j) {
        const double a = row[j];
        if (a == 0.0) continue;
        s = std::max(s, std::abs(a));
        vals[nnz] = a;
        idx[nnz] = j;
        ++nnz;
      }
      if (nnz == 0) first = last = 0;
      scale_(n_ + r) = s > 0.0 ? s : 1.0;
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
      if (nnz == 0) continue;
      const int p = first_row_(first);
      first_row_(first) = r;
      if (p < 0) continue;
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
      }
    }
    for (int r = 0; r < m_; ++r) chain_cost_ += base_(r) >= 0 ? dnnz_(r) : dot_cost_(r);
    thresh_.head(n_).setConstant(settings_.primal_tolerance);
    thresh_.tail(m_) = settings_.primal_tolerance * scale_.tail(m_);
    dense_rows_ = !any_sparse && 4 * covered >= 3 * static_cast<long>(m_) * n_;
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

  // Right-hand side of constraint k on the given side in the u-space:
  // side·n̂_kᵀ u ≤ side·(b_k - c_kᵀx₀)/‖m_k‖.
  double transformed_rhs(int k, int side) const noexcept {
    return side * (bound_of(k, side) - v0_(k)) / mnorm_(k);
  }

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
    detail::lower_solve_matrix_in_place(l_, t);
    for (int j = 0; j < batch; ++j) {
      const int k = queue_(j);
      const double norm = t.col(j).norm();
      if (norm > 1e-150) t.col(j) /= norm;
      mcache_.col(k) = t.col(j);
      mnorm_(k) = norm;
      cached_(k) = 1;
    }
    detail::lower_transpose_solve_matrix_in_place(l_, t);
    for (int j = 0; j < batch; ++j) {
      const int k = queue_(j);
      ycache_.col(k) = t.col(j);
      ycached_(k) = 1;
    }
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

  // ---- the dual active-set iteration ------------------------------------------

  QpInfo run() noexcept {
    const int N = n_ + m_;
    int iter = 0;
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
      bool zero_row_violated = false;
      for (int c = 0; c < violated; ++c) {
        const int k = cand_(c);
        if (!(mnorm_(k) > 1e-150)) {
          zero_row_violated = true;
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
        status = zero_row_violated ? QpStatus::Infeasible : QpStatus::Solved;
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
          if (tj < t || (bland && tj == t && ws_(j) < ws_(out))) {
            t = tj;
            out = j;
          }
        }
        if (out < 0) {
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
        status = QpStatus::Infeasible;
        break;
      }
      ++iter;
    }
    primal_from_multipliers();
    return finish(status, iter);
  }

  // x = x₀ - H⁻¹ Σ_j z_j c_j = x₀ - Σ_j side_j λ̂_j y_j, v = [x; A x].
  void primal_from_multipliers() noexcept {
    x_ = x0_;
    if (q_ > 0) x_.noalias() -= yw_.leftCols(q_) * lam_.head(q_);
    v_.head(n_) = x_;
    row_values(x_, v_);
  }

  // Multipliers in original units and the KKT residuals.
  QpInfo finish(QpStatus status, int iter) noexcept {
    QpInfo info;
    info.status = status;
    info.iterations = iter;
    zb_.setZero();
    zr_.setZero();
    for (int j = 0; j < q_; ++j) {
      const int k = ws_(j);
      const double z = state_(k) * lam_(j) / mnorm_(k);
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
    work_ += g_ + zb_;
    // Aᵀ z_A over the working set's rows only (every other z_A is zero), each over
    // its non-zero profile, instead of a pass over all of A.
    for (int j = 0; j < q_; ++j) {
      const int r = ws_(j) - n_;
      if (r < 0) continue;
      const int s = rstart_(r);
      detail::axpy1(work_.data() + s, a_.row(r).data() + s, zr_(r), rend_(r) - s);
    }
    info.stationarity_residual = work_.cwiseAbs().maxCoeff();
    double primal = 0.0, dual = 0.0, comp = 0.0;
    for (int k = 0; k < n_ + m_; ++k) {
      const double v = v_(k), lo = lo_(k), hi = hi_(k);
      primal = std::max(primal, std::max(v - hi, lo - v));
      const double z = k < n_ ? zb_(k) : zr_(k - n_);
      if (z > 0.0) {
        if (!finite_bound(hi)) dual = std::max(dual, z);
        else comp = std::max(comp, z * std::abs(hi - v));
      } else if (z < 0.0) {
        if (!finite_bound(lo)) dual = std::max(dual, -z);
        else comp = std::max(comp, -z * std::abs(v - lo));
      }
    }
    info.primal_residual = primal;
    info.dual_residual = dual;
    info.complementarity_residual = comp;
    if (status == QpStatus::Solved && !(x_.allFinite() && std::isfinite(info.objective)))
      info.status = QpStatus::NumericalFailure;
    return info;
  }

  // Early exit on bad data: lb > ub (Infeasible, solution() = x₀) or invalid
  // input (working set dropped, solution() unchanged).
  QpInfo fail(QpStatus status) noexcept {
    QpInfo info;
    info.status = status;
    if (status == QpStatus::Infeasible) {
      x_ = x0_;
    } else {
      clear_working_set();
    }
    return info;
  }

  int n_, m_;
  QpSettings settings_;
  MatNN h_, l_;
  MatNN linv_;        // L⁻¹ (lower triangular) when linv_valid_
  Vector inv_diag_;   // 1 / L_jj
  MatMN a_;
  MatMN avals_;       // row r: A's non-zeros of row r, packed (annz_(r) of them)
  detail::QpRowMajorIndexMatrix<NC, NV> aidx_;  // their columns
  MatMN dvals_;       // row r: a_r - a_base(r), packed (dnnz_(r) entries) ...
  detail::QpRowMajorIndexMatrix<NC, NV> didx_;  // ... and their columns

  MatNT mcache_;  // column k: unit normal n̂_k = L⁻¹c_k/‖L⁻¹c_k‖ (when cached_(k))
  MatNT ycache_;  // column k: y_k = H⁻¹ c_k / ‖L⁻¹c_k‖ = L⁻ᵀ n̂_k (when ycached_(k))
  MatNN yw_;      // columns of ycache_ for the working set, times the member's side
  detail::GramLdl<NV> ldl_;
  Vector g_, gq_, prev_, x0_, x_, work_, gram_, lam_, lamstar_, zb_;  // gq_: g of the (proximal) subproblem
  RowVector zr_;
  TotalVector lo_, hi_;  // [lb; lbA], [ub; ubA]
  TotalVector v0_, v_, mnorm_, scale_;
  TotalVector thresh_, viol_, ay_;  // violation thresholds; pricing scratch; A y_k (tail)
  TotalInts cached_, ycached_, state_;
  IndexVector ws_, queue_;
  Eigen::Matrix<int, detail::qp_vector_size(NC), 1> rstart_, rend_;  // non-zero column range per row
  Eigen::Matrix<int, detail::qp_vector_size(NC), 1> annz_, sparse_;  // non-zeros; 1: use the packed form
  Eigen::Matrix<int, detail::qp_vector_size(NC), 1> base_, dnnz_;    // earlier row r differs from (-1: none)
  Eigen::Matrix<int, detail::qp_vector_size(NC), 1> dot_cost_;       // cost estimate of a_rᵀy
  long chain_cost_ = 0;      // cost estimate of all of A y through row_values
  IndexVector first_row_;    // scan_rows scratch: last row with a given first column
  bool dense_rows_ = false;  // products with A as one dense matrix-vector product
  bool linv_valid_ = false;
  int lazy_normals_ = 0;     // normals computed by substitution since the factorisation
  TotalInts user_state_;
  TotalInts cand_, cand_side_;  // rebuild candidates; in run(), the violated constraints
  TotalVector cand_lam_;        // their multipliers; in run(), their violations
  int q_ = 0;
  bool matrices_valid_ = false;
  bool rows_loaded_ = false;  // a_ and its scan are consistent (see set_hessian)
  bool user_set_ = false;
  bool regularized_ = false;
  double eps_ = 0.0;  // regularisation added to H's diagonal (0: none)
};

}  // namespace cotrack
