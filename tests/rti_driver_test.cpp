// Specification of solve/rti_driver.hpp, the real-time iteration, on a problem
// that is not the tracking problem: a two-variable nonlinear least-squares
// plan u minimising ½‖r(u)‖², r(u) = (u0² - t, u1 - u0), t the measurement, with
// a box on u and one row on u0 + u1, in increments Δu around the plan.
// - repeated feedbacks (one Gauss-Newton step each) converge to the analytic
//   minimiser (√t, √t), and to (b, b) when the box bound u0 ≤ b is active;
// - the plan is shifted at each preparation after a feedback, not before;
// - an infeasible QP without soft rows is QpFailed with nothing applied, and
//   with soft rows it is solved again without them;
// - a failed linearisation is a NumericalFailure that drops the plan.
#include <cotrack/solve/rti_driver.hpp>

#include <cmath>
#include <limits>

#include "check.hpp"

using namespace cotrack;

namespace {
constexpr double inf = std::numeric_limits<double>::infinity();

/// The toy problem; counts the calls the driver makes.
struct LeastSquaresPlan {
  struct Measurement {
    double t;
  };
  using Cost = double;

  Eigen::Vector2d u = Eigen::Vector2d::Zero();
  Eigen::Vector2d u_max{inf, inf};
  double row_min = -inf, row_max = inf;  // on u0 + u1
  bool soft_row = false;                 // the row may be dropped
  bool fail_linearization = false;
  int shifts = 0, initializations = 0;

  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(2, 2), A = Eigen::MatrixXd::Ones(1, 2);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(2), lb = Eigen::VectorXd::Zero(2), ub = Eigen::VectorXd::Zero(2);
  Eigen::VectorXd lbA = Eigen::VectorXd::Zero(1), ubA = Eigen::VectorXd::Zero(1), du = Eigen::VectorXd::Zero(2);
  Eigen::Matrix2d J = Eigen::Matrix2d::Zero();
  double cost_value = 0;

  Eigen::Vector2d residual(double t) const { return {u(0) * u(0) - t, u(1) - u(0)}; }

