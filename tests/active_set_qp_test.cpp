// Specification of solve/active_set_qp.hpp. Every solution is checked by a KKT
// oracle written here (it shares no code with the solver), against QPs whose
// solution is known by construction, against brute-force enumeration of active
// sets for tiny problems, and against the stated optima of the reference QPs.
#include <cotrack/solve/active_set_qp.hpp>
#include <cotrack/solve/qp_io.hpp>

#include <Eigen/LU>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <sys/stat.h>
#include <vector>

#include "alloc_counter.hpp"
#include "check.hpp"

template class cotrack::ActiveSetQp<>;
template class cotrack::ActiveSetQp<6, 4>;
template class cotrack::ActiveSetQp<3, 0>;
template class cotrack::detail::GramLdl<Eigen::Dynamic>;

using cotrack::ActiveSetQp;
using cotrack::QpInfo;
using cotrack::QpProblem;
using cotrack::QpSettings;
using cotrack::QpStatus;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool has_bound(double b) { return std::abs(b) < 1e20; }

// KKT oracle: relative residuals of (x, zb, zr) for the QP, with the convention
// H x + g + zb + Aᵀ zr = 0, z ≥ 0 at an active upper bound, z ≤ 0 at a lower one.
struct Kkt {
  double stationarity = 0, primal = 0, dual = 0, complementarity = 0;
  double worst() const { return std::max(std::max(stationarity, primal), std::max(dual, complementarity)); }
};

Kkt kkt(const QpProblem& p, const VectorXd& x, const VectorXd& zb, const VectorXd& zr) {
  Kkt r;
  const int n = p.num_variables(), m = p.num_constraints();
  const VectorXd hx = p.H * x;
  VectorXd res = hx + p.g + zb;
  double scale = 1.0 + p.g.cwiseAbs().maxCoeff() + hx.cwiseAbs().maxCoeff() + zb.cwiseAbs().maxCoeff();
  if (m > 0) {
    const VectorXd atz = p.A.transpose() * zr;
    res += atz;
    scale += atz.cwiseAbs().maxCoeff();
  }
  r.stationarity = res.cwiseAbs().maxCoeff() / scale;
  const double zmax = 1.0 + std::max(zb.cwiseAbs().maxCoeff(), m > 0 ? zr.cwiseAbs().maxCoeff() : 0.0);
  auto one = [&](double v, double lo, double hi, double z, double rowscale) {
    const double vs = rowscale * (1.0 + std::abs(v));
    if (has_bound(hi)) r.primal = std::max(r.primal, (v - hi) / vs);
    if (has_bound(lo)) r.primal = std::max(r.primal, (lo - v) / vs);
    if (z > 0) {
      if (!has_bound(hi)) r.dual = std::max(r.dual, z / zmax);
      else r.complementarity = std::max(r.complementarity, z * std::abs(hi - v) / (zmax * vs));
    } else if (z < 0) {
      if (!has_bound(lo)) r.dual = std::max(r.dual, -z / zmax);
      else r.complementarity = std::max(r.complementarity, -z * std::abs(v - lo) / (zmax * vs));
    }
  };
  for (int i = 0; i < n; ++i) one(x(i), p.lb(i), p.ub(i), zb(i), 1.0);
  for (int k = 0; k < m; ++k) {
    const double s = std::max(1e-300, p.A.row(k).cwiseAbs().maxCoeff());
    one(p.A.row(k).dot(x), p.lbA(k), p.ubA(k), zr(k), s);
  }
  return r;
}

double objective(const QpProblem& p, const VectorXd& x) { return 0.5 * x.dot(p.H * x) + p.g.dot(x); }

template <class Solver>
QpInfo solve(Solver& s, const QpProblem& p) {
  return s.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA);
}

// A strictly convex QP whose unique solution x* and multipliers are known: a
// share of the constraints is made active at x* with non-zero multipliers
// (strict complementarity), some of them equalities; g follows from stationarity.
struct KnownQp {
  QpProblem p;
  VectorXd x, zb, zr;
};

