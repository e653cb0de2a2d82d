// RTI control step (prepare + feedback) of TrackingNmpc, warm and closed-loop-like:
// between calls the state advances along the plan (plus a small disturbance), as
// in flight. Counters: the split into linearisation, condensing and QP, QP
// iterations, and the p99 of the per-call wall time.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "rti_closed_loop.hpp"

namespace {
using namespace cotrack;
using Quad = Multirotor<4>;

template <class TeamT, class Target, int N, bool HardDistances = false>
void BM_RtiStep(benchmark::State& state) {
  bench::RtiClosedLoop<TeamT, Target, N, HardDistances> loop;
  std::vector<double> wall;
  wall.reserve(1 << 20);
  double linearize = 0, condense = 0, qp = 0, iterations = 0;
  long calls = 0;
  for (auto _ : state) {
    loop.advance();
    const auto t0 = std::chrono::steady_clock::now();
    const NmpcResult r = loop.step();
    wall.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    benchmark::DoNotOptimize(loop.nmpc().rate_command().data());
    linearize += r.linearize_us;
    condense += r.condense_us;
    qp += r.qp_us;
    iterations += r.qp_iterations;
    ++calls;
  }
  std::sort(wall.begin(), wall.end());
  state.counters["lin_us"] = linearize / calls;
  state.counters["cond_us"] = condense / calls;
  state.counters["qp_us"] = qp / calls;
  state.counters["qp_iter"] = iterations / calls;
  state.counters["p50_us"] = wall[wall.size() / 2];
  state.counters["p99_us"] = wall[std::min(wall.size() - 1, wall.size() * 99 / 100)];
}

template <int K>
using Quads = HomogeneousTeam<Quad, K>;

BENCHMARK_TEMPLATE(BM_RtiStep, Quads<1>, ConstantPosition, 20)->Name("rti/quads:1/cp/N:20")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_RtiStep, Quads<2>, ConstantPosition, 20)->Name("rti/quads:2/cp/N:20")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_RtiStep, Quads<4>, ConstantPosition, 20)->Name("rti/quads:4/cp/N:20")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_RtiStep, Quads<8>, ConstantPosition, 20)->Name("rti/quads:8/cp/N:20")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_RtiStep, Quads<1>, ConstantVelocity, 20)->Name("rti/quads:1/cv/N:20")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_RtiStep, Quads<2>, ConstantVelocity, 20)->Name("rti/quads:2/cv/N:20")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_RtiStep, Quads<2>, ConstantPosition, 20, true)
    ->Name("rti/quads:2/cp/N:20/distance_constraints")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_RtiStep, Quads<2>, ConstantPosition, 10)->Name("rti/quads:2/cp/N:10")->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_RtiStep, Quads<2>, ConstantPosition, 40)->Name("rti/quads:2/cp/N:40")->Unit(benchmark::kMicrosecond);
}  // namespace
