// Specification of distributed/in_process_transport.hpp and of the receiving
// side every transport shares (distributed/inbox.hpp, message_validation.hpp):
// - a message reaches every other agent, never its sender, and not before its
//   delay has passed; with random delays later messages can overtake earlier ones;
// - loss: the fraction lost lies within 4 binomial standard deviations of the
//   loss rate; the same seed repeats the run exactly;
// - a cut link delivers nothing until restored, then delivers again;
// - validation on receipt: NaN, non-positive-definite or asymmetric R, wrong
//   plan size or spacing, non-unit quaternion, unknown or own sender id, an
//   older plan, a duplicate or too old sequence number are each dropped and
//   counted under their reason, and never drained or held;
// - publishing, delivering and draining allocate nothing.
#include <cotrack/distributed/in_process_transport.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "alloc_counter.hpp"
#include "check.hpp"

using namespace cotrack;
using namespace cotrack::distributed;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

MeasurementMessage measurement(AgentId sender, std::uint32_t sequence, double stamp) {
  MeasurementMessage m;
  m.sender = sender;
  m.sequence = sequence;
  m.stamp = stamp;
  m.set(Vec3<double>(1.0 + sequence, 2.0, 0.5), 0.01 * Mat3<double>::Identity());
  return m;
}

PlanMessage plan(AgentId sender, std::uint32_t sequence, double start, std::uint32_t nodes = 3) {
  PlanMessage p;
  p.sender = sender;
  p.sequence = sequence;
  p.start_stamp = start;
  p.node_spacing = 0.1;
  p.node_count = nodes;
  for (std::uint32_t k = 0; k < nodes; ++k) p.nodes[k].p = {0.1 * k, 0.0, 1.5};
  return p;
}

std::size_t drain(InProcessEndpoint& e, std::array<MeasurementMessage, 64>& out) { return e.drain_measurements(out); }

void test_delivery_and_delay() {
  InProcessNetwork net(3, LinkModel{.min_delay = 0.02, .max_delay = 0.02}, 1);
  std::array<MeasurementMessage, 64> out;
  CHECK(net.endpoint(0).publish_measurement(measurement(0, 0, 0.0)));
  CHECK(!net.endpoint(0).publish_measurement(measurement(1, 0, 0.0)));  // not its own
  CHECK(net.endpoint(1).publish_plan(plan(1, 0, 0.0)));
  net.set_time(0.019);
  CHECK(drain(net.endpoint(1), out) == 0);
  CHECK(net.endpoint(0).latest_plan(1) == nullptr);
  net.set_time(0.02);
  CHECK(drain(net.endpoint(0), out) == 0);  // the sender does not hear itself
  CHECK(drain(net.endpoint(1), out) == 1 && out[0].sender == 0 && out[0].z[0] == 1.0);
  CHECK(drain(net.endpoint(2), out) == 1);
  CHECK(drain(net.endpoint(2), out) == 0);  // drained once
  const PlanMessage* p = net.endpoint(0).latest_plan(1);
  CHECK(p != nullptr && p->node_count == 3 && p->nodes[2].p[0] == 0.2);
  CHECK(net.endpoint(2).latest_plan(1) != nullptr);
  CHECK(net.endpoint(1).latest_plan(1) == nullptr);

  // Random delays in [0, 0.1] s: 60 messages sent 1 ms apart arrive out of order.
  InProcessNetwork jitter(2, LinkModel{.min_delay = 0.0, .max_delay = 0.1}, 2);
  std::vector<std::uint32_t> order;
  for (std::uint32_t s = 0; s < 200; ++s) {
    jitter.set_time(0.001 * s);
    if (s < 60) CHECK(jitter.endpoint(0).publish_measurement(measurement(0, s, 0.001 * s)));
    const std::size_t n = drain(jitter.endpoint(1), out);
    for (std::size_t i = 0; i < n; ++i) order.push_back(out[i].sequence);
  }
  CHECK(order.size() == 60);
  int inversions = 0;
  for (std::size_t i = 1; i < order.size(); ++i) inversions += order[i] < order[i - 1];
  CHECK(inversions > 0);
}

