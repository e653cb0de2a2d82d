#pragma once
// Gauss-Newton SQP real-time iteration (Diehl's RTI), generic in the problem:
//
//   prepare()      shift the last solution by one control period, linearise
//                  and condense into a dense QP, factorise its Hessian;
//   feedback(m)    embed the measurement m, solve the QP warm-started from the
//                  previous active set, apply the full step.
//
// The driver owns the QP solver and the iteration's state (is there a plan, is
// it linearised, is a shift due); it knows nothing of cameras, covariances or
// multirotors. The problem (RtiProblem) owns the plan and the QP's data.

#include <chrono>
#include <concepts>

#include "cotrack/solve/active_set_qp.hpp"

namespace cotrack {

/// What the real-time iteration needs of a problem: a plan it can initialise
/// from a measurement, shift, linearise and condense into a QP (H lower
/// triangle, rows A), the QP's vectors for a measurement, and a way to apply a
/// solution. `tracking::TrackingProblem` is one.
template <class P>
concept RtiProblem = requires(P p, const P cp, const typename P::Measurement& m, const Eigen::VectorXd& solution) {
  typename P::Cost;
  p.initialize(m);
  p.shift();
  { p.linearize() } -> std::same_as<bool>;
  p.condense();
  { cp.hessian() } -> std::convertible_to<const Eigen::MatrixXd&>;
  { cp.constraints() } -> std::convertible_to<const Eigen::MatrixXd&>;
  { cp.constraint_rows_fixed() } -> std::same_as<bool>;
  { cp.linearization_finite() } -> std::same_as<bool>;
  p.set_qp_vectors(m);
  { cp.gradient() } -> std::convertible_to<const Eigen::VectorXd&>;
  { cp.lower_bounds() } -> std::convertible_to<const Eigen::VectorXd&>;
  { cp.upper_bounds() } -> std::convertible_to<const Eigen::VectorXd&>;
  { cp.row_lower_bounds() } -> std::convertible_to<const Eigen::VectorXd&>;
  { cp.row_upper_bounds() } -> std::convertible_to<const Eigen::VectorXd&>;
  { p.drop_soft_rows() } -> std::same_as<bool>;
  p.take_step(solution);
  { cp.last_step() } -> std::convertible_to<const Eigen::VectorXd&>;
  { p.apply_step(m) } -> std::same_as<bool>;
  { cp.step_accurate() } -> std::same_as<bool>;
  { cp.cost() } -> std::convertible_to<typename P::Cost>;
};

/// How an iteration ended.
enum class RtiStatus {
  Ok,                ///< QP solved, step applied
  QpIterationLimit,  ///< QP capped; its best iterate (clipped to the bounds) was applied
  QpInaccurate,      ///< QP solved, but the applied step misses a row (P::step_accurate)
  QpFailed,          ///< QP infeasible or failed: nothing applied, the plan is not to be trusted
  NumericalFailure   ///< the linearisation or the step was not finite: the plan was dropped
};

/// What one feedback did (Cost: the problem's cost breakdown).
template <class Cost>
struct RtiReport {
  RtiStatus status = RtiStatus::Ok;
  QpStatus qp_status = QpStatus::Solved;
  int qp_iterations = 0;           ///< summed over SQP iterations
  int sqp_iterations = 0;
  bool soft_rows_dropped = false;  ///< the QP was infeasible and solved again without the soft rows
  Cost cost{};                     ///< at the last linearisation (zero if none was made)
  double step_norm = 0;            ///< ‖Δu‖ of the last QP step
  double prepare_us = 0, linearize_us = 0, condense_us = 0, qp_us = 0;
};

/// The real-time iteration over a problem P (one driver per problem).
template <RtiProblem P>
class RtiDriver {
 public:
  using Report = RtiReport<typename P::Cost>;

  /// A QP of `variables` variables and `rows` rows.
  RtiDriver(int variables, int rows, const QpSettings& settings) : qp_(variables, rows, settings) {}

  /// True once a plan exists (after the first successful feedback).
  bool initialized() const { return initialized_; }
  /// The plan's data changed (weights, target, ...): linearise again before the next solve.
  void invalidate() { prepared_ = false; }
  /// Forget the plan: the next feedback starts from P::initialize.
  void reset() noexcept {
    initialized_ = false;
    prepared_ = false;
    matrices_loaded_ = false;
    qp_.reset();
  }
  /// After a rejected call: the plan moves on by one period at the next
  /// preparation, as after a solved step.
  void follow_plan() { pending_shift_ = initialized_; }
  /// Without a solve: moves a plan due to be shifted on by one period now.
  void skip_period(P& p) {
    if (initialized_ && pending_shift_) {
      p.shift();
      prepared_ = false;
    }
  }