  void initialize(const Measurement&) {
    u = Eigen::Vector2d(1, 0);
    ++initializations;
  }
  void shift() { ++shifts; }
  bool linearize() {
    J << 2 * u(0), 0, -1, 1;
    return !fail_linearization;
  }
  void condense() { H = J.transpose() * J; }
  const Eigen::MatrixXd& hessian() const { return H; }
  const Eigen::MatrixXd& constraints() const { return A; }
  bool constraint_rows_fixed() const { return true; }
  bool linearization_finite() const { return H.allFinite(); }
  void set_qp_vectors(const Measurement& m) {
    const Eigen::Vector2d r = residual(m.t);
    cost_value = 0.5 * r.squaredNorm();
    g = J.transpose() * r;
    lb.setConstant(-inf);
    ub = u_max - u;
    lbA(0) = row_min - u.sum();
    ubA(0) = row_max - u.sum();
  }
  const Eigen::VectorXd& gradient() const { return g; }
  const Eigen::VectorXd& lower_bounds() const { return lb; }
  const Eigen::VectorXd& upper_bounds() const { return ub; }
  const Eigen::VectorXd& row_lower_bounds() const { return lbA; }
  const Eigen::VectorXd& row_upper_bounds() const { return ubA; }
  bool drop_soft_rows() {
    if (!soft_row) return false;
    lbA(0) = -inf;
    ubA(0) = inf;
    return true;
  }
  void take_step(const Eigen::VectorXd& solution) { du = solution; }
  const Eigen::VectorXd& last_step() const { return du; }
  bool apply_step(const Measurement&) {
    u += du;
    return u.allFinite();
  }
  bool step_accurate() const { return true; }
  double cost() const { return cost_value; }
};

static_assert(RtiProblem<LeastSquaresPlan>);

RtiDriver<LeastSquaresPlan> make_driver() { return RtiDriver<LeastSquaresPlan>(2, 1, QpSettings{}); }

/// Converges to the unconstrained minimiser (√t, √t) and to (b, b) with u0 ≤ b.
void converges_to_the_minimiser() {
  for (const double t : {4.0, 0.25, 9.0}) {
    LeastSquaresPlan plan;
    auto rti = make_driver();
    for (int step = 0; step < 30; ++step) {
      CHECK(rti.prepare(plan));
      const auto report = rti.feedback(plan, {t}, 1);
      CHECK(report.status == RtiStatus::Ok);
      CHECK(report.sqp_iterations == 1);
    }
    CHECK_NEAR(plan.u(0), std::sqrt(t), 1e-9);
    CHECK_NEAR(plan.u(1), std::sqrt(t), 1e-9);
  }
  LeastSquaresPlan plan;
  plan.u_max = Eigen::Vector2d(1.5, inf);
  auto rti = make_driver();
  for (int step = 0; step < 30; ++step) {
    rti.prepare(plan);
    rti.feedback(plan, {4.0}, 1);
  }
  CHECK_NEAR(plan.u(0), 1.5, 1e-9);
  CHECK_NEAR(plan.u(1), 1.5, 1e-9);
  // Three SQP iterations in one feedback do what three real-time iterations do.
  LeastSquaresPlan a, b;
  auto rti_a = make_driver(), rti_b = make_driver();
  rti_a.feedback(a, {4.0}, 3);
  for (int i = 0; i < 3; ++i) {
    rti_b.prepare(b);
    rti_b.feedback(b, {4.0}, 1);
  }
  CHECK_NEAR(a.u(0), b.u(0), 1e-14);
  CHECK_NEAR(a.u(1), b.u(1), 1e-14);
}

/// The first feedback initialises; each later preparation shifts once.
void shifts_after_each_feedback() {
  LeastSquaresPlan plan;
  auto rti = make_driver();
  CHECK(!rti.initialized());
  CHECK(rti.prepare(plan));  // nothing to prepare yet
  CHECK(plan.shifts == 0);
  rti.feedback(plan, {4.0}, 1);
  CHECK(rti.initialized());
  CHECK(plan.initializations == 1);
  CHECK(plan.shifts == 0);
  rti.prepare(plan);
  CHECK(plan.shifts == 1);
  rti.prepare(plan);  // no feedback since: no second shift
  CHECK(plan.shifts == 1);
  rti.feedback(plan, {4.0}, 1);
  rti.skip_period(plan);  // a rejected call moves the plan on without a solve
  CHECK(plan.shifts == 2);
  rti.follow_plan();
  rti.prepare(plan);
  CHECK(plan.shifts == 3);
  CHECK(plan.initializations == 1);
  rti.reset();
  rti.feedback(plan, {4.0}, 1);
  CHECK(plan.initializations == 2);
}

/// Infeasible rows: QpFailed and the plan untouched, unless the rows are soft.
void infeasible_rows() {
  LeastSquaresPlan plan;
  plan.u_max = Eigen::Vector2d(1, 1);
  plan.row_min = 10;  // u0 + u1 ≥ 10 with u ≤ 1
  auto rti = make_driver();
  const auto failed = rti.feedback(plan, {4.0}, 1);
  CHECK(failed.status == RtiStatus::QpFailed);
  CHECK(failed.qp_status == QpStatus::Infeasible);
  CHECK(!failed.soft_rows_dropped);
  CHECK(plan.u == Eigen::Vector2d(1, 0));  // the initial plan, no step applied

  LeastSquaresPlan soft = plan;
  soft.soft_row = true;
  auto rti_soft = make_driver();
  const auto solved = rti_soft.feedback(soft, {4.0}, 1);
  CHECK(solved.status == RtiStatus::Ok);
  CHECK(solved.soft_rows_dropped);
  CHECK(soft.u(0) <= 1 + 1e-12);
  CHECK(soft.u(1) <= 1 + 1e-12);
}

/// A linearisation that fails drops the plan: the next feedback initialises again.
void numerical_failure_drops_the_plan() {
  LeastSquaresPlan plan;
  auto rti = make_driver();
  rti.feedback(plan, {4.0}, 1);
  plan.fail_linearization = true;
  CHECK(!rti.prepare(plan));
  const auto report = rti.feedback(plan, {4.0}, 1);
  CHECK(report.status == RtiStatus::NumericalFailure);
  CHECK(!rti.initialized());
  plan.fail_linearization = false;
  CHECK(rti.feedback(plan, {4.0}, 1).status == RtiStatus::Ok);
  CHECK(plan.initializations == 2);
}
}  // namespace

int main() {
  converges_to_the_minimiser();
  shifts_after_each_feedback();
  infeasible_rows();
  numerical_failure_drops_the_plan();
  return cotrack_test::report("rti_driver");
}
