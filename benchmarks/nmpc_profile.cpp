// A fixed number of RTI control steps in the closed loop of bench_nmpc, for
// instruction-level profiling, where Google Benchmark's adaptive iteration
// count gets in the way:
//   valgrind --tool=callgrind build/default/benchmarks/nmpc_profile 1 50
// runs 20 settling steps and then 50 measured ones for one quadrotor and prints
// the time per step and a checksum of the commands, so two builds can be
// compared step for step. Cases: 1, 2 or 4 quadrotors (constant-position target,
// N = 20), and "2d" for two with hard distance constraints.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rti_closed_loop.hpp"

namespace {
using namespace cotrack;

template <int K, bool HardDistances = false>
int run(int steps) {
  bench::RtiClosedLoop<HomogeneousTeam<Multirotor<4>, K>, ConstantPosition, 20, HardDistances> loop;
  double checksum = 0;
  int failures = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < steps; ++i) {
    loop.advance();
    const NmpcResult r = loop.step();
    failures += r.status != NmpcStatus::Ok;
    checksum += loop.nmpc().rate_command().sum() + r.cost.total();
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
