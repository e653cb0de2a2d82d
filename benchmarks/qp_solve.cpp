// qp_solve: solves the QPs in exchange files (DESIGN.md format) with
// ActiveSetQp and prints status, objective, KKT residuals, iterations and time,
// e.g. to replay the QP of a failing control step.
//
//   qp_solve [--repeat N] [--max-iterations K] file.qp [more.qp ...]
//
// Times are medians over N solves (default 100): cold (reset before each),
// warm solve() from the optimal working set (refactorises H) and warm
// resolve_same_matrices() (reuses the factorisation). Exit code 0 if every file
// was read and solved, 1 otherwise.
#include <cotrack/solve/active_set_qp.hpp>
#include <cotrack/solve/qp_io.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

template <class F>
double median_us(int repeat, F&& f) {
  std::vector<double> t(static_cast<std::size_t>(repeat));
  for (double& ti : t) {
    const auto start = std::chrono::steady_clock::now();
    f();
    ti = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  }
  std::nth_element(t.begin(), t.begin() + repeat / 2, t.end());
  return t[static_cast<std::size_t>(repeat / 2)];
}

int usage() {
  std::fprintf(stderr, "usage: qp_solve [--repeat N] [--max-iterations K] file.qp [more.qp ...]\n");
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 100;
  cotrack::QpSettings settings;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--max-iterations") && i + 1 < argc) {
      settings.max_iterations = std::atoi(argv[++i]);
    } else if (argv[i][0] == '-') {
      return usage();
    } else {
      files.emplace_back(argv[i]);
    }
  }
  if (files.empty()) return usage();
  if (const char* msg = settings.validate()) {
    std::fprintf(stderr, "%s\n", msg);
    return 1;
  }
  bool all_ok = true;
  for (const std::string& file : files) {
    cotrack::QpProblem p;
    const cotrack::QpIoResult io = cotrack::read_qp_file(file, p);
    if (!io.ok()) {
      std::fprintf(stderr, "%s\n", io.error.c_str());
      all_ok = false;
      continue;
    }
    cotrack::ActiveSetQp<> solver(p.num_variables(), p.num_constraints(), settings);
    auto solve = [&] { return solver.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA); };
    const cotrack::QpInfo info = solve();
    std::printf("%s: n = %d, m = %d\n", file.c_str(), p.num_variables(), p.num_constraints());
    std::printf("  status          %s\n", cotrack::to_string(info.status));
    std::printf("  objective       %.12e\n", info.objective);
    std::printf("  iterations      %d (active: %d bounds, %d rows)\n", info.iterations, info.active_bounds,
                info.active_rows);
    std::printf("  residuals       stationarity %.2e, primal %.2e, dual %.2e, complementarity %.2e\n",
                info.stationarity_residual, info.primal_residual, info.dual_residual,
                info.complementarity_residual);
    if (solver.hessian_was_regularized()) std::printf("  note            H was regularised (not positive definite)\n");
    const double cold = median_us(repeat, [&] {
      solver.reset();
      solve();
    });
    solve();
    const double warm = median_us(repeat, [&] { solve(); });
    const double resolve =
        median_us(repeat, [&] { solver.resolve_same_matrices(p.g, p.lb, p.ub, p.lbA, p.ubA); });
    std::printf("  time [us]       cold %.1f, warm solve %.1f, warm resolve %.1f (median of %d)\n", cold, warm,
                resolve, repeat);
    all_ok = all_ok && info.status == cotrack::QpStatus::Solved;
  }
  return all_ok ? 0 : 1;
}