LinkCounters lossy_run(std::uint64_t seed, std::uint64_t& received) {
  InProcessNetwork net(3, LinkModel{.loss_rate = 0.2}, seed);
  std::array<MeasurementMessage, 64> out;
  received = 0;
  for (std::uint32_t s = 0; s < 2000; ++s) {
    CHECK(net.endpoint(0).publish_measurement(measurement(0, s, 0.05 * s)));
    received += drain(net.endpoint(1), out) + drain(net.endpoint(2), out);
  }
  return net.link_counters(0);
}

void test_loss() {
  std::uint64_t received = 0, again = 0;
  const LinkCounters c = lossy_run(7, received);
  const LinkCounters d = lossy_run(7, again);
  CHECK(c.sent == 4000);
  CHECK(c.lost + received == c.sent);
  const double n = static_cast<double>(c.sent), sigma = std::sqrt(n * 0.2 * 0.8);
  std::printf("  loss: %llu of %llu lost (rate 0.2, 4 sigma = %.0f)\n", static_cast<unsigned long long>(c.lost),
              static_cast<unsigned long long>(c.sent), 4 * sigma);
  CHECK(std::abs(static_cast<double>(c.lost) - 0.2 * n) < 4 * sigma);
  CHECK(d.lost == c.lost && again == received);  // seeded: repeatable
  std::uint64_t other = 0;
  CHECK(lossy_run(8, other).lost != c.lost);
}

void test_link_cut() {
  InProcessNetwork net(2, LinkModel{.min_delay = 0.01, .max_delay = 0.01}, 3);
  std::array<MeasurementMessage, 64> out;
  std::uint32_t s = 0;
  CHECK(net.endpoint(0).publish_measurement(measurement(0, s++, 0.0)));
  net.cut_link(0, true);
  for (int k = 0; k < 5; ++k) CHECK(net.endpoint(0).publish_measurement(measurement(0, s++, 0.0)));
  CHECK(net.endpoint(0).publish_plan(plan(0, 0, 0.0)));
  net.set_time(0.5);
  CHECK(drain(net.endpoint(1), out) == 1);  // only the one in flight before the cut
  CHECK(net.endpoint(1).latest_plan(0) == nullptr);
  CHECK(net.link_counters(0).cut == 6);
  net.cut_link(0, false);
  CHECK(net.endpoint(0).publish_measurement(measurement(0, s++, 0.5)));
  net.set_time(0.51);
  CHECK(drain(net.endpoint(1), out) == 1 && out[0].sequence == 6);
}

void test_measurement_validation() {
  InProcessNetwork net(3, LinkModel{}, 4);
  InProcessEndpoint& rx = net.endpoint(2);
  std::array<MeasurementMessage, 64> out;

  MeasurementMessage m = measurement(0, 0, 1.0);
  m.z[1] = kNaN;
  CHECK(net.deliver_now(2, m) == DropReason::kNotFinite);
  m = measurement(0, 1, kNaN);
  CHECK(net.deliver_now(2, m) == DropReason::kNotFinite);
  m = measurement(0, 2, 1.0);
  m.R[8] = -0.01;  // indefinite
  CHECK(net.deliver_now(2, m) == DropReason::kBadCovariance);
  m = measurement(0, 3, 1.0);
  m.R[1] = 0.005;  // not symmetric
  CHECK(net.deliver_now(2, m) == DropReason::kBadCovariance);
  m = measurement(0, 4, 1.0);
  m.R = {};
  CHECK(net.deliver_now(2, m) == DropReason::kBadCovariance);
  CHECK(net.deliver_now(2, measurement(3, 0, 1.0)) == DropReason::kUnknownSender);
  CHECK(net.deliver_now(2, measurement(2, 0, 1.0)) == DropReason::kUnknownSender);  // claims to be the receiver
  CHECK(rx.drain_measurements(out) == 0);  // nothing malformed was queued

  CHECK(net.deliver_now(2, measurement(0, 100, 1.0)) == DropReason::kAccepted);
  CHECK(net.deliver_now(2, measurement(0, 100, 1.0)) == DropReason::kDuplicate);
  CHECK(net.deliver_now(2, measurement(0, 98, 0.9)) == DropReason::kAccepted);  // late, within the record
  CHECK(net.deliver_now(2, measurement(0, 98, 0.9)) == DropReason::kDuplicate);
  CHECK(net.deliver_now(2, measurement(0, 36, 0.1)) == DropReason::kOutOfDate);  // 64 behind the newest
  CHECK(net.deliver_now(2, measurement(0, 37, 0.1)) == DropReason::kAccepted);
  CHECK(net.deliver_now(2, measurement(1, 100, 1.0)) == DropReason::kAccepted);  // other sender, own record
  CHECK(rx.drain_measurements(out) == 4);
  CHECK(out[0].sequence == 100 && out[1].sequence == 98 && out[2].sequence == 37 && out[3].sender == 1);

  const DropCounters& c = rx.counters().measurements;
  CHECK(c[DropReason::kNotFinite] == 2);
  CHECK(c[DropReason::kBadCovariance] == 3);
  CHECK(c[DropReason::kUnknownSender] == 2);
  CHECK(c[DropReason::kDuplicate] == 2);
  CHECK(c[DropReason::kOutOfDate] == 1);
  CHECK(c[DropReason::kAccepted] == 4);
  CHECK(c.dropped() == 10);
  CHECK(rx.counters().plans.dropped() == 0);
}

