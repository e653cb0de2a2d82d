// A fixed number of RTI control steps in the closed loop of bench_nmpc, for
// instruction-level profiling, where Google Benchmark's adaptive iteration
// count gets in the way:
//   valgrind --tool=callgrind build/default/benchmarks/nmpc_profile 1 50
// runs 20 settling steps and then 50 measured ones for one quadrotor and prints
// the time per step and a checksum of the commands, so two builds can be
// compared step for step. Cases: 1, 2 or 4 quadrotors (constant-position target,
// N = 20), and "2d" for two with hard distance constraints.
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/solve/sqp_rti.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>

namespace {
using namespace cotrack;
using Quad = Multirotor<4>;

template <class TeamT, std::size_t... I>
TeamT thesis_quadrotors(std::index_sequence<I...>) {
  return TeamT(((void)I, presets::thesis_quadrotor())...);
}

/// The set-up of bench_nmpc's BM_RtiStep: agents on a 1.2 m circle at 2 m height,
/// perception weight 10, avoidance on for teams, a slowly moving target.
template <int K, bool HardDistances = false>
int run(int steps) {
  using TeamT = HomogeneousTeam<Quad, K>;
  constexpr int N = 20;
  TeamT team = thesis_quadrotors<TeamT>(std::make_index_sequence<K>{});
  std::array<Vec3<double>, K> positions;
  for (int i = 0; i < K; ++i) {
    const double angle = 2 * 3.14159265358979 * i / K;
    positions[i] = Vec3<double>(1.2 * std::cos(angle), 1.2 * std::sin(angle), 2.0);
  }
  NmpcSettings settings;
  settings.perception_weight = 10;
  settings.avoidance.weight = K > 1 ? 1.0 : 0.0;
  settings.distance_constraints.enabled = HardDistances;
  TrackingNmpc<TeamT, ConstantPosition, N> nmpc(team, ConstantPosition{}, settings);
  ReferenceWeights weights;
  weights.position = Vec3<double>(0, 0, 1);
  for (int i = 0; i < K; ++i) {
    AgentReference ref;
    ref.position = positions[i];
    nmpc.set_reference(i, ref);
    nmpc.set_weights(i, weights);
  }
  Mat<double, 3, N + 1> target;
  for (int k = 0; k <= N; ++k) target.col(k) = Vec3<double>(0.01 * k, 0, 0);
  nmpc.set_target_prediction(target);
  auto x = team.hover_state(positions);
  const Mat<double, 3, 3> P0 = Mat<double, 3, 3>::Identity() * 1e-2;
  for (int i = 0; i < 20; ++i) {
    nmpc.step(x, P0);
    x = nmpc.planned_states()[1];
  }
  double checksum = 0;
  int disturbance = 0, failures = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < steps; ++i) {
    x = nmpc.planned_states()[1];
    x(0) += 1e-3 * ((++disturbance % 7) - 3);
    const NmpcResult r = nmpc.step(x, P0);
    failures += r.status != NmpcStatus::Ok;
    checksum += nmpc.rate_command().sum() + r.cost.total();
  }
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%d quadrotor(s)%s: %d steps, %.1f us/step, %d not Ok, checksum %.12e\n", K,
              HardDistances ? " with distance constraints" : "", steps, us / steps, failures, checksum);
  return failures == 0 ? 0 : 1;
}
}  // namespace

int main(int argc, char** argv) {
  const std::string which = argc > 1 ? argv[1] : "1";
  const int steps = argc > 2 ? std::atoi(argv[2]) : 50;
  if (steps < 1) {
    std::fprintf(stderr, "usage: nmpc_profile [1|2|2d|4] [steps >= 1]\n");
    return 2;
  }
  if (which == "1") return run<1>(steps);
  if (which == "2") return run<2>(steps);
  if (which == "2d") return run<2, true>(steps);
  if (which == "4") return run<4>(steps);
  std::fprintf(stderr, "usage: nmpc_profile [1|2|2d|4] [steps >= 1]\n");
  return 2;
}
