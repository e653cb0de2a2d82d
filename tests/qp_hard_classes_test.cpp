// The QP classes on which solve/active_set_qp.hpp once reported feasible
// problems infeasible or hit its iteration cap (issue 20): LP-like problems
// with zero Hessian blocks and a tiny (or no) diagonal regularisation,
// many nearly parallel rows, data scaled over 1e-4 .. 1e4, and infeasible
// problems built around a known Farkas certificate. Every problem comes from
// a seeded generator below; each feasible one is checked by a KKT oracle
// written here (it shares no code with the solver) at 1e-6 relative, each
// infeasible one by verifying the certificate the solver returns. What every
// problem must satisfy and what is only counted is said at run_class.
#include <cotrack/solve/active_set_qp.hpp>
#include <cotrack/solve/qp_io.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "check.hpp"

// Every layer of the solver, so that members no test calls still compile.
template class cotrack::detail::QpConstraintRows<Eigen::Dynamic, Eigen::Dynamic>;
template class cotrack::detail::QpTransformedNormals<Eigen::Dynamic, Eigen::Dynamic>;
template class cotrack::detail::QpWorkingSet<Eigen::Dynamic, Eigen::Dynamic>;
template class cotrack::detail::QpWarmStart<Eigen::Dynamic, Eigen::Dynamic>;
template class cotrack::detail::QpInfeasibilityCertificate<Eigen::Dynamic, Eigen::Dynamic>;
template class cotrack::detail::QpDualIteration<Eigen::Dynamic, Eigen::Dynamic>;
template class cotrack::detail::QpDualIteration<6, 4>;
template class cotrack::ActiveSetQp<6, 4>;

using cotrack::ActiveSetQp;
using cotrack::QpInfo;
using cotrack::QpProblem;
using cotrack::QpSettings;
using cotrack::QpStatus;
using Eigen::MatrixXd;
using Eigen::RowVectorXd;
using Eigen::VectorXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kKktTolerance = 1e-6;

bool finite(double b) { return std::abs(b) < 1e20; }

// ---- the oracle ------------------------------------------------------------

// Relative KKT residuals of (x, zb, zr) with H x + g + zb + Aᵀ zr = 0, z ≥ 0 at
// an active upper bound and z ≤ 0 at an active lower one. Each residual is
// divided by the size of the terms it balances, so that a problem and its
// rescaled copy score alike: stationarity by the largest of |Hx|, |g|, |zb|,
// |Aᵀzr| (and 1); a constraint's violation and complementarity gap by the
// size of its value (Σ_j |c_kj x_j|), its bound (and 1); a multiplier by the
// largest multiplier (and 1).
struct Residuals {
  double stationarity = 0, primal = 0, dual = 0, complementarity = 0;
  double worst() const { return std::max(std::max(stationarity, primal), std::max(dual, complementarity)); }
};

Residuals kkt_residuals(const QpProblem& p, const VectorXd& x, const VectorXd& zb, const VectorXd& zr) {
  Residuals r;
  const int n = p.num_variables(), m = p.num_constraints();
  const MatrixXd Hs = p.H.selfadjointView<Eigen::Lower>();
  const VectorXd hx = Hs * x;
  const VectorXd atz = m > 0 ? VectorXd(p.A.transpose() * zr) : VectorXd::Zero(n);
  const VectorXd res = hx + p.g + zb + atz;
  const double scale = std::max({1.0, hx.cwiseAbs().maxCoeff(), p.g.cwiseAbs().maxCoeff(),
                                 zb.cwiseAbs().maxCoeff(), atz.cwiseAbs().maxCoeff()});
  r.stationarity = res.cwiseAbs().maxCoeff() / scale;
  const double zmax = std::max(1.0, std::max(zb.cwiseAbs().maxCoeff(), m > 0 ? zr.cwiseAbs().maxCoeff() : 0.0));
  auto one = [&](double v, double size, double lo, double hi, double z) {
    const double vs = std::max({1.0, size, finite(lo) ? std::abs(lo) : 0.0, finite(hi) ? std::abs(hi) : 0.0});
    if (finite(hi)) r.primal = std::max(r.primal, (v - hi) / vs);
    if (finite(lo)) r.primal = std::max(r.primal, (lo - v) / vs);
    if (z > 0) {
      if (!finite(hi)) r.dual = std::max(r.dual, z / zmax);
      else r.complementarity = std::max(r.complementarity, z * std::abs(hi - v) / (zmax * vs));
    } else if (z < 0) {
      if (!finite(lo)) r.dual = std::max(r.dual, -z / zmax);
      else r.complementarity = std::max(r.complementarity, -z * std::abs(v - lo) / (zmax * vs));
    }
  };
  for (int i = 0; i < n; ++i) one(x(i), std::abs(x(i)), p.lb(i), p.ub(i), zb(i));
  for (int k = 0; k < m; ++k) {
    const double v = p.A.row(k).dot(x);
    const double size = p.A.row(k).cwiseAbs().dot(x.cwiseAbs().transpose());
    one(v, size, p.lbA(k), p.ubA(k), zr(k));
  }
  return r;
}