KnownQp make_known_qp(int n, int m, double active_share, unsigned seed, bool banded = false,
                      const MatrixXd* rows = nullptr) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.2, 1.5);
  std::bernoulli_distribution coin(0.5), rare(0.1);
  KnownQp q;
  QpProblem& p = q.p;
  MatrixXd M = MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });
  p.H = M.transpose() * M / n + 0.05 * MatrixXd::Identity(n, n);
  p.A = MatrixXd::NullaryExpr(m, n, [&] { return u(rng); });
  if (rows) p.A = *rows;
  if (banded) {  // rows with leading and trailing zeros, like condensed-MPC rows
    for (int r = 0; r < m; ++r) {
      const int first = (r * n) / (2 * m), last = std::min(n, first + 1 + (r * 7) % (n / 2 + 1));
      for (int c = 0; c < n; ++c)
        if (c < first || c >= last) p.A(r, c) = 0.0;
    }
  }
  q.x = VectorXd::NullaryExpr(n, [&] { return u(rng); });
  q.zb = VectorXd::Zero(n);
  q.zr = VectorXd::Zero(m);
  p.lb.resize(n);
  p.ub.resize(n);
  p.lbA.resize(m);
  p.ubA.resize(m);
  const int max_active = n - 1;  // keep the active normals linearly independent
  int active = 0;
  auto make = [&](double v, double& lo, double& hi, double& z) {
    if (active < max_active && std::uniform_real_distribution<double>(0, 1)(rng) < active_share) {
      ++active;
      if (rare(rng)) {  // equality with a multiplier of either sign
        lo = hi = v;
        z = u(rng);
      } else if (coin(rng)) {
        hi = v;
        lo = rare(rng) ? -kInf : v - pos(rng);
        z = pos(rng);
      } else {
        lo = v;
        hi = rare(rng) ? 1e20 : v + pos(rng);
        z = -pos(rng);
      }
    } else {
      lo = rare(rng) ? -1e20 : v - pos(rng);
      hi = rare(rng) ? kInf : v + pos(rng);
      z = 0;
    }
  };
  for (int i = 0; i < n; ++i) make(q.x(i), p.lb(i), p.ub(i), q.zb(i));
  const VectorXd ax = p.A * q.x;
  for (int k = 0; k < m; ++k) make(ax(k), p.lbA(k), p.ubA(k), q.zr(k));
  p.g = -p.H * q.x - q.zb - p.A.transpose() * q.zr;
  return q;
}

// Rows shaped like condensed-MPC input constraints: cumulative sums over the
// steps of each of nu inputs (each row is an earlier row plus one entry), with
// some exact duplicates, rows that differ from an earlier one in two entries,
// and a few dense rows in between (collision-like).
MatrixXd structured_rows(int n, int m, int nu, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MatrixXd A = MatrixXd::Zero(m, n);
  const int steps = n / nu;
  for (int r = 0; r < m; ++r) {
    const int kind = r % 11;
    if (kind == 10) {
      A.row(r) = MatrixXd::NullaryExpr(1, n, [&] { return u(rng); });
    } else if (kind == 9 && r > 0) {
      A.row(r) = A.row(r - 1);  // duplicate
    } else if (kind == 8 && r > 2) {
      A.row(r) = A.row(r - 2);
      A(r, rng() % n) += 0.5;
      A(r, rng() % n) -= 0.25;
    } else {
      const int k = (r / nu) % steps, a = r % nu;
      for (int j = 0; j <= k; ++j) A(r, j * nu + a) = 0.05 * (1.0 + 0.1 * a);
    }
  }
  return A;
}

// Brute force: every assignment of {inactive, lower, upper} to the constraints,
// each equality-constrained minimiser solved from its KKT system with a full-
// pivoting LU; the best primal-feasible one is the optimum of a convex QP.
bool brute_force(const QpProblem& p, VectorXd& best_x, double& best_f) {
  const int n = p.num_variables(), m = p.num_constraints(), N = n + m;
  MatrixXd C(N, n);
  C << MatrixXd::Identity(n, n), p.A;
  VectorXd lo(N), hi(N);
  lo << p.lb, p.lbA;
  hi << p.ub, p.ubA;
  best_f = kInf;
  long combos = 1;
  for (int k = 0; k < N; ++k) combos *= 3;
  for (long code = 0; code < combos; ++code) {
    std::vector<int> rows;
    VectorXd rhs(N);
    long c = code;
    bool skip = false;
    for (int k = 0; k < N; ++k, c /= 3) {
      const int s = static_cast<int>(c % 3);
      if (s == 0) continue;
      const double b = s == 1 ? lo(k) : hi(k);
      if (!has_bound(b)) skip = true;
      rhs(static_cast<int>(rows.size())) = b;
      rows.push_back(k);
    }
    const int q = static_cast<int>(rows.size());
    if (skip || q > n) continue;
    MatrixXd K = MatrixXd::Zero(n + q, n + q);
    K.topLeftCorner(n, n) = p.H;
    VectorXd r(n + q);
    r.head(n) = -p.g;
    for (int j = 0; j < q; ++j) {
      K.block(n + j, 0, 1, n) = C.row(rows[j]);
      K.block(0, n + j, n, 1) = C.row(rows[j]).transpose();
      r(n + j) = rhs(j);
    }
    Eigen::FullPivLU<MatrixXd> lu(K);
    if (lu.rank() < n + q) continue;
    const VectorXd x = lu.solve(r).head(n);
    const VectorXd v = C * x;
    bool feasible = true;
    for (int k = 0; k < N; ++k)
      if (v(k) < lo(k) - 1e-9 || v(k) > hi(k) + 1e-9) feasible = false;
    if (!feasible) continue;
    const double f = objective(p, x);
    if (f < best_f) {
      best_f = f;
      best_x = x;
    }
  }
  return best_f < kInf;
}

