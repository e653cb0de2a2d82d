// Specification of cotrack::dds (include/cotrack/dds/dds_transport.hpp), two
// processes on the loopback interface, in a DDS domain given as argv[1]:
// - each agent's plans and measurements reach the other process intact (every
//   field), and an agent never hears its own;
// - malformed messages sent over the wire (NaN z, indefinite R, a plan with no
//   node, an older plan, a repeated sequence number) are dropped on receipt
//   and counted under their reason, never drained or held;
// - both processes shut down cleanly: the test fails if either does not end
//   with success within its alarm (30 s), besides CTest's timeout.
// Without cotrack::dds it reports SKIP (return code 77).
#include <cstdio>

#if !defined(COTRACK_HAS_DDS)
int main() {
  std::printf("SKIP: cotrack::dds is not built (Cyclone DDS not found)\n");
  return 77;
}
#else

#include <cotrack/dds/dds_transport.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <thread>

#include "check.hpp"

using namespace cotrack;
using namespace cotrack::distributed;
using namespace std::chrono_literals;

namespace {

constexpr std::uint32_t kMeasurements = 20, kPlans = 5;

MeasurementMessage measurement(AgentId sender, std::uint32_t sequence) {
  MeasurementMessage m;
  m.sender = sender;
  m.sequence = sequence;
  m.stamp = 0.05 * sequence;
  const double d = 1.0 + sender;
  m.set(Vec3<double>(d, 0.1 * sequence, -0.5), Mat3<double>::Identity() * 0.01 * d);
  m.R[1] = m.R[3] = 0.001;  // an off-diagonal entry, symmetric
  return m;
}

PlanMessage plan(AgentId sender, std::uint32_t sequence, std::uint32_t nodes = 21) {
  PlanMessage p;
  p.sender = sender;
  p.sequence = sequence;
  p.start_stamp = 0.1 * sequence;
  p.node_spacing = 0.05;
  p.node_count = nodes;
  for (std::uint32_t k = 0; k < nodes; ++k) {
    p.nodes[k].p = {1.0 * sender, 0.01 * k, 1.5 + 0.001 * sequence};
    const double a = 0.01 * k;
    p.nodes[k].q = {std::cos(a), 0.0, 0.0, std::sin(a)};
  }
  return p;
}

bool same(const MeasurementMessage& a, const MeasurementMessage& b) {
  return a.sender == b.sender && a.sequence == b.sequence && a.stamp == b.stamp && a.z == b.z && a.R == b.R;
}

bool same(const PlanMessage& a, const PlanMessage& b) {
  if (a.sender != b.sender || a.sequence != b.sequence || a.start_stamp != b.start_stamp ||
      a.node_spacing != b.node_spacing || a.node_count != b.node_count)
    return false;
  for (std::uint32_t k = 0; k < a.node_count; ++k)
    if (a.nodes[k].p != b.nodes[k].p || a.nodes[k].q != b.nodes[k].q) return false;
  return true;
}

// One agent of two: sends its messages (and the malformed ones), receives the
// other's, checks them; returns the process's exit code.
int run_agent(std::uint32_t domain, const std::string& ns, AgentId self) {
  const AgentId other = 1 - self;
  dds::DdsTransport t(dds::DdsSettings{.domain_id = domain, .topic_namespace = ns, .self = self, .team_size = 2});
  CHECK(t.wait_for_readers(1, 10s));

  MeasurementMessage nan_z = measurement(self, 100);
  nan_z.z[0] = std::numeric_limits<double>::quiet_NaN();
  MeasurementMessage indefinite = measurement(self, 101);
  indefinite.R[4] = -1.0;
  CHECK(t.publish_measurement(nan_z));
  CHECK(t.publish_measurement(indefinite));
  for (std::uint32_t s = 0; s < kMeasurements; ++s) CHECK(t.publish_measurement(measurement(self, s)));
  CHECK(t.publish_measurement(measurement(self, 3)));  // repeated sequence number
  CHECK(!t.publish_measurement(measurement(other, 50)));  // not this agent's
  CHECK(t.publish_plan(plan(self, 0, 0)));  // no node
  for (std::uint32_t s = 1; s <= kPlans; ++s) CHECK(t.publish_plan(plan(self, s)));
  CHECK(t.publish_plan(plan(self, 2)));  // older than the one held

  std::array<MeasurementMessage, 64> out;
  std::uint32_t received = 0;
  bool all_match = true;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < deadline) {
    t.wait_for_data(50ms);
    const std::size_t n = t.drain_measurements(out);
    for (std::size_t i = 0; i < n; ++i) {
      all_match = all_match && same(out[i], measurement(other, out[i].sequence)) && out[i].sequence < kMeasurements;
      ++received;
    }
    (void)t.latest_plan(other);  // takes the plans waiting, so that they are counted
    const ReceiveCounters& c = t.counters();
    if (received >= kMeasurements && c.measurements.dropped() >= 3 && c.plans[DropReason::kAccepted] +
                                                                             c.plans.dropped() >= kPlans + 2)
      break;
  }
  const PlanMessage* p = t.latest_plan(other);
  CHECK(received == kMeasurements);
  CHECK(all_match);
  CHECK(p != nullptr && same(*p, plan(other, kPlans)));
  CHECK(t.latest_plan(self) == nullptr);
  const ReceiveCounters& c = t.counters();
  CHECK(c.measurements[DropReason::kNotFinite] == 1);
  CHECK(c.measurements[DropReason::kBadCovariance] == 1);
  CHECK(c.measurements[DropReason::kDuplicate] == 1);
  CHECK(c.measurements.dropped() == 3);
  CHECK(c.measurements[DropReason::kUnknownSender] == 0);  // its own messages never came back
  CHECK(c.plans[DropReason::kWrongSize] == 1);
  CHECK(c.plans[DropReason::kOutOfDate] == 1);
  // Plans are keep-last on DDS: in-order plans may be superseded before they are taken; all that came were valid.
  CHECK(c.plans[DropReason::kAccepted] >= 1 && c.plans.dropped() == 2);
  std::printf("agent %u: %u measurements received, %llu plans accepted, %llu messages dropped\n", self, received,
              static_cast<unsigned long long>(c.plans[DropReason::kAccepted]),
              static_cast<unsigned long long>(c.measurements.dropped() + c.plans.dropped()));

  // Stay until the other agent has had everything: reliable writers linger on
  // delete, but a short wait keeps the shutdown orderly.
  std::this_thread::sleep_for(200ms);
  return cotrack_test::report(self == 0 ? "dds_two_process (agent 0)" : "dds_two_process (agent 1)");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DOMAIN_ID\n", argv[0]);
    return 2;
  }
  const auto domain = static_cast<std::uint32_t>(std::strtoul(argv[1], nullptr, 10));
  // Topics of this run only (another run in the same domain does not interfere).
  const std::string ns = "cotrack_test_" + std::to_string(getpid());
  // Fork before any DDS call: each process creates its own participant.
  const pid_t child = fork();
  if (child < 0) {
    std::perror("fork");
    return 1;
  }
  alarm(30);  // a process that hangs is killed, and the test fails
  if (child == 0) {
    const int rc = run_agent(domain, ns, 1);
    std::fflush(stdout);
    _exit(rc);
  }
  const int parent = run_agent(domain, ns, 0);
  int status = 0;
  CHECK(waitpid(child, &status, 0) == child);
  const bool child_ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (!child_ok) std::fprintf(stderr, "agent 1 ended with status %d\n", status);
  CHECK(child_ok);
  return parent == 0 && child_ok ? 0 : 1;
}
#endif