// A Farkas certificate y (one entry per constraint, bounds first; y_k > 0 on
// the upper side, y_k < 0 on the lower side) proves the constraints
// inconsistent: summing y_k (c_kᵀx - b_k) ≤ 0 over the constraints gives
// rᵀx ≤ s with r = Σ y_k c_k and s = Σ y_k b_k (b_k the bound of y_k's side),
// yet every x in the box lb ≤ x ≤ ub has rᵀx ≥ Σ_i min(r_i lb_i, r_i ub_i).
// The check: right signs on finite bounds only, r small against the weights'
// size, and s below that minimum by a clear margin.
bool certificate_proves_infeasible(const QpProblem& p, const VectorXd& y) {
  const int n = p.num_variables(), m = p.num_constraints();
  if (y.size() != n + m || !y.allFinite()) return false;
  VectorXd r = y.head(n);
  double weight = 0.0, s = 0.0, bsize = 0.0;
  for (int k = 0; k < n + m; ++k) {
    const double w = y(k);
    if (w == 0.0) continue;
    const double lo = k < n ? p.lb(k) : p.lbA(k - n), hi = k < n ? p.ub(k) : p.ubA(k - n);
    const double b = w > 0 ? hi : lo;
    if (!finite(b)) return false;
    s += w * b;
    bsize += std::abs(w * b);
    if (k >= n) r += w * p.A.row(k - n).transpose();
    // (a zero row's weight is tiny, not zero: alone it proves 0 ≤ b < 0)
    weight += std::abs(w) * std::max(std::numeric_limits<double>::min(),
                                     k < n ? 1.0 : p.A.row(k - n).cwiseAbs().maxCoeff());
  }
  if (!(weight > 0.0)) return false;
  if (r.cwiseAbs().maxCoeff() > 1e-9 * weight) return false;
  double box_min = 0.0;
  for (int i = 0; i < n; ++i) {
    if (r(i) == 0.0) continue;
    const double b = r(i) > 0 ? p.lb(i) : p.ub(i);
    if (!finite(b)) return false;  // rᵀx is unbounded below over the box
    box_min += r(i) * b;
  }
  return s - box_min < -1e-9 * std::max(weight, bsize);
}

// ---- generators ------------------------------------------------------------

struct Generated {
  QpProblem p;
  bool feasible = true;
};

struct Rng {
  std::mt19937 gen;
  explicit Rng(unsigned seed) : gen(seed) {}
  double normal() { return std::normal_distribution<double>(0.0, 1.0)(gen); }
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(gen); }
  int below(int k) { return std::uniform_int_distribution<int>(0, k - 1)(gen); }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
};

// H: a positive semi-definite block of rank about half its size on the first
// nq variables, zero elsewhere, plus delta on the diagonal (the "tiny
// regularisation"; 0 leaves H singular).
MatrixXd lp_like_hessian(Rng& rng, int n, int nq, double delta) {
  MatrixXd H = MatrixXd::Zero(n, n);
  if (nq > 0) {
    MatrixXd M(nq, std::max(1, nq / 2));
    for (int j = 0; j < M.cols(); ++j)
      for (int i = 0; i < nq; ++i) M(i, j) = rng.normal();
    H.topLeftCorner(nq, nq) = M * M.transpose();
  }
  H.diagonal().array() += delta;
  return H;
}

// Sparse random row (about `density` of the entries non-zero, at least one).
Eigen::RowVectorXd sparse_row(Rng& rng, int n, double density) {
  Eigen::RowVectorXd a = Eigen::RowVectorXd::Zero(n);
  for (int j = 0; j < n; ++j)
    if (rng.chance(density)) a(j) = rng.normal();
  a(rng.below(n)) = rng.normal() + 0.5;
  return a;
}