QpProblem random_tiny(int n, int m, unsigned seed, bool psd) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  QpProblem p;
  MatrixXd M = MatrixXd::NullaryExpr(psd ? n - 1 : n, n, [&] { return u(rng); });
  p.H = M.transpose() * M + (psd ? 0.0 : 0.1) * MatrixXd::Identity(n, n);
  p.g = 3.0 * VectorXd::NullaryExpr(n, [&] { return u(rng); });
  p.A = MatrixXd::NullaryExpr(m, n, [&] { return u(rng); });
  p.lb = VectorXd::Constant(n, -1.0) + 0.3 * VectorXd::NullaryExpr(n, [&] { return u(rng); });
  p.ub = VectorXd::Constant(n, 1.0) + 0.3 * VectorXd::NullaryExpr(n, [&] { return u(rng); });
  p.lbA = VectorXd::Constant(m, -0.5);
  p.ubA = VectorXd::Constant(m, 0.4);
  if (m > 1) p.lbA(1) = -1e20;
  return p;
}

std::string reference_dir() {
  std::string file = __FILE__;
  const auto slash = file.find_last_of('/');
  return (slash == std::string::npos ? std::string(".") : file.substr(0, slash)) + "/data/qp/";
}

bool exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

template <class Solver>
void check_solution(Solver& s, const QpProblem& p, const QpInfo& info, double tol = 1e-8) {
  CHECK(info.status == QpStatus::Solved);
  const Kkt r = kkt(p, s.solution(), s.bound_multipliers(), s.row_multipliers());
  CHECK(r.worst() <= tol);
  if (!(r.worst() <= tol))
    std::printf("  KKT: stat %.2e primal %.2e dual %.2e comp %.2e\n", r.stationarity, r.primal, r.dual,
                r.complementarity);
  CHECK_NEAR(info.objective, objective(p, s.solution()), 1e-9 * (1 + std::abs(info.objective)));
}

void test_known_solutions() {
  struct Size {
    int n, m;
    double share;
  };
  const Size sizes[] = {{2, 1, 0.5}, {8, 5, 0.4}, {30, 45, 0.3}, {80, 80, 0.2}, {120, 150, 0.25}, {200, 300, 0.15}};
  unsigned seed = 1;
  for (const Size& sz : sizes) {
    for (int rep = 0; rep < (sz.n <= 30 ? 6 : 2); ++rep) {
      const KnownQp q = make_known_qp(sz.n, sz.m, sz.share, seed++);
      ActiveSetQp<> s(sz.n, sz.m);
      const QpInfo info = solve(s, q.p);
      check_solution(s, q.p, info);
      CHECK((s.solution() - q.x).cwiseAbs().maxCoeff() <= 1e-7 * (1 + q.x.cwiseAbs().maxCoeff()));
      // the solver's own residuals agree with the oracle's verdict
      CHECK(info.primal_residual <= 1e-8);
      CHECK(info.stationarity_residual <= 1e-8 * (1 + q.p.g.cwiseAbs().maxCoeff()));
      // and a second solve of the same QP, warm, is immediate
      const QpInfo warm = solve(s, q.p);
      check_solution(s, q.p, warm);
      CHECK(warm.iterations <= 1);
    }
  }
}

// Only H's lower triangle is read: junk (even NaN) above the diagonal changes
// neither the solution nor the reported objective and residuals, which are
// checked against the oracle with the symmetric H.
void test_lower_triangle_only() {
  unsigned seed = 40;
  for (const int n : {5, 40, 120}) {
    const KnownQp q = make_known_qp(n, n / 2, 0.3, seed++);
    QpProblem junk = q.p;
    junk.H.triangularView<Eigen::StrictlyUpper>().setConstant(std::numeric_limits<double>::quiet_NaN());
    ActiveSetQp<> s(n, n / 2);
    const QpInfo info = solve(s, junk);
    check_solution(s, q.p, info);
    CHECK((s.solution() - q.x).cwiseAbs().maxCoeff() <= 1e-7 * (1 + q.x.cwiseAbs().maxCoeff()));
    CHECK(info.stationarity_residual <= 1e-8 * (1 + q.p.g.cwiseAbs().maxCoeff()));
    // and the real-time path: new H (junk above) through set_matrices, then a resolve
    CHECK(s.set_matrices(junk.H, junk.A) == QpStatus::Solved);
    const QpInfo warm = s.resolve_same_matrices(junk.g, junk.lb, junk.ub, junk.lbA, junk.ubA);
    check_solution(s, q.p, warm);
  }
}

// Sparse row profiles take the solver's profile-skipping products.
void test_banded_rows() {
  for (unsigned seed = 200; seed < 204; ++seed) {
    const KnownQp q = make_known_qp(60, 70, 0.3, seed, true);
    ActiveSetQp<> s(60, 70);
    const QpInfo info = solve(s, q.p);
    check_solution(s, q.p, info);
    CHECK((s.solution() - q.x).cwiseAbs().maxCoeff() <= 1e-7 * (1 + q.x.cwiseAbs().maxCoeff()));
  }
}

