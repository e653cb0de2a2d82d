// libFuzzer target: arbitrary bytes as a QP exchange file (solve/qp_io.hpp).
// The reader must refuse a bad file with a message and never crash; when a file
// parses, the active-set QP solves it and what it reports is checked against
// the data, independently of the solver's own residuals:
// - Solved: a finite solution and multipliers whose KKT residuals (stationarity,
//   bounds and rows, multiplier signs, complementarity; relative to the data's
//   scale) are at most 1e-6, and never with a lower side at +∞ or an upper
//   side at -∞ (no x meets it);
// - Infeasible: no feasibility witness exists among the box projections of 0
//   and of the returned iterate (a witness that meets every row exactly
//   would prove the report wrong);
// - InvalidInput never follows a successful parse (the reader already
//   refused what the solver refuses).
#include <cotrack/solve/active_set_qp.hpp>
#include <cotrack/solve/qp_io.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

namespace {

using namespace cotrack;
using Eigen::VectorXd;

#define FUZZ_CHECK(condition)                                                                          \
  do {                                                                                                 \
    if (!(condition)) {                                                                                \
      std::fprintf(stderr, "qp_file_fuzzer: check failed: %s (line %d)\n", #condition, __LINE__);     \
      std::abort();                                                                                    \
    }                                                                                                  \
  } while (false)

std::string scratch_path;  // one file per fuzzing process

bool bounded(double b) { return std::abs(b) < kQpInfinity; }

/// Largest violation of lo ≤ v ≤ hi, relative to 1 + |v| and the row's scale.
double violation(double v, double lo, double hi, double scale) {
  double worst = 0;
  if (bounded(hi)) worst = std::max(worst, v - hi);
  if (bounded(lo)) worst = std::max(worst, lo - v);
  return worst / (scale * (1 + std::abs(v)));
}

/// Worst relative KKT residual of (x, z_b, z_A) for H x + g + z_b + Aᵀ z_A = 0,
/// z > 0 only at an upper bound, z < 0 only at a lower one.
double kkt_residual(const QpProblem& qp, const VectorXd& x, const VectorXd& zb, const VectorXd& zr) {
  const VectorXd Hx = qp.H * x;
  const VectorXd Atz = qp.A.transpose() * zr;
  const VectorXd r = Hx + qp.g + zb + Atz;
  const auto inf_norm = [](const VectorXd& v) { return v.size() ? v.cwiseAbs().maxCoeff() : 0.0; };
  double worst = inf_norm(r) / (1 + inf_norm(Hx) + inf_norm(qp.g) + inf_norm(zb) + inf_norm(Atz));
  const double z_scale = 1 + std::max(inf_norm(zb), inf_norm(zr));
  auto side = [&](double v, double lo, double hi, double z, double scale) {
    worst = std::max(worst, violation(v, lo, hi, scale));
    const double gap = z > 0 ? (bounded(hi) ? std::abs(hi - v) : HUGE_VAL) : (bounded(lo) ? std::abs(v - lo) : HUGE_VAL);
    if (z == 0) return;
    // A multiplier on an absent side is wrong whatever its size.
    worst = std::max(worst, std::isinf(gap) ? std::abs(z) / z_scale
                                            : std::abs(z) * gap / (z_scale * scale * (1 + std::abs(v))));
  };
  static const bool verbose = std::getenv("COTRACK_FUZZ_VERBOSE") != nullptr;
  double reported = worst;
  auto report = [&](const char* what, int i) {
    if (verbose && worst > reported) std::fprintf(stderr, "  %s %d: residual %.3e\n", what, i, worst);
    reported = worst;
  };
  report("stationarity", 0);
  for (int i = 0; i < qp.num_variables(); ++i) {
    side(x(i), qp.lb(i), qp.ub(i), zb(i), 1.0);
    report("bound", i);
  }
  for (int k = 0; k < qp.num_constraints(); ++k) {
    // QpSettings::primal_tolerance: a row's tolerance scales with its largest
    // coefficient, a zero row's (its value is 0 for every x) is 1, as a bound's
    const double largest = qp.A.row(k).cwiseAbs().maxCoeff(), scale = largest > 0 ? largest : 1.0;
    side(qp.A.row(k).dot(x), qp.lbA(k), qp.ubA(k), zr(k), scale);
    report("row", k);
  }
  return worst;
}

/// True if a lower side is at +∞ or an upper side at -∞: no x meets it.
bool side_at_wrong_infinity(const QpProblem& qp) {
  return (qp.lb.array() >= kQpInfinity).any() || (qp.ub.array() <= -kQpInfinity).any() ||
         (qp.lbA.array() >= kQpInfinity).any() || (qp.ubA.array() <= -kQpInfinity).any();
}

/// True if `x` projected onto the box meets every bound and row exactly.
bool feasible_witness(const QpProblem& qp, VectorXd x) {
  if (side_at_wrong_infinity(qp)) return false;
  for (int i = 0; i < qp.num_variables(); ++i) {
    if (bounded(qp.lb(i)) && bounded(qp.ub(i)) && qp.lb(i) > qp.ub(i)) return false;
    if (!std::isfinite(x(i))) x(i) = 0;
    if (bounded(qp.lb(i))) x(i) = std::max(x(i), qp.lb(i));
    if (bounded(qp.ub(i))) x(i) = std::min(x(i), qp.ub(i));
  }
  for (int k = 0; k < qp.num_constraints(); ++k) {
    const double v = qp.A.row(k).dot(x);
    if (!std::isfinite(v) || (bounded(qp.lbA(k)) && v < qp.lbA(k)) || (bounded(qp.ubA(k)) && v > qp.ubA(k)))
      return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  scratch_path = "/tmp/cotrack_qp_file_fuzzer_" + std::to_string(::getpid()) + ".qp";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(scratch_path.c_str(), "wb");
  FUZZ_CHECK(f != nullptr);
  FUZZ_CHECK(std::fwrite(data, 1, size, f) == size);
  FUZZ_CHECK(std::fclose(f) == 0);

  QpProblem qp;
  const QpIoResult read = read_qp_file(scratch_path, qp);
  if (!read.ok()) {
    FUZZ_CHECK(qp.g.size() == 0);  // a refused file leaves the problem unchanged
    return 0;
  }
  const int n = qp.num_variables(), m = qp.num_constraints();
  FUZZ_CHECK(n >= 1 && m >= 0 && qp.H.rows() == n && qp.A.cols() == n);

  ActiveSetQp<> solver(n, m);
  const QpInfo info = solver.solve(qp.H, qp.g, qp.A, qp.lb, qp.ub, qp.lbA, qp.ubA);
  FUZZ_CHECK(info.status != QpStatus::InvalidInput);
  if (info.status == QpStatus::Solved) {
    const VectorXd x = solver.solution(), zb = solver.bound_multipliers(), zr = solver.row_multipliers().head(m);
    FUZZ_CHECK(x.allFinite() && zb.allFinite() && zr.allFinite());
    FUZZ_CHECK(!side_at_wrong_infinity(qp));
    const double residual = kkt_residual(qp, x, zb, zr);
    if (!(residual <= 1e-6))
      std::fprintf(stderr,
                   "qp_file_fuzzer: KKT residual %.3e (n %d, m %d); the solver's own: stationarity %.3e primal %.3e "
                   "dual %.3e complementarity %.3e\n",
                   residual, n, m, info.stationarity_residual, info.primal_residual, info.dual_residual,
                   info.complementarity_residual);
    FUZZ_CHECK(residual <= 1e-6);
  }
  if (info.status == QpStatus::Infeasible) {
    FUZZ_CHECK(!feasible_witness(qp, VectorXd::Zero(n)));
    FUZZ_CHECK(!feasible_witness(qp, solver.solution()));
  }
  return 0;
}