// Bounds around the row value v at a feasible point: two-sided, one-sided,
// tight at v (degenerate), or an equality.
void row_bounds(Rng& rng, double v, double& lo, double& hi) {
  const double u = rng.uniform(0.0, 1.0);
  const double w1 = rng.uniform(0.0, 2.0), w2 = rng.uniform(0.0, 2.0);
  if (u < 0.25) {
    lo = v - w1;
    hi = v + w2;
  } else if (u < 0.45) {
    lo = -kInf;
    hi = v + (rng.chance(0.5) ? 0.0 : w2);
  } else if (u < 0.65) {
    lo = v - (rng.chance(0.5) ? 0.0 : w1);
    hi = kInf;
  } else if (u < 0.75) {
    lo = hi = v;
  } else if (u < 0.9) {
    lo = v - w1;
    hi = v;
  } else {
    lo = v;
    hi = v + w2;
  }
}

// LP-like: zero Hessian on most variables, every variable boxed (so that the
// problem is bounded), sparse rows with duplicates, a known feasible point.
Generated lp_like(unsigned seed) {
  Rng rng(seed);
  const int n = 8 + rng.below(50), m = 4 + rng.below(2 * n);
  const double deltas[] = {0.0, 1e-10, 1e-8, 1e-6};
  const int nq = rng.chance(0.3) ? 0 : rng.below(n / 2 + 1);
  Generated out;
  QpProblem& p = out.p;
  p.H = lp_like_hessian(rng, n, nq, deltas[rng.below(4)]);
  p.g = VectorXd::NullaryExpr(n, [&] { return rng.chance(0.15) ? 0.0 : rng.normal(); });
  p.lb.resize(n);
  p.ub.resize(n);
  VectorXd x(n);
  for (int i = 0; i < n; ++i) {
    p.lb(i) = -rng.uniform(0.5, 5.0);
    p.ub(i) = rng.uniform(0.5, 5.0);
    if (rng.chance(0.1)) p.lb(i) = 0.0;  // non-negative variable, as in a standard-form LP
    x(i) = rng.chance(0.3) ? (rng.chance(0.5) ? p.lb(i) : p.ub(i)) : rng.uniform(p.lb(i), p.ub(i));
  }
  p.A.resize(m, n);
  for (int k = 0; k < m; ++k) p.A.row(k) = (k > 0 && rng.chance(0.1)) ? p.A.row(rng.below(k)) : sparse_row(rng, n, 0.3);
  p.lbA.resize(m);
  p.ubA.resize(m);
  for (int k = 0; k < m; ++k) row_bounds(rng, p.A.row(k).dot(x), p.lbA(k), p.ubA(k));
  return out;
}

// Many nearly parallel rows: each base row comes with copies perturbed by
// 1e-9 .. 1e-5 (relative), whose bounds are set from the same feasible point
// (so most of them are active together there), on an LP-like or a strictly
// convex objective.
Generated parallel_rows(unsigned seed) {
  Rng rng(seed);
  const int n = 6 + rng.below(30), base = 3 + rng.below(n), copies = 2 + rng.below(5);
  Generated out;
  QpProblem& p = out.p;
  p.H = rng.chance(0.5) ? lp_like_hessian(rng, n, n / 3, 1e-8) : lp_like_hessian(rng, n, n, 1e-2);
  p.g = VectorXd::NullaryExpr(n, [&] { return rng.normal(); });
  p.lb = VectorXd::NullaryExpr(n, [&] { return -rng.uniform(1.0, 4.0); });
  p.ub = VectorXd::NullaryExpr(n, [&] { return rng.uniform(1.0, 4.0); });
  VectorXd x(n);
  for (int i = 0; i < n; ++i) x(i) = rng.uniform(0.5 * p.lb(i), 0.5 * p.ub(i));
  const int m = base * (1 + copies);
  p.A.resize(m, n);
  p.lbA.resize(m);
  p.ubA.resize(m);
  const double sizes[] = {1e-9, 1e-7, 1e-5};
  for (int b = 0; b < base; ++b) {
    const Eigen::RowVectorXd a = sparse_row(rng, n, 0.5);
    const int k0 = b * (1 + copies);
    p.A.row(k0) = a;
    row_bounds(rng, a.dot(x), p.lbA(k0), p.ubA(k0));
    for (int c = 1; c <= copies; ++c) {
      const int k = k0 + c;
      p.A.row(k) = a;
      for (int j = 0; j < n; ++j)
        if (a(j) != 0.0) p.A(k, j) *= 1.0 + sizes[rng.below(3)] * rng.normal();
      // Copies bound the same side as their base, active at x too (slack 0)
      // or nearly so. Two nearly parallel rows both active with different
      // slopes would make the multipliers ~1/(perturbation): a copy of an
      // equality keeps a clear slack instead.
      const double v = p.A.row(k).dot(x);
      const bool eq = p.lbA(k0) == p.ubA(k0);
      const double slack = eq ? rng.uniform(1e-3, 1e-1) : (rng.chance(0.5) ? 0.0 : rng.uniform(0.0, 1e-6));
      const bool upper = eq ? rng.chance(0.5) : finite(p.ubA(k0));
      p.lbA(k) = upper ? -kInf : v - slack;
      p.ubA(k) = upper ? v + slack : kInf;
    }
  }
  return out;
}