  /// Preparation: shifts the plan if due, linearises and condenses. True also
  /// when there is no plan yet (nothing to do); false on a numerical failure.
  bool prepare(P& p) noexcept {
    const auto t0 = Clock::now();
    if (!initialized_) return true;
    if (pending_shift_) {
      p.shift();
      pending_shift_ = false;
    }
    const bool ok = linearize_and_condense(p);
    last_prepare_us_ = micros(t0);
    return ok;
  }

  /// Feedback with measurement m: `iterations` SQP iterations (1 = RTI). On
  /// QpFailed nothing was applied and the caller is to reset() after using the
  /// plan's shifted input; on NumericalFailure the plan is already dropped.
  Report feedback(P& p, const typename P::Measurement& m, int iterations) noexcept {
    Report r;
    r.prepare_us = last_prepare_us_;
    r.linearize_us = last_linearize_us_;
    r.condense_us = last_condense_us_;
    if (!initialized_) {
      p.initialize(m);
      qp_.reset();
      initialized_ = true;
      prepared_ = false;
      pending_shift_ = false;
      const auto tp = Clock::now();
      if (!linearize_and_condense(p)) return failed(r);
      r.prepare_us = micros(tp);
      r.linearize_us = last_linearize_us_;
      r.condense_us = last_condense_us_;
    } else if (!prepared_) {
      if (!linearize_and_condense(p)) return failed(r);
    }
    r.cost = p.cost();
    for (int it = 0; it < iterations; ++it) {
      if (it > 0 && !linearize_and_condense(p)) return failed(r);
      const auto tq = Clock::now();
      p.set_qp_vectors(m);
      QpInfo info = solve(p);
      if (info.status == QpStatus::Infeasible && p.drop_soft_rows()) {
        const int first_iterations = info.iterations;
        info = solve(p);
        info.iterations += first_iterations;
        r.soft_rows_dropped = true;
      }
      r.qp_us += micros(tq);
      r.qp_iterations += info.iterations;
      r.qp_status = info.status;
      r.sqp_iterations = it + 1;
      const bool usable = (info.status == QpStatus::Solved || info.status == QpStatus::MaxIterations) &&
                          qp_.solution().allFinite();
      if (!usable) {
        r.status = RtiStatus::QpFailed;
        return r;
      }
      p.take_step(qp_.solution());
      r.step_norm = p.last_step().norm();
      if (!p.apply_step(m)) {
        qp_.reset();
        matrices_loaded_ = false;
        return failed(r);
      }
      r.cost = p.cost();
      if (info.status == QpStatus::MaxIterations) r.status = RtiStatus::QpIterationLimit;
      else if (!p.step_accurate()) r.status = RtiStatus::QpInaccurate;
      prepared_ = false;
    }
    pending_shift_ = true;
    return r;
  }

  /// The QP solver (multipliers and working set of the last solve).
  const ActiveSetQp<>& qp() const { return qp_; }
  /// Times of the last preparation and its parts [µs].
  double last_prepare_us() const { return last_prepare_us_; }
  double last_linearize_us() const { return last_linearize_us_; }
  double last_condense_us() const { return last_condense_us_; }

 private:
  using Clock = std::chrono::steady_clock;
  static double micros(Clock::time_point t0) {
    return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  }

  Report failed(Report r) {
    initialized_ = false;
    r.status = RtiStatus::NumericalFailure;
    return r;
  }

  /// Linearise and condense, then factor the new Hessian now, in the
  /// preparation phase: feedback only re-solves. When the rows never change the
  /// QP keeps its copy and scan of them.
  bool linearize_and_condense(P& p) {
    const auto t0 = Clock::now();
    if (!p.linearize()) return false;
    last_linearize_us_ = micros(t0);
    const auto t1 = Clock::now();
    p.condense();
    const bool rows_unchanged = p.constraint_rows_fixed() && rows_in_qp_;
    const QpStatus loaded = rows_unchanged ? qp_.set_hessian(p.hessian()) : qp_.set_matrices(p.hessian(), p.constraints());
    matrices_loaded_ = loaded == QpStatus::Solved;
    rows_in_qp_ = rows_in_qp_ || matrices_loaded_;
    last_condense_us_ = micros(t1);
    if (!p.linearization_finite()) return false;
    prepared_ = true;
    return true;
  }

  QpInfo solve(const P& p) {
    return matrices_loaded_ ? qp_.resolve_same_matrices(p.gradient(), p.lower_bounds(), p.upper_bounds(),
                                                        p.row_lower_bounds(), p.row_upper_bounds())
                            : qp_.solve(p.hessian(), p.gradient(), p.constraints(), p.lower_bounds(),
                                        p.upper_bounds(), p.row_lower_bounds(), p.row_upper_bounds());
  }

  ActiveSetQp<> qp_;
  double last_prepare_us_ = 0, last_linearize_us_ = 0, last_condense_us_ = 0;
  bool initialized_ = false;
  bool prepared_ = false;
  bool pending_shift_ = false;
  bool matrices_loaded_ = false;
  bool rows_in_qp_ = false;  // the QP holds the problem's current rows
};

}  // namespace cotrack
