// ActiveSetQp on the reference QPs of tests/data/qp (cold; warm from the optimal
// working set; warm from a perturbed problem's working set), and a sweep of
// condensed-MPC-shaped random QPs, n = 40 ... 320. Compare with the DAQP and
// qpOASES figures in tests/data/qp/README.md.
//
// "Solve" cases call solve() and so include the Cholesky factorisation of H, as
// in the NMPC where the Gauss-Newton Hessian changes every step; "Resolve" cases
// call resolve_same_matrices(), the like-for-like comparison with a solver's
// warm re-solve on unchanged matrices; "Feedback" cases time only the
// resolve after an untimed set_matrices() with a changed H (the RTI split).
#include <benchmark/benchmark.h>

#include <cotrack/solve/active_set_qp.hpp>
#include <cotrack/solve/qp_io.hpp>

#include <cstdio>
#include <random>
#include <string>

namespace {

using cotrack::ActiveSetQp;
using cotrack::QpProblem;

std::string reference_dir() {
  std::string file = __FILE__;
  return file.substr(0, file.find_last_of('/')) + "/../tests/data/qp/";
}

const QpProblem& reference(const char* name) {
  static QpProblem problems[4];
  static const char* names[4] = {"quad_nu4.qp", "quad_nu8.qp", "di_nu4.qp", "di_nu8.qp"};
  for (int i = 0; i < 4; ++i) {
    if (std::string(names[i]) != name) continue;
    if (problems[i].g.size() == 0) {
      const auto r = cotrack::read_qp_file(reference_dir() + name, problems[i]);
      if (!r.ok()) std::fprintf(stderr, "%s\n", r.error.c_str());
    }
    return problems[i];
  }
  return problems[0];
}

// The neighbouring problem: g with 0.5 % random relative change, as from one
// control step to the next.
QpProblem perturbed(const QpProblem& p) {
  QpProblem q = p;
  std::mt19937 rng(7);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (int i = 0; i < q.g.size(); ++i) q.g(i) *= 1.0 + 0.005 * nd(rng);
  return q;
}

// Condensed linear MPC of nu double integrators over N = 20 steps (dt = 0.05):
// variables are the stacked inputs, H = Γᵀ Q Γ + R, rows are the cumulative
// sums dt Σ u (the shape of rotor-force bounds after condensing), and |u| ≤ 2.
QpProblem mpc_problem(int n, unsigned seed) {
  const int N = 20, nu = n / N;
  const double dt = 0.05;
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  const int ny = 2 * nu * N;  // position and velocity of each integrator at each step
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(ny, n);
  for (int k = 0; k < N; ++k)
    for (int j = 0; j <= k; ++j)
      for (int a = 0; a < nu; ++a) {
        G(2 * nu * k + a, nu * j + a) = dt * dt * (k - j + 0.5);  // position
        G(2 * nu * k + nu + a, nu * j + a) = dt;                  // velocity
      }
  QpProblem p;
  p.H = G.transpose() * G + 0.01 * Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd ref(ny);
  for (int i = 0; i < ny; ++i) ref(i) = 3.0 * nd(rng);
  p.g = -G.transpose() * ref;
  p.A = Eigen::MatrixXd::Zero(n, n);
  for (int k = 0; k < N; ++k)
    for (int j = 0; j <= k; ++j)
      for (int a = 0; a < nu; ++a) p.A(nu * k + a, nu * j + a) = dt;
  p.lb = Eigen::VectorXd::Constant(n, -2.0);
  p.ub = Eigen::VectorXd::Constant(n, 2.0);
  p.lbA = Eigen::VectorXd::Constant(n, -0.5);
  p.ubA = Eigen::VectorXd::Constant(n, 0.5);
  return p;
}

template <class Solver>
cotrack::QpInfo solve(Solver& s, const QpProblem& p) {
  return s.solve(p.H, p.g, p.A, p.lb, p.ub, p.lbA, p.ubA);
}

void report(benchmark::State& state, const cotrack::QpInfo& info) {
  state.counters["iterations"] = info.iterations;
  state.counters["active"] = info.active_bounds + info.active_rows;
  if (info.status != cotrack::QpStatus::Solved) state.SkipWithError(cotrack::to_string(info.status));
}

void run_cold(benchmark::State& state, const QpProblem& p) {
  ActiveSetQp<> s(p.num_variables(), p.num_constraints());
  cotrack::QpInfo info;
  for (auto _ : state) {
    s.reset();
    info = solve(s, p);
    benchmark::DoNotOptimize(s.solution().data());
  }
  report(state, info);
}

// solve() again from the optimal working set: refactorises H, one pricing pass.
void run_warm_solve(benchmark::State& state, const QpProblem& p) {
  ActiveSetQp<> s(p.num_variables(), p.num_constraints());
  cotrack::QpInfo info = solve(s, p);
  for (auto _ : state) {
    info = solve(s, p);
    benchmark::DoNotOptimize(s.solution().data());
  }
  report(state, info);
}

void run_warm_resolve(benchmark::State& state, const QpProblem& p) {
  ActiveSetQp<> s(p.num_variables(), p.num_constraints());
  cotrack::QpInfo info = solve(s, p);
  for (auto _ : state) {
    info = s.resolve_same_matrices(p.g, p.lb, p.ub, p.lbA, p.ubA);
    benchmark::DoNotOptimize(s.solution().data());
  }
  report(state, info);
}

// Alternates the problem and its perturbed neighbour, so every solve starts
// from the other one's optimal working set; the time is per solve.
void run_perturbed(benchmark::State& state, const QpProblem& p, bool same_matrices) {
  const QpProblem q = perturbed(p);
  ActiveSetQp<> s(p.num_variables(), p.num_constraints());
  cotrack::QpInfo a = solve(s, q), b;
  for (auto _ : state) {
    if (same_matrices) {
      a = s.resolve_same_matrices(q.g, q.lb, q.ub, q.lbA, q.ubA);
      b = s.resolve_same_matrices(p.g, p.lb, p.ub, p.lbA, p.ubA);
    } else {
      a = solve(s, q);
      b = solve(s, p);
    }
    benchmark::DoNotOptimize(s.solution().data());
  }
  state.SetItemsProcessed(2 * state.iterations());
  state.counters["time_per_solve"] =
      benchmark::Counter(2.0 * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["iterations"] = 0.5 * (a.iterations + b.iterations);
  if (a.status != cotrack::QpStatus::Solved || b.status != cotrack::QpStatus::Solved)
    state.SkipWithError("not solved");
}

// Real-time-iteration split: set_matrices() (preparation, untimed) with a
// Hessian that changes every step, then the timed feedback re-solve for the
// neighbouring g. Alternates two problems as run_perturbed does.
void run_feedback(benchmark::State& state, const QpProblem& p) {
  QpProblem q = perturbed(p);
  q.H *= 1.001;
  ActiveSetQp<> s(p.num_variables(), p.num_constraints());
  solve(s, q);
  cotrack::QpInfo info;
  bool flip = false;
  for (auto _ : state) {
    const QpProblem& r = flip ? q : p;
    flip = !flip;
    state.PauseTiming();
    s.set_matrices(r.H, r.A);
    state.ResumeTiming();
    info = s.resolve_same_matrices(r.g, r.lb, r.ub, r.lbA, r.ubA);
    benchmark::DoNotOptimize(s.solution().data());
  }
  report(state, info);
}

#define COTRACK_QP_REFERENCE(name)                                                                          \
  void BM_##name##_Cold(benchmark::State& s) { run_cold(s, reference(#name ".qp")); }                      \
  void BM_##name##_WarmSolve(benchmark::State& s) { run_warm_solve(s, reference(#name ".qp")); }           \
  void BM_##name##_WarmResolve(benchmark::State& s) { run_warm_resolve(s, reference(#name ".qp")); }       \
  void BM_##name##_PerturbedSolve(benchmark::State& s) { run_perturbed(s, reference(#name ".qp"), false); } \
  void BM_##name##_PerturbedResolve(benchmark::State& s) { run_perturbed(s, reference(#name ".qp"), true); } \
  void BM_##name##_Feedback(benchmark::State& s) { run_feedback(s, reference(#name ".qp")); }               \
  BENCHMARK(BM_##name##_Cold)->Unit(benchmark::kMicrosecond);                                               \
  BENCHMARK(BM_##name##_WarmSolve)->Unit(benchmark::kMicrosecond);                                          \
  BENCHMARK(BM_##name##_WarmResolve)->Unit(benchmark::kMicrosecond);                                        \
  BENCHMARK(BM_##name##_PerturbedSolve)->Unit(benchmark::kMicrosecond);                                     \
  BENCHMARK(BM_##name##_PerturbedResolve)->Unit(benchmark::kMicrosecond);                                   \
  BENCHMARK(BM_##name##_Feedback)->Unit(benchmark::kMicrosecond)

COTRACK_QP_REFERENCE(quad_nu4);
COTRACK_QP_REFERENCE(quad_nu8);
COTRACK_QP_REFERENCE(di_nu4);
COTRACK_QP_REFERENCE(di_nu8);

void BM_MpcSweep_Cold(benchmark::State& state) { run_cold(state, mpc_problem(static_cast<int>(state.range(0)), 1)); }
void BM_MpcSweep_WarmSolve(benchmark::State& state) {
  run_warm_solve(state, mpc_problem(static_cast<int>(state.range(0)), 1));
}
void BM_MpcSweep_PerturbedSolve(benchmark::State& state) {
  run_perturbed(state, mpc_problem(static_cast<int>(state.range(0)), 1), false);
}
void BM_MpcSweep_PerturbedResolve(benchmark::State& state) {
  run_perturbed(state, mpc_problem(static_cast<int>(state.range(0)), 1), true);
}
void BM_MpcSweep_Feedback(benchmark::State& state) {
  run_feedback(state, mpc_problem(static_cast<int>(state.range(0)), 1));
}
BENCHMARK(BM_MpcSweep_Feedback)->DenseRange(40, 320, 40)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MpcSweep_Cold)->DenseRange(40, 320, 40)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MpcSweep_WarmSolve)->DenseRange(40, 320, 40)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MpcSweep_PerturbedSolve)->DenseRange(40, 320, 40)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MpcSweep_PerturbedResolve)->DenseRange(40, 320, 40)->Unit(benchmark::kMicrosecond);

}  // namespace