// Wide ranges of scale: an LP-like or parallel-row problem with its rows (and
// their bounds) scaled by 10^U(-4, 4), its variables by 10^U(-2, 2) and its
// objective by 10^U(-2, 2); the scaled problem has the scaled solution.
Generated scaled(unsigned seed) {
  Rng rng(seed ^ 0x5ca1eu);
  Generated out = seed % 3 == 0 ? parallel_rows(seed) : lp_like(seed);
  QpProblem& p = out.p;
  const int n = p.num_variables(), m = p.num_constraints();
  const VectorXd d = VectorXd::NullaryExpr(n, [&] { return std::pow(10.0, rng.uniform(-2.0, 2.0)); });
  const double c = std::pow(10.0, rng.uniform(-2.0, 2.0));
  // x = D x̃: H̃ = c D H D, g̃ = c D g, Ã = A D, box / D
  p.H = c * d.asDiagonal() * p.H * d.asDiagonal();
  p.g = c * d.cwiseProduct(p.g);
  p.A = p.A * d.asDiagonal();
  p.lb = p.lb.cwiseQuotient(d);
  p.ub = p.ub.cwiseQuotient(d);
  for (int k = 0; k < m; ++k) {
    const double f = std::pow(10.0, rng.uniform(-4.0, 4.0));
    p.A.row(k) *= f;
    p.lbA(k) *= f;
    p.ubA(k) *= f;
  }
  return out;
}

// Infeasible: an LP-like or parallel-row problem plus a group of rows whose
// combination with weights y > 0 (and possibly a simple bound's) is zero while
// the same combination of their bounds is negative: a known certificate.
Generated infeasible(unsigned seed) {
  Rng rng(seed ^ 0xfa4cu);
  Generated base = seed % 2 == 0 ? lp_like(seed) : parallel_rows(seed);
  const QpProblem& q = base.p;
  const int n = q.num_variables(), m0 = q.num_constraints(), g = 2 + rng.below(4);
  Generated out;
  out.feasible = false;
  QpProblem& p = out.p;
  p = q;
  p.A.conservativeResize(m0 + g, n);
  p.lbA.conservativeResize(m0 + g);
  p.ubA.conservativeResize(m0 + g);
  // a point inside the box: the group's first rows hold there with slack s_i
  VectorXd x(n);
  for (int i = 0; i < n; ++i) x(i) = rng.uniform(p.lb(i), p.ub(i));
  Eigen::RowVectorXd sum = Eigen::RowVectorXd::Zero(n);
  double slack = 0.0;
  for (int k = m0; k < m0 + g - 1; ++k) {
    p.A.row(k) = sparse_row(rng, n, 0.4);
    const double y = rng.uniform(0.5, 2.0), s = rng.chance(0.3) ? 0.0 : rng.uniform(0.0, 1.0);
    sum += y * p.A.row(k);
    slack += y * s;
    p.ubA(k) = p.A.row(k).dot(x) + s;
    p.lbA(k) = rng.chance(0.5) ? -kInf : p.ubA(k) - rng.uniform(1.0, 5.0);
  }
  if (rng.chance(0.5)) {  // a simple bound in the combination: x_j ≤ ub_j
    const int j = rng.below(n);
    const double y = rng.uniform(0.5, 2.0);
    sum(j) += y;
    slack += y * (p.ub(j) - x(j));
  }
  // the last row closes the combination: y_last a_last = -sum, and its bound
  // is below a_lastᵀx by more than the others' weighted slack
  const double y_last = rng.uniform(0.5, 2.0), margin = rng.uniform(0.01, 1.0);
  const int last = m0 + g - 1;
  p.A.row(last) = -sum / y_last;
  p.ubA(last) = p.A.row(last).dot(x) - (slack + margin) / y_last;
  p.lbA(last) = -kInf;
  // some of the group written as lower bounds of the negated row
  for (int k = m0; k < m0 + g; ++k) {
    if (!rng.chance(0.4)) continue;
    p.A.row(k) *= -1.0;
    const double lo = p.lbA(k);
    p.lbA(k) = -p.ubA(k);
    p.ubA(k) = finite(lo) ? -lo : kInf;
  }
  return out;
}