void test_plan_validation() {
  InProcessNetwork net(2, LinkModel{}, 5);
  InProcessEndpoint& rx = net.endpoint(1);
  CHECK(net.deliver_now(1, plan(0, 0, 1.0, 0)) == DropReason::kWrongSize);
  PlanMessage p = plan(0, 1, 1.0);
  p.node_count = kMaxPlanNodes + 1;
  CHECK(net.deliver_now(1, p) == DropReason::kWrongSize);
  p = plan(0, 2, 1.0);
  p.node_spacing = 0.0;
  CHECK(net.deliver_now(1, p) == DropReason::kWrongSize);
  p = plan(0, 3, 1.0);
  p.nodes[1].q = {1.0, 0.1, 0.0, 0.0};  // not unit
  CHECK(net.deliver_now(1, p) == DropReason::kWrongSize);
  p = plan(0, 4, 1.0);
  p.nodes[2].p[2] = kNaN;
  CHECK(net.deliver_now(1, p) == DropReason::kNotFinite);
  p = plan(0, 5, 1.0);
  p.nodes[3].p[2] = kNaN;  // beyond node_count: not part of the plan
  CHECK(net.deliver_now(1, p) == DropReason::kAccepted);
  CHECK(net.deliver_now(1, plan(4, 0, 1.0)) == DropReason::kUnknownSender);
  CHECK(rx.latest_plan(0) != nullptr && rx.latest_plan(0)->sequence == 5);

  CHECK(net.deliver_now(1, plan(0, 6, 1.1)) == DropReason::kAccepted);
  CHECK(net.deliver_now(1, plan(0, 7, 1.05)) == DropReason::kOutOfDate);  // starts before the one held
  CHECK(net.deliver_now(1, plan(0, 6, 1.1)) == DropReason::kOutOfDate);   // the same again
  CHECK(rx.latest_plan(0)->sequence == 6 && rx.latest_plan(0)->start_stamp == 1.1);
  CHECK(rx.latest_plan(7) == nullptr);

  const DropCounters& c = rx.counters().plans;
  CHECK(c[DropReason::kWrongSize] == 4);
  CHECK(c[DropReason::kNotFinite] == 1);
  CHECK(c[DropReason::kUnknownSender] == 1);
  CHECK(c[DropReason::kOutOfDate] == 2);
  CHECK(c[DropReason::kAccepted] == 2);
}

void test_no_allocation() {
  InProcessNetwork net(4, LinkModel{.min_delay = 0.0, .max_delay = 0.05, .loss_rate = 0.1}, 6);
  std::array<MeasurementMessage, 64> out;
  const PlanMessage p = plan(1, 0, 0.0, kMaxPlanNodes);
  cotrack_test::AllocationCounter count;
  for (std::uint32_t s = 0; s < 200; ++s) {
    net.set_time(0.01 * s);
    PlanMessage q = p;
    q.sequence = s;
    q.start_stamp = 0.01 * s;
    CHECK(net.endpoint(1).publish_plan(q));
    CHECK(net.endpoint(s % 4).publish_measurement(measurement(s % 4, s, 0.01 * s)));
    for (AgentId a = 0; a < 4; ++a) {
      drain(net.endpoint(a), out);
      (void)net.endpoint(a).latest_plan(1);
    }
  }
  CHECK(count.allocations() == 0);
}

}  // namespace

int main() {
  test_delivery_and_delay();
  test_loss();
  test_link_cut();
  test_measurement_validation();
  test_plan_validation();
  test_no_allocation();
  return cotrack_test::report("in_process_transport");
}
