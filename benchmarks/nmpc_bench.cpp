// RTI control step (prepare + feedback) of TrackingNmpc, warm and closed-loop-like:
// between calls the state advances along the plan (plus a small disturbance), as
// in flight. Counters: the split into linearisation, condensing and QP, QP
// iterations, and the p99 of the per-call wall time.
#include <benchmark/benchmark.h>

#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/solve/sqp_rti.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

namespace {
using namespace cotrack;
using Quad = Multirotor<4>;

template <class TeamT, std::size_t... I>
TeamT thesis_quadrotors(std::index_sequence<I...>) {
  return TeamT(((void)I, presets::thesis_quadrotor())...);
}

template <class TeamT, class Target, int N, bool HardDistances = false>
void BM_RtiStep(benchmark::State& state) {
  TeamT team = thesis_quadrotors<TeamT>(std::make_index_sequence<TeamT::size>{});
  std::array<Vec3<double>, TeamT::size> positions;
  for (int i = 0; i < TeamT::size; ++i) {
    const double angle = 2 * 3.14159265358979 * i / TeamT::size;
    positions[i] = Vec3<double>(1.2 * std::cos(angle), 1.2 * std::sin(angle), 2.0);
  }
  NmpcSettings settings;
  settings.perception_weight = 10;
  settings.avoidance.weight = TeamT::size > 1 ? 1.0 : 0.0;
  settings.distance_constraints.enabled = HardDistances;  // agents start 2.4 m apart, d_min 0.8 m
  TrackingNmpc<TeamT, Target, N> nmpc(team, Target{}, settings);
  ReferenceWeights weights;
  weights.position = Vec3<double>(0, 0, 1);
  for (int i = 0; i < TeamT::size; ++i) {
    AgentReference ref;
    ref.position = positions[i];
    nmpc.set_reference(i, ref);
    nmpc.set_weights(i, weights);
  }
  Mat<double, 3, N + 1> target;
  for (int k = 0; k <= N; ++k) target.col(k) = Vec3<double>(0.01 * k, 0, 0);
  nmpc.set_target_prediction(target);
  auto x = team.hover_state(positions);
  const Mat<double, Target::dim, Target::dim> P0 = Mat<double, Target::dim, Target::dim>::Identity() * 1e-2;
  for (int i = 0; i < 20; ++i) {  // settle into the closed loop before timing
    nmpc.step(x, P0);
    x = nmpc.planned_states()[1];
  }
  std::vector<double> wall;
  wall.reserve(1 << 20);
  double linearize = 0, condense = 0, qp = 0, iterations = 0;
  long calls = 0;
  int disturbance = 0;
  for (auto _ : state) {
    x = nmpc.planned_states()[1];
    x(0) += 1e-3 * ((++disturbance % 7) - 3);  // keep the QP honest: the plan is never exact
    const auto t0 = std::chrono::steady_clock::now();
    const NmpcResult r = nmpc.step(x, P0);
    wall.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    benchmark::DoNotOptimize(nmpc.rate_command().data());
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