// ---- the checks ------------------------------------------------------------

struct Tally {
  int problems = 0, solved = 0, certified = 0, capped = 0, numerical = 0, false_infeasible = 0, inaccurate = 0;
  int iterations = 0;
};

// Solves problems first .. first + count - 1 of a class. What must hold for
// every one: a feasible problem is never reported Infeasible; an Infeasible
// report carries a certificate that the check above verifies. How many reach
// the oracle's 1e-6 is compared with `min_solved`, and how many Solved results
// miss it with `max_inaccurate`: the counts measured when these classes were
// written (the others end in NumericalFailure or MaxIterations, reported,
// never a claim). The one known inaccurate result (parallel_rows, seed 2052:
// primal 1.5e-6 by this oracle, within the solver's own final check) comes
// from the proximal subproblems' rounding allowance in the pricing (their
// unconstrained minimiser is ‖g‖/ε ≈ 1e11 away there); scaled, seed 3019
// (primal 6.4e-5) was the other, until the final check (QpSettings::
// acceptance_tolerance) turned it into a NumericalFailure. No Solved result
// may miss 1e-4.
void run_class(const char* name, Generated (*make)(unsigned), unsigned first, int count, int min_solved,
               int max_inaccurate, Tally& total) {
  Tally t;
  for (unsigned seed = first; seed < first + static_cast<unsigned>(count); ++seed) {
    const Generated gp = make(seed);
    const QpProblem& p = gp.p;
    ActiveSetQp<> s(p.num_variables(), p.num_constraints());
    const QpInfo info = s.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA);
    ++t.problems;
    t.iterations += info.iterations;
    t.capped += info.status == QpStatus::MaxIterations;
    t.numerical += info.status == QpStatus::NumericalFailure;
    if (info.status == QpStatus::Infeasible) {
      const bool proved = certificate_proves_infeasible(p, s.infeasibility_certificate());
      CHECK(proved);
      t.certified += proved;
    }
    if (gp.feasible) {
      CHECK(info.status != QpStatus::Infeasible);
      t.false_infeasible += info.status == QpStatus::Infeasible;
      const Residuals r = kkt_residuals(p, s.solution(), s.bound_multipliers(), s.row_multipliers());
      if (info.status == QpStatus::Solved) CHECK(r.worst() <= 100 * kKktTolerance);
      const bool ok = info.status == QpStatus::Solved && r.worst() <= kKktTolerance;
      t.solved += ok;
      t.inaccurate += info.status == QpStatus::Solved && !ok;
      if (!ok)
        std::printf("  %s seed %u (n %d, m %d): %s after %d iterations, KKT stat %.1e primal %.1e dual %.1e "
                    "comp %.1e\n",
                    name, seed, p.num_variables(), p.num_constraints(), to_string(info.status), info.iterations,
                    r.stationarity, r.primal, r.dual, r.complementarity);
    } else {
      CHECK(info.status == QpStatus::Infeasible);
      if (info.status != QpStatus::Infeasible)
        std::printf("  %s seed %u (n %d, m %d): %s after %d iterations\n", name, seed, p.num_variables(),
                    p.num_constraints(), to_string(info.status), info.iterations);
    }
  }
  if (min_solved > 0) CHECK(t.solved >= min_solved);
  CHECK(t.inaccurate <= max_inaccurate);
  if (min_solved == 0) CHECK(t.certified == t.problems);
  std::printf("%-14s %3d problems: %3d solved to KKT %.0e, %2d solved less accurately, %3d infeasible certified, "
              "%2d capped, %2d numerical failures, %d feasible reported infeasible, %d iterations\n",
              name, t.problems, t.solved, kKktTolerance, t.inaccurate, t.certified, t.capped, t.numerical,
              t.false_infeasible, t.iterations);
  total.problems += t.problems;
  total.solved += t.solved;
  total.inaccurate += t.inaccurate;
  total.certified += t.certified;
  total.capped += t.capped;
  total.numerical += t.numerical;
  total.false_infeasible += t.false_infeasible;
}