// Cumulative-sum, duplicate and dense rows mixed: the solver's packed rows,
// their base-row recurrence and both ways of forming normals (substitution and
// the explicit inverse factor) give the known solution, cold and warm.
void test_structured_rows() {
  const int sizes[][3] = {{40, 40, 2}, {80, 80, 4}, {120, 100, 4}, {160, 160, 8}};
  unsigned seed = 300;
  for (const auto& sz : sizes) {
    const int n = sz[0], m = sz[1];
    const MatrixXd A = structured_rows(n, m, sz[2], seed);
    for (double share : {0.05, 0.3, 0.6}) {
      const KnownQp q = make_known_qp(n, m, share, seed++, false, &A);
      ActiveSetQp<> s(n, m);
      const QpInfo info = solve(s, q.p);
      check_solution(s, q.p, info);
      CHECK((s.solution() - q.x).cwiseAbs().maxCoeff() <= 1e-7 * (1 + q.x.cwiseAbs().maxCoeff()));
      // from the optimal working set, with the batched normals of a rebuild
      ActiveSetQp<> t(n, m);
      CHECK(t.set_working_set(s.working_set()));
      const QpInfo user = solve(t, q.p);
      check_solution(t, q.p, user);
      CHECK(user.iterations <= 1);
      CHECK((t.solution() - s.solution()).cwiseAbs().maxCoeff() <= 1e-9 * (1 + q.x.cwiseAbs().maxCoeff()));
      // a perturbed g, resolved with the cached normals
      QpProblem r = q.p;
      r.g *= 1.05;
      const QpInfo re = s.resolve_same_matrices(r.g, r.lb, r.ub, r.lbA, r.ubA);
      check_solution(s, r, re);
    }
  }
  // NaN or inf in a row that is stored as a difference to an earlier row
  const MatrixXd rows = structured_rows(40, 40, 2, 5);
  const QpProblem p = make_known_qp(40, 40, 0.3, 77, false, &rows).p;
  ActiveSetQp<> s(40, 40);
  QpProblem bad = p;
  bad.A(7, 2) = std::numeric_limits<double>::quiet_NaN();  // row 7 = row 5 + one entry
  CHECK(solve(s, bad).status == QpStatus::InvalidInput);
  bad = p;
  bad.A(9, 0) = bad.A(8, 0) = kInf;  // a duplicate pair
  CHECK(solve(s, bad).status == QpStatus::InvalidInput);
  CHECK(solve(s, p).status == QpStatus::Solved);
}

void test_brute_force() {
  int compared = 0;
  for (unsigned seed = 100; seed < 160; ++seed) {
    const int n = 2 + static_cast<int>(seed % 3), m = static_cast<int>(seed % 4);
    const bool psd = seed % 5 == 0;
    const QpProblem p = random_tiny(n, m, seed, psd);
    VectorXd xb;
    double fb;
    const bool feasible = brute_force(p, xb, fb);
    ActiveSetQp<> s(n, m);
    const QpInfo info = solve(s, p);
    if (!feasible) {
      CHECK(info.status == QpStatus::Infeasible);
      continue;
    }
    CHECK(info.status == QpStatus::Solved);
    CHECK_NEAR(info.objective, fb, 1e-7 * (1 + std::abs(fb)));
    if (info.status != QpStatus::Solved || std::abs(info.objective - fb) > 1e-7 * (1 + std::abs(fb))) {
      const Kkt r = kkt(p, s.solution(), s.bound_multipliers(), s.row_multipliers());
      std::printf("%s seed %u n %d m %d psd %d it %d KKT %.2e %.2e %.2e %.2e\n", to_string(info.status), seed, n, m, psd, info.iterations, r.stationarity, r.primal, r.dual, r.complementarity);
      std::cout << s.solution().transpose() << "\n" << xb.transpose() << "\n";
    }
    if (!psd) CHECK((s.solution() - xb).cwiseAbs().maxCoeff() <= 1e-6);
    ++compared;
  }
  CHECK(compared >= 40);
}

