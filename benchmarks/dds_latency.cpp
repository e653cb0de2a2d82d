// One-way latency of cotrack::dds over the loopback interface: a sender
// process publishes a camera measurement and a 21-node plan every period,
// stamped with CLOCK_MONOTONIC (one clock for both processes); the receiver
// process waits on its DdsTransport (waitset), takes, validates and reads
// them, and records now − stamp. Prints p50/p99/max per message kind.
//
//   dds_latency DOMAIN_ID [COUNT=2000] [RATE_HZ=500]
#include <cotrack/dds/dds_transport.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

using namespace cotrack;
using namespace cotrack::distributed;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_now() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

std::string cpu_name() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, isa = "x86-64";
  std::string name = "unknown CPU";
  bool avx512 = false, avx2 = false;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0 && name == "unknown CPU") name = line.substr(line.find(':') + 2);
    if (line.rfind("flags", 0) == 0) {
      avx512 = avx512 || line.find(" avx512f") != std::string::npos;
      avx2 = avx2 || line.find(" avx2") != std::string::npos;
    }
  }
  return name + ", " + (avx512 ? "AVX-512" : avx2 ? "AVX2" : isa) + ", " +
         std::to_string(std::thread::hardware_concurrency()) + " cores";
}

void print_quantiles(const char* kind, std::vector<double> us, std::uint32_t sent) {
  if (us.empty()) {
    std::printf("%-12s none received of %u\n", kind, sent);
    return;
  }
  std::sort(us.begin(), us.end());
  const auto at = [&](double q) { return us[static_cast<std::size_t>(std::ceil(q * us.size())) - 1]; };
  std::printf("%-12s n=%zu of %u  p50 %.1f us  p99 %.1f us  max %.1f us\n", kind, us.size(), sent, at(0.50), at(0.99),
              us.back());
}

int send(std::uint32_t domain, const std::string& ns, std::uint32_t count, double rate) {
  dds::DdsTransport t(dds::DdsSettings{.domain_id = domain, .topic_namespace = ns, .self = 0, .team_size = 2});
  if (!t.wait_for_readers(1, 10s)) return 1;
  std::this_thread::sleep_for(200ms);  // let the receiver's discovery settle too
  PlanMessage p;
  p.sender = 0;
  p.node_spacing = 0.05;
  p.node_count = 21;
  MeasurementMessage m;
  m.sender = 0;
  m.set(Vec3<double>(1.0, 2.0, 0.0), 0.01 * Mat3<double>::Identity());
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  auto next = Clock::now();
  for (std::uint32_t i = 0; i < count; ++i) {
    m.sequence = p.sequence = i;
    m.stamp = seconds_now();
    t.publish_measurement(m);
    p.start_stamp = seconds_now();
    t.publish_plan(p);
    next += period;
    std::this_thread::sleep_until(next);
  }
  std::this_thread::sleep_for(500ms);
  return 0;
}

int receive(std::uint32_t domain, const std::string& ns, std::uint32_t count) {
  dds::DdsTransport t(dds::DdsSettings{.domain_id = domain, .topic_namespace = ns, .self = 1, .team_size = 2});
  std::vector<double> measurement_us, plan_us;
  measurement_us.reserve(count);
  plan_us.reserve(count);
  std::array<MeasurementMessage, 64> out;
  std::int64_t last_plan = -1;
  const auto deadline = Clock::now() + 60s;
  while (measurement_us.size() < count && Clock::now() < deadline) {
    if (!t.wait_for_data(100ms)) continue;
    const std::size_t n = t.drain_measurements(out);
    const PlanMessage* p = t.latest_plan(0);
    const double now = seconds_now();
    for (std::size_t i = 0; i < n; ++i) measurement_us.push_back(1e6 * (now - out[i].stamp));
    if (p && p->sequence > last_plan) {
      plan_us.push_back(1e6 * (now - p->start_stamp));
      last_plan = p->sequence;
    }
    if (p && p->sequence + 1 == count && measurement_us.size() == count) break;
  }
  std::printf("dds_latency: loopback, one way, %s\n", cpu_name().c_str());
  print_quantiles("measurement", measurement_us, count);
  print_quantiles("plan", plan_us, count);
  std::printf("dropped on receipt: %llu\n",
              static_cast<unsigned long long>(t.counters().measurements.dropped() + t.counters().plans.dropped()));
  return measurement_us.size() == count ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DOMAIN_ID [COUNT] [RATE_HZ]\n", argv[0]);
    return 2;
  }
  const auto domain = static_cast<std::uint32_t>(std::strtoul(argv[1], nullptr, 10));
  const auto count = argc > 2 ? static_cast<std::uint32_t>(std::strtoul(argv[2], nullptr, 10)) : 2000u;
  const double rate = argc > 3 ? std::strtod(argv[3], nullptr) : 500.0;
  if (count == 0 || !(rate > 0.0)) return 2;
  const std::string ns = "cotrack_bench_" + std::to_string(getpid());  // this run's topics only
  const pid_t child = fork();  // before any DDS call
  if (child < 0) return 1;
  if (child == 0) _exit(send(domain, ns, count, rate));
  const int rc = receive(domain, ns, count);
  int status = 0;
  waitpid(child, &status, 0);
  return rc == 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : 1;
}