// The oracle and the certificate check can fail: a perturbed solution and a
// certificate of a feasible problem are rejected.
void test_oracles_can_fail() {
  const Generated gp = lp_like(11);
  const QpProblem& p = gp.p;
  ActiveSetQp<> s(p.num_variables(), p.num_constraints());
  const QpInfo info = s.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA);
  CHECK(info.status == QpStatus::Solved);
  VectorXd x = s.solution();
  const VectorXd zb = s.bound_multipliers(), zr = s.row_multipliers();
  CHECK(kkt_residuals(p, x, zb, zr).worst() <= kKktTolerance);
  x(0) += 1e-3;
  CHECK(kkt_residuals(p, x, zb, zr).worst() > kKktTolerance);
  VectorXd y = VectorXd::Zero(p.num_variables() + p.num_constraints());
  y(0) = 1.0;  // x_0 ≤ ub_0 alone proves nothing
  CHECK(!certificate_proves_infeasible(p, y));
  const Generated bad = infeasible(12);
  ActiveSetQp<> t(bad.p.num_variables(), bad.p.num_constraints());
  CHECK(t.solve(bad.p.H, bad.p.g, bad.p.A, bad.p.lb, bad.p.ub, bad.p.lbA, bad.p.ubA).status == QpStatus::Infeasible);
  VectorXd c = t.infeasibility_certificate();
  CHECK(certificate_proves_infeasible(bad.p, c));
  c = -c;  // the wrong sides
  CHECK(!certificate_proves_infeasible(bad.p, c));
}

// Crossing bounds are their own certificate; a zero row with a bound that
// excludes 0 gets a one-entry certificate.
void test_simple_certificates() {
  QpProblem p;
  p.H = MatrixXd::Identity(2, 2) * 1e-8;
  p.g = VectorXd::Ones(2);
  p.A = MatrixXd::Zero(1, 2);
  p.lb = VectorXd::Constant(2, -1.0);
  p.ub = VectorXd::Constant(2, 1.0);
  p.lbA = VectorXd::Constant(1, 0.5);
  p.ubA = VectorXd::Constant(1, kInf);
  ActiveSetQp<> s(2, 1);
  CHECK(s.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA).status == QpStatus::Infeasible);
  CHECK(certificate_proves_infeasible(p, s.infeasibility_certificate()));
}

// Entry by entry: |(H x + g + zb + Aᵀzr)_i| against the largest term of its own
// row of the stationarity condition (and 1). The oracle above divides by the
// largest term of any row, which one large |g_i| (the NMPC's slack weight) lets
// hide every other row's residual.
double stationarity_per_entry(const QpProblem& p, const VectorXd& x, const VectorXd& zb, const VectorXd& zr) {
  const MatrixXd Hs = p.H.selfadjointView<Eigen::Lower>();
  const VectorXd hx = Hs * x, atz = p.A.transpose() * zr;
  double worst = 0.0;
  for (int i = 0; i < p.num_variables(); ++i) {
    const double scale = std::max({1.0, std::abs(hx(i)), std::abs(p.g(i)), std::abs(zb(i)), std::abs(atz(i))});
    worst = std::max(worst, std::abs(hx(i) + p.g(i) + zb(i) + atz(i)) / scale);
  }
  return worst;
}

std::string data_dir() {
  const std::string file = __FILE__;
  const auto slash = file.find_last_of('/');
  return (slash == std::string::npos ? std::string(".") : file.substr(0, slash)) + "/data/qp/";
}