void test_reference_files() {
  const std::string dir = reference_dir();
  CHECK(exists(dir));  // kept in the repository: missing files are a failure, not a skip
  struct Ref {
    const char* file;
    double objective;
    int active;
  };
  const Ref refs[] = {{"quad_nu4.qp", -1.324933126807e+02, 12},
                      {"quad_nu8.qp", -1.288989936432e+02, 18},
                      {"di_nu4.qp", -5.707598950810e+02, 75},
                      {"di_nu8.qp", -1.094468297503e+03, 150}};
  for (const Ref& ref : refs) {
    QpProblem p;
    const auto io = cotrack::read_qp_file(dir + ref.file, p);
    CHECK(io.ok());
    if (!io.ok()) continue;
    ActiveSetQp<> s(p.num_variables(), p.num_constraints());
    const QpInfo cold = solve(s, p);
    check_solution(s, p, cold);
    CHECK(std::abs(cold.objective - ref.objective) <= 1e-9 * std::abs(ref.objective));
    // constraints at their bounds (some may have zero multipliers, so the
    // working set can be smaller than the README's count, never larger)
    CHECK(cold.active_bounds + cold.active_rows <= ref.active);
    CHECK(cold.active_bounds + cold.active_rows >= ref.active - 10);

    // warm from the optimal working set: at most one change, both entry points
    const QpInfo again = solve(s, p);
    CHECK(again.iterations <= 1);
    CHECK(std::abs(again.objective - ref.objective) <= 1e-9 * std::abs(ref.objective));
    const QpInfo re = s.resolve_same_matrices(p.g, p.lb, p.ub, p.lbA, p.ubA);
    CHECK(re.iterations <= 1);
    CHECK(std::abs(re.objective - ref.objective) <= 1e-9 * std::abs(ref.objective));

    // the user-supplied working set does the same from a fresh solver
    ActiveSetQp<> t(p.num_variables(), p.num_constraints());
    CHECK(t.set_working_set(s.working_set()));
    const QpInfo user = solve(t, p);
    CHECK(user.iterations <= 1);
    check_solution(t, p, user);

    // a neighbouring problem (the next control step's, roughly): warm beats cold
    std::mt19937 rng(7);
    std::normal_distribution<double> nd(0.0, 1.0);
    QpProblem q = p;
    for (int i = 0; i < q.g.size(); ++i) q.g(i) *= 1.0 + 0.005 * nd(rng);
    ActiveSetQp<> c(p.num_variables(), p.num_constraints());
    const QpInfo qcold = solve(c, q);
    check_solution(c, q, qcold);
    const QpInfo qwarm = solve(s, q);
    check_solution(s, q, qwarm);
    CHECK(qwarm.iterations < qcold.iterations);
    CHECK_NEAR(qwarm.objective, qcold.objective, 1e-9 * std::abs(qcold.objective));
    s.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA);
    const QpInfo qre = s.resolve_same_matrices(q.g, q.lb, q.ub, q.lbA, q.ubA);
    check_solution(s, q, qre);
    CHECK(qre.iterations < qcold.iterations);
    std::printf("%s: cold %d iterations, warm (perturbed g) %d, resolve %d\n", ref.file, qcold.iterations,
                qwarm.iterations, qre.iterations);

    // real-time-iteration split: preparation with a changed Hessian, then the
    // feedback re-solve for the new g; same answer as a full solve
    QpProblem h2 = q;
    h2.H *= 1.002;
    CHECK(s.set_matrices(h2.H, h2.A) == QpStatus::Solved);
    const QpInfo fb = s.resolve_same_matrices(h2.g, h2.lb, h2.ub, h2.lbA, h2.ubA);
    check_solution(s, h2, fb);
    ActiveSetQp<> full(p.num_variables(), p.num_constraints());
    const QpInfo fi = solve(full, h2);
    CHECK_NEAR(fb.objective, fi.objective, 1e-9 * std::abs(fi.objective));
    CHECK(fb.iterations <= fi.iterations);
    CHECK(s.set_matrices(h2.H, h2.A.topRows(3)) == QpStatus::InvalidInput);
    CHECK(s.resolve_same_matrices(h2.g, h2.lb, h2.ub, h2.lbA, h2.ubA).status == QpStatus::InvalidInput);

    // a new Hessian alone keeps the rows of the last load that passed its size
    // checks (h2.A here, not the rejected three rows): same answer as a full solve
    QpProblem h3 = h2;
    h3.H *= 1.01;
    CHECK(s.set_hessian(h3.H) == QpStatus::Solved);
    const QpInfo fb3 = s.resolve_same_matrices(h3.g, h3.lb, h3.ub, h3.lbA, h3.ubA);
    check_solution(s, h3, fb3);
    const QpInfo fi3 = solve(full, h3);
    CHECK_NEAR(fb3.objective, fi3.objective, 1e-9 * std::abs(fi3.objective));
    CHECK(s.set_hessian(h3.H.topRows(3)) == QpStatus::InvalidInput);
    CHECK(s.resolve_same_matrices(h3.g, h3.lb, h3.ub, h3.lbA, h3.ubA).status == QpStatus::InvalidInput);
    ActiveSetQp<> no_rows_yet(p.num_variables(), p.num_constraints());
    CHECK(no_rows_yet.set_hessian(h3.H) == QpStatus::InvalidInput);

    // the iteration cap returns a finite iterate, flagged
    QpSettings capped;
    capped.max_iterations = 3;
    ActiveSetQp<> k(p.num_variables(), p.num_constraints(), capped);
    const QpInfo ki = solve(k, p);
    if (cold.iterations > 3) {
      CHECK(ki.status == QpStatus::MaxIterations);
      CHECK(ki.iterations == 3);
    }
    CHECK(k.solution().allFinite());
  }
}

QpProblem box_problem() {
  // min ½‖x - c‖² over a box with two rows; the solution is easy to reason about
  QpProblem p;
  p.H = MatrixXd::Identity(3, 3);
  p.g = -Eigen::Vector3d(2.0, -3.0, 0.5);
  p.A = MatrixXd(2, 3);
  p.A << 1, 1, 0, 0, 1, 1;
  p.lb = VectorXd::Constant(3, -1.0);
  p.ub = VectorXd::Constant(3, 1.0);
  p.lbA = VectorXd::Constant(2, -1e20);
  p.ubA = VectorXd::Constant(2, 1e20);
  return p;
}