// The condensed QP of the one-quadrotor NMPC with hard distance rows
// (tests/data/qp/nmpc_distance_slack.qp, nmpc_robustness_test's first step):
// positive definite with squared Cholesky pivots down to 2.9e-6 among the Δu,
// and the distance slack's weight H_ss = g_s = 1e4 on a variable of its own.
// Against max_i H_ii that pivot looked nearly singular: the solver took the
// proximal path with ε = 1e-3 and hit its cap, 0.4 % off the optimum (the
// later steps' QPs stopped early, up to 4 % off, on a residual measured
// against ‖g‖∞ = 1e4). Factored as
// it is, it solves in one change; forced onto the proximal path it must
// still reach the optimum or say MaxIterations. With the slack capped at 0
// and a distance row out of reach it is infeasible and must say so.
void test_isolated_large_weight() {
  QpProblem p;
  CHECK(cotrack::read_qp_file(data_dir() + "nmpc_distance_slack.qp", p).ok());
  if (p.num_variables() != 81) return;
  const double optimum = -2.286759495043e-01;  // also the solver before the layers' split
  const int n = p.num_variables(), m = p.num_constraints();
  ActiveSetQp<> s(n, m);
  QpInfo info = s.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA);
  CHECK(info.status == QpStatus::Solved);
  CHECK(!s.hessian_was_regularized());
  CHECK(stationarity_per_entry(p, s.solution(), s.bound_multipliers(), s.row_multipliers()) <= 1e-12);
  CHECK(kkt_residuals(p, s.solution(), s.bound_multipliers(), s.row_multipliers()).worst() <= 1e-12);
  CHECK(std::abs(info.objective - optimum) <= 1e-10 * std::abs(optimum));
  // the NMPC's path: matrices in the preparation, vectors in the feedback
  CHECK(s.set_matrices(p.H, p.A) == QpStatus::Solved);
  info = s.resolve_same_matrices(p.g, p.lb, p.ub, p.lbA, p.ubA);
  CHECK(info.status == QpStatus::Solved);
  CHECK(!s.hessian_was_regularized());
  CHECK(std::abs(info.objective - optimum) <= 1e-10 * std::abs(optimum));

  QpSettings proximal;
  proximal.proximal_pivot_ratio = 0.99;  // every column counts as nearly singular
  proximal.max_proximal_iterations = 20000;  // ε = 1e-7 · 1e4 against λ_min(H) = 1e-6: slow
  ActiveSetQp<> t(n, m, proximal);
  info = t.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA);
  CHECK(t.hessian_was_regularized());
  CHECK(info.status == QpStatus::Solved || info.status == QpStatus::MaxIterations);
  if (info.status == QpStatus::Solved) {
    CHECK(stationarity_per_entry(p, t.solution(), t.bound_multipliers(), t.row_multipliers()) <= 1e-7);
    CHECK(std::abs(info.objective - optimum) <= 1e-6 * std::abs(optimum));
  }
  std::printf("nmpc_distance_slack: proximal path forced: %s after %d iterations, objective %.12e\n",
              to_string(info.status), info.iterations, info.objective);

  QpProblem out_of_reach = p;
  out_of_reach.ub(n - 1) = 0.0;  // no slack
  const RowVectorXd row = p.A.row(m - 1).head(n - 1);
  double most = 0.0;  // the row's largest value over the box of Δu
  for (int i = 0; i < n - 1; ++i) most += std::max(row(i) * p.lb(i), row(i) * p.ub(i));
  out_of_reach.lbA(m - 1) = most + 1.0;
  info = s.solve(out_of_reach.H, out_of_reach.g, out_of_reach.A, out_of_reach.lb, out_of_reach.ub,
                 out_of_reach.lbA, out_of_reach.ubA);
  CHECK(info.status == QpStatus::Infeasible);
  CHECK(certificate_proves_infeasible(out_of_reach, s.infeasibility_certificate()));
}

// Largest violation of a bound or row in the units of x: (c_kᵀx - b_k) /
// ‖c_k‖∞, how far x is from meeting it. Unlike kkt_residuals' primal
// residual this does not depend on how the row's terms compare with each
// other, so it stays meaningful when one entry of a row is 1e300 times the rest.
double distance_violation(const QpProblem& p, const VectorXd& x) {
  double worst = 0.0;
  const auto side = [&](double v, double lo, double hi, double scale) {
    if (finite(hi)) worst = std::max(worst, (v - hi) / scale);
    if (finite(lo)) worst = std::max(worst, (lo - v) / scale);
  };
  for (int i = 0; i < p.num_variables(); ++i) side(x(i), p.lb(i), p.ub(i), 1.0);
  for (int k = 0; k < p.num_constraints(); ++k)
    side(p.A.row(k).dot(x), p.lbA(k), p.ubA(k), std::max(1e-300, p.A.row(k).cwiseAbs().maxCoeff()));
  return worst;
}

// Two inputs of qp_file_fuzzer (fuzz/findings/README.md), both grown from the
// reference QPs' cumulative-sum rows. In the first, di_nu8.qp with six entries
// of A changed to values from 1e-309 to -5.5e303, row 148 holds -5.5e303 and
// row 156, unchanged, was formed in the pricing as row 148's value plus their
// difference: the huge terms cancelled, and the solver reported Solved with
// row 156 violated by 2.4 relative units. It must be Solved, to a distance
// violation of 1e-8 and the oracle's stationarity, sign and complementarity
// residuals of 1e-6. The second (160 variables, x = 0 meets every
// constraint) was reported Infeasible, then NumericalFailure, through the
// same cancellation; its rows also hold entries near 1e306, whose transformed
// normals overflow, so that the pricing cannot see their violation: it must
// never be reported Infeasible, nor Solved unless the oracle agrees. Last,
// the final check must refuse what it cannot vouch for: with
// acceptance_tolerance below the result's own rounding, the first solve is a
// NumericalFailure.
void test_fuzzed_extreme_scale() {
  const auto holds = [](const QpProblem& p, const ActiveSetQp<>& s) {
    const Residuals r = kkt_residuals(p, s.solution(), s.bound_multipliers(), s.row_multipliers());
    const double distance = distance_violation(p, s.solution());
    std::printf("  KKT stat %.1e dual %.1e comp %.1e, distance violation %.1e\n", r.stationarity, r.dual,
                r.complementarity, distance);
    return distance <= 1e-8 && std::max({r.stationarity, r.dual, r.complementarity}) <= kKktTolerance;
  };
  QpProblem p;
  CHECK(cotrack::read_qp_file(data_dir() + "fuzz_solved_with_violated_row.qp", p).ok());
  CHECK(p.num_variables() == 160);  // the finding's file, not a silently skipped case
  if (p.num_variables() == 160) {
    ActiveSetQp<> s(p.num_variables(), p.num_constraints());
    const QpInfo info = s.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA);
    std::printf("fuzz_solved_with_violated_row: %s, relative residual %.1e\n", to_string(info.status),
                info.relative_residual);
    CHECK(info.status == QpStatus::Solved);
    CHECK(holds(p, s));
    CHECK(info.relative_residual > 0.0 && info.relative_residual <= kKktTolerance);
    QpSettings strict;
    strict.acceptance_tolerance = 0.5 * info.relative_residual;
    ActiveSetQp<> t(p.num_variables(), p.num_constraints(), strict);
    CHECK(t.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA).status == QpStatus::NumericalFailure);
  }
  QpProblem q;
  CHECK(cotrack::read_qp_file(data_dir() + "fuzz_false_infeasible_160_variables.qp", q).ok());
  CHECK(q.num_variables() == 160);
  if (q.num_variables() == 160) {
    ActiveSetQp<> s(q.num_variables(), q.num_constraints());
    const QpInfo info = s.solve(q.H, q.g, q.A, q.lb, q.ub, q.lbA, q.ubA);
    std::printf("fuzz_false_infeasible_160_variables: %s, relative residual %.1e\n", to_string(info.status),
                info.relative_residual);
    CHECK(info.status != QpStatus::Infeasible);
    CHECK(distance_violation(q, VectorXd::Zero(160)) <= 0.0);  // x = 0 is feasible
    if (info.status == QpStatus::Solved) CHECK(holds(q, s));
  }
}

// The new paths allocate nothing: a singular LP-like solve (proximal
// iterations) and an infeasible one (certificate check).
void test_no_allocation() {
  const Generated a = lp_like(3), b = infeasible(4);
  ActiveSetQp<> s(a.p.num_variables(), a.p.num_constraints());
  ActiveSetQp<> t(b.p.num_variables(), b.p.num_constraints());
  QpInfo ia, ib;
  long allocations;
  {
    cotrack_test::AllocationCounter count;
    ia = s.solve(a.p.H, a.p.g, a.p.A, a.p.lb, a.p.ub, a.p.lbA, a.p.ubA);
    ib = t.solve(b.p.H, b.p.g, b.p.A, b.p.lb, b.p.ub, b.p.lbA, b.p.ubA);
    allocations = count.allocations();
  }
  CHECK(allocations == 0);
  CHECK(ia.status == QpStatus::Solved);
  CHECK(ib.status == QpStatus::Infeasible);
}

}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());
  test_oracles_can_fail();
  test_simple_certificates();
  test_no_allocation();
  test_isolated_large_weight();
  test_fuzzed_extreme_scale();
  Tally total;
  run_class("lp_like", lp_like, 1000, 60, 53, 0, total);
  run_class("parallel_rows", parallel_rows, 2000, 60, 25, 1, total);
  run_class("scaled", scaled, 3000, 60, 44, 0, total);
  run_class("infeasible", infeasible, 4000, 60, 0, 0, total);
  std::printf("all classes    %3d problems: %3d solved to KKT %.0e, %2d solved less accurately, %3d infeasible "
              "certified, %2d capped, %2d numerical failures, %d feasible reported infeasible\n",
              total.problems, total.solved, kKktTolerance, total.inaccurate, total.certified, total.capped,
              total.numerical, total.false_infeasible);
  return cotrack_test::report("qp_hard_classes");
}