void test_infeasible() {
  {  // lb > ub
    QpProblem p = box_problem();
    p.lb(1) = 2.0;
    ActiveSetQp<> s(3, 2);
    CHECK(solve(s, p).status == QpStatus::Infeasible);
  }
  {  // a side at the wrong infinity excludes every x ("x ≤ -∞" is not "no
     // bound"; fuzz/findings: an upper bound of -2.7e67): Infeasible with a zero
     // certificate, as for crossing bounds, and not InvalidInput
    ActiveSetQp<> s(3, 2);
    for (int c = 0; c < 4; ++c) {
      QpProblem p = box_problem();
      if (c == 0) p.ub(0) = -2.7e67;
      if (c == 1) p.lb(2) = 1e20;
      if (c == 2) p.ubA(1) = -kInf;
      if (c == 3) p.lbA(0) = kInf;
      const QpInfo info = solve(s, p);
      CHECK(info.status == QpStatus::Infeasible);
      CHECK(s.infeasibility_certificate().isZero(0.0));
    }
    const QpProblem ok = box_problem();
    check_solution(s, ok, solve(s, ok));
  }
  {  // rows conflict with the box: x0 + x1 ≥ 3 but x ≤ 1
    QpProblem p = box_problem();
    p.lbA(0) = 3.0;
    ActiveSetQp<> s(3, 2);
    const QpInfo info = solve(s, p);
    CHECK(info.status == QpStatus::Infeasible);
    CHECK(info.iterations < 20);
  }
  {  // inconsistent equality rows: x0 + x1 = 1 and 2x0 + 2x1 = 3
    QpProblem p = box_problem();
    p.A.row(1) << 2, 2, 0;
    p.lbA << 1.0, 3.0;
    p.ubA = p.lbA;
    p.lb.setConstant(-10);
    p.ub.setConstant(10);
    ActiveSetQp<> s(3, 2);
    CHECK(solve(s, p).status == QpStatus::Infeasible);
  }
  {  // a zero row whose bounds exclude 0
    QpProblem p = box_problem();
    p.A.row(1).setZero();
    p.lbA(1) = 0.5;
    ActiveSetQp<> s(3, 2);
    CHECK(solve(s, p).status == QpStatus::Infeasible);
  }
  {  // random infeasible: brute force agrees (covered in test_brute_force too)
    QpProblem p = random_tiny(4, 3, 5, false);
    p.lbA(0) = 50;
    p.ubA(0) = 60;
    ActiveSetQp<> s(4, 3);
    CHECK(solve(s, p).status == QpStatus::Infeasible);
    // after an infeasible problem, a feasible one still solves
    const QpProblem ok = random_tiny(4, 3, 5, false);
    const QpInfo info = solve(s, ok);
    check_solution(s, ok, info);
  }
}

void test_degenerate() {
  // duplicate and linearly dependent rows, all active at the solution
  QpProblem p;
  const int n = 6;
  p.H = MatrixXd::Identity(n, n);
  p.g = -VectorXd::Constant(n, 2.0);
  p.A = MatrixXd::Zero(5, n);
  p.A.row(0) << 1, 1, 0, 0, 0, 0;
  p.A.row(1) = p.A.row(0);                       // duplicate
  p.A.row(2) << 0, 0, 1, 1, 0, 0;
  p.A.row(3) = p.A.row(0) + p.A.row(2);          // dependent
  p.A.row(4) = 2.0 * p.A.row(2);                 // parallel, other scale
  p.lb = VectorXd::Constant(n, -5);
  p.ub = VectorXd::Constant(n, 5);
  p.lbA = VectorXd::Constant(5, -1e20);
  p.ubA.resize(5);
  p.ubA << 1.0, 1.0, 1.0, 2.0, 2.0;
  ActiveSetQp<> s(n, 5);
  const QpInfo info = solve(s, p);
  check_solution(s, p, info);
  CHECK_NEAR(s.solution()(0), 0.5, 1e-10);
  CHECK_NEAR(s.solution()(3), 0.5, 1e-10);
  CHECK_NEAR(s.solution()(4), 2.0, 1e-10);
  // duplicate simple bounds through rows equal to unit vectors, and lb = ub
  QpProblem q = box_problem();
  q.A.row(0) << 1, 0, 0;  // same as x0's bound
  q.ubA(0) = 1.0;
  q.lb(2) = q.ub(2) = 0.25;  // fixed variable
  ActiveSetQp<> t(3, 2);
  const QpInfo ti = solve(t, q);
  check_solution(t, q, ti);
  CHECK_NEAR(t.solution()(2), 0.25, 1e-14);
  CHECK_NEAR(t.solution()(0), 1.0, 1e-12);
  // badly scaled rows give the same solution as unscaled ones
  const KnownQp k = make_known_qp(20, 25, 0.3, 99);
  QpProblem sc = k.p;
  for (int r = 0; r < sc.A.rows(); ++r) {
    const double f = r % 3 == 0 ? 1e6 : (r % 3 == 1 ? 1e-6 : 1.0);
    sc.A.row(r) *= f;
    sc.lbA(r) *= f;
    sc.ubA(r) *= f;
  }
  ActiveSetQp<> a(20, 25);
  const QpInfo ai = solve(a, sc);
  check_solution(a, sc, ai);
  CHECK((a.solution() - k.x).cwiseAbs().maxCoeff() <= 1e-7);
}

// Highly degenerate: far more constraints active at x* than variables, most
// with zero multipliers, plus exact duplicates; the zero-length steps this
// causes must not cycle.
void test_degenerate_vertex() {
  for (unsigned seed = 400; seed < 406; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.2, 1.0);
    const int n = 2 + static_cast<int>(seed % 3) * 4, m = 60;
    QpProblem p;
    MatrixXd M = MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });
    p.H = M.transpose() * M + 0.1 * MatrixXd::Identity(n, n);
    const VectorXd x = VectorXd::NullaryExpr(n, [&] { return u(rng); });
    p.A = MatrixXd::NullaryExpr(m, n, [&] { return u(rng); });
    for (int r = 1; r < m; r += 7) p.A.row(r) = p.A.row(r - 1);
    p.lb = VectorXd::Constant(n, -1e20);
    p.ub = VectorXd::Constant(n, 1e20);
    p.lbA = VectorXd::Constant(m, -1e20);
    p.ubA = p.A * x;
    VectorXd z = VectorXd::Zero(m);
    for (int r = 0; r < m; ++r) {
      if (r % 3 != 0) p.ubA(r) += pos(rng);  // two thirds inactive
      else if (r < 3 * (n - 1)) z(r) = pos(rng);
    }
    p.g = -p.H * x - p.A.transpose() * z;
    ActiveSetQp<> s(n, m);
    const QpInfo info = solve(s, p);
    check_solution(s, p, info);
    CHECK((s.solution() - x).cwiseAbs().maxCoeff() <= 1e-8);
    CHECK(info.iterations < 200);
  }
}

void test_equalities() {
  const KnownQp k = make_known_qp(12, 10, 0.0, 5);
  QpProblem p = k.p;
  // three equality rows and two fixed variables through the known solution
  for (int r = 0; r < 3; ++r) p.lbA(r) = p.ubA(r) = p.A.row(r).dot(k.x) + 0.1;
  p.lb(4) = p.ub(4) = 0.3;
  p.lb(7) = p.ub(7) = -0.2;
  ActiveSetQp<> s(12, 10);
  const QpInfo info = solve(s, p);
  check_solution(s, p, info);
  for (int r = 0; r < 3; ++r) CHECK_NEAR(p.A.row(r).dot(s.solution()), p.lbA(r), 1e-10);
  CHECK_NEAR(s.solution()(4), 0.3, 1e-12);
  CHECK_NEAR(s.solution()(7), -0.2, 1e-12);
  CHECK(info.active_rows >= 3 && info.active_bounds >= 2);
  // re-solve with the equalities released to inequalities on the other side:
  // the warm working set must let them go
  QpProblem q = p;
  q.ubA(0) = 1e20;
  q.lb(4) = -1e20;
  const QpInfo qi = s.resolve_same_matrices(q.g, q.lb, q.ub, q.lbA, q.ubA);
  check_solution(s, q, qi);
}

void test_psd_hessian() {
  // H = diag(1, 1, 0): bounded by the box in the third coordinate
  QpProblem p = box_problem();
  p.H(2, 2) = 0.0;
  p.g(2) = -1.0;  // pushes x2 to its upper bound 1
  ActiveSetQp<> s(3, 2);
  const QpInfo info = solve(s, p);
  CHECK(s.hessian_was_regularized());
  check_solution(s, p, info, 1e-8);
  CHECK_NEAR(s.solution()(2), 1.0, 1e-8);
  CHECK_NEAR(s.solution()(0), 1.0, 1e-8);
  CHECK_NEAR(s.solution()(1), -1.0, 1e-8);
  // without regularisation the same H is a numerical failure, not a crash
  QpSettings none;
  none.hessian_regularization = 0.0;
  ActiveSetQp<> t(3, 2, none);
  CHECK(solve(t, p).status == QpStatus::NumericalFailure);
  // an indefinite H is refused even with regularisation
  QpProblem q = box_problem();
  q.H(1, 1) = -1.0;
  CHECK(solve(s, q).status == QpStatus::NumericalFailure);
  // a random rank-deficient H against brute force
  const QpProblem r = random_tiny(4, 2, 11, true);
  VectorXd xb;
  double fb;
  if (brute_force(r, xb, fb)) {
    ActiveSetQp<> u(4, 2);
    const QpInfo ui = solve(u, r);
    CHECK(ui.status == QpStatus::Solved);
    CHECK_NEAR(ui.objective, fb, 1e-7 * (1 + std::abs(fb)));
  }
}

void test_invalid_input() {
  bool threw = false;
  try {
    QpSettings bad;
    bad.primal_tolerance = -1;
    ActiveSetQp<> s(3, 2, bad);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  CHECK(threw);
  threw = false;
  try {
    ActiveSetQp<6, 4> s(5, 4);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  CHECK(threw);
  QpSettings cap;
  cap.max_iterations = -1;
  CHECK(cap.validate() != nullptr);
  QpSettings acceptance;
  acceptance.acceptance_tolerance = 0.0;
  CHECK(acceptance.validate() != nullptr);
  CHECK(QpSettings{}.validate() == nullptr);

  QpProblem p = box_problem();
  ActiveSetQp<> s(3, 2);
  CHECK(s.resolve_same_matrices(p.g, p.lb, p.ub, p.lbA, p.ubA).status == QpStatus::InvalidInput);
  const VectorXd short_g = p.g.head(2);
  CHECK(s.solve(p.H, short_g, p.A, p.lb, p.ub, p.lbA, p.ubA).status == QpStatus::InvalidInput);
  QpProblem nan = p;
  nan.g(1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(solve(s, nan).status == QpStatus::InvalidInput);
  nan = p;
  nan.H(0, 1) = nan.H(1, 0) = kInf;
  CHECK(solve(s, nan).status == QpStatus::InvalidInput);
  nan = p;
  nan.A(1, 2) = std::numeric_limits<double>::quiet_NaN();
  CHECK(solve(s, nan).status == QpStatus::InvalidInput);
  CHECK(std::string(cotrack::to_string(QpStatus::MaxIterations)) == "MaxIterations");
  CHECK(std::string(cotrack::to_string(QpStatus::Infeasible)) == "Infeasible");
  // and the solver still works afterwards
  const QpInfo info = solve(s, p);
  check_solution(s, p, info);
  CHECK(!s.set_working_set(Eigen::VectorXi::Zero(4)));
}

void test_fixed_size() {
  const KnownQp k = make_known_qp(6, 4, 0.5, 42);
  ActiveSetQp<6, 4> fixed;
  ActiveSetQp<> dyn(6, 4);
  const QpInfo a = solve(fixed, k.p), b = solve(dyn, k.p);
  check_solution(fixed, k.p, a);
  CHECK(a.iterations == b.iterations);
  CHECK((fixed.solution() - dyn.solution()).cwiseAbs().maxCoeff() <= 1e-12);
  // no general rows at all
  QpProblem p = box_problem();
  p.A.resize(0, 3);
  p.lbA.resize(0);
  p.ubA.resize(0);
  ActiveSetQp<3, 0> box;
  const QpInfo bi = solve(box, p);
  check_solution(box, p, bi);
  CHECK_NEAR(box.solution()(0), 1.0, 1e-14);
  CHECK_NEAR(box.solution()(1), -1.0, 1e-14);
  CHECK_NEAR(box.solution()(2), 0.5, 1e-14);
}

void test_no_allocation() {
  const KnownQp k = make_known_qp(200, 300, 0.15, 3);
  KnownQp k2 = k;
  k2.p.g *= 1.01;
  k2.p.H *= 1.01;
  ActiveSetQp<> s(200, 300);
  ActiveSetQp<> t(200, 300);
  QpInfo a, b, c, d;
  long allocations;
  {
    cotrack_test::AllocationCounter count;
    a = solve(s, k.p);                                                       // cold
    b = solve(s, k2.p);                                                      // warm, new matrices
    c = s.resolve_same_matrices(k.p.g, k.p.lb, k.p.ub, k.p.lbA, k.p.ubA);  // warm, same matrices
    s.set_matrices(k2.p.H, k2.p.A);                                            // preparation phase
    c = s.resolve_same_matrices(k.p.g, k.p.lb, k.p.ub, k.p.lbA, k.p.ubA);  // feedback phase
    s.reset();
    d = solve(t, k.p);
    allocations = count.allocations();
  }
  CHECK(allocations == 0);
  CHECK(a.status == QpStatus::Solved && b.status == QpStatus::Solved && c.status == QpStatus::Solved &&
        d.status == QpStatus::Solved);
  const std::string dir = reference_dir();
  QpProblem p;
  if (cotrack::read_qp_file(dir + "di_nu4.qp", p).ok()) {
    ActiveSetQp<> r(p.num_variables(), p.num_constraints());
    cotrack_test::AllocationCounter count;
    solve(r, p);
    solve(r, p);
    r.resolve_same_matrices(p.g, p.lb, p.ub, p.lbA, p.ubA);
    CHECK(count.allocations() == 0);
  }
}

}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());  // the zero-allocation checks below are not blind
  test_known_solutions();
  test_lower_triangle_only();
  test_banded_rows();
  test_structured_rows();
  test_brute_force();
  test_reference_files();
  test_infeasible();
  test_degenerate();
  test_degenerate_vertex();
  test_equalities();
  test_psd_hessian();
  test_invalid_input();
  test_fixed_size();
  test_no_allocation();
  return cotrack_test::report("active_set_qp");
}
