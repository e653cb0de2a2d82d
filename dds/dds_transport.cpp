// cotrack::dds: DdsTransport over Cyclone DDS's C API (include/cotrack/dds/dds_transport.hpp).
#include "cotrack/dds/dds_transport.hpp"

#include <dds/dds.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "cotrack_msgs.h"
#include "loopback_config.hpp"

namespace cotrack::dds {
namespace {

using distributed::MeasurementMessage;
using distributed::PlanMessage;
using WirePlan = cotrack_msg_dds__Plan_;
using WireMeasurement = cotrack_msg_dds__CameraMeasurement_;

static_assert(sizeof(WirePlan::nodes) / sizeof(WirePlan::nodes[0]) == distributed::kMaxPlanNodes,
              "cotrack_msgs.idl's Plan_.nodes must hold kMaxPlanNodes nodes");

[[noreturn]] void fail(const std::string& what, dds_return_t rc) {
  throw std::runtime_error("cotrack::dds: " + what + ": " + dds_strretcode(rc < 0 ? -rc : rc));
}

dds_entity_t check(dds_entity_t e, const char* what) {
  if (e < 0) fail(what, e);
  return e;
}

// Domains this library created, with how many transports use each. A domain
// created by anyone else in the process (possibly not loopback-only) is refused.
struct DomainRegistry {
  std::mutex mutex;
  std::map<std::uint32_t, std::pair<dds_entity_t, int>> domains;
};
DomainRegistry& registry() {
  static DomainRegistry r;
  return r;
}

void acquire_domain(std::uint32_t id) {
  DomainRegistry& r = registry();
  std::lock_guard lock(r.mutex);
  auto it = r.domains.find(id);
  if (it != r.domains.end()) {
    ++it->second.second;
    return;
  }
  const dds_entity_t domain = dds_create_domain(id, detail::kLoopbackConfig);
  if (domain < 0)
    fail("cannot create DDS domain " + std::to_string(id) +
             " with the loopback-only configuration (is it already in use in this process?)",
         domain);
  r.domains.emplace(id, std::make_pair(domain, 1));
}

void release_domain(std::uint32_t id) {
  DomainRegistry& r = registry();
  std::lock_guard lock(r.mutex);
  auto it = r.domains.find(id);
  if (it == r.domains.end() || --it->second.second > 0) return;
  dds_delete(it->second.first);
  r.domains.erase(it);
}

bool valid_namespace(const std::string& ns) {
  return !ns.empty() && ns.front() != '/' && ns.back() != '/' &&
         std::all_of(ns.begin(), ns.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '/'; });
}

WirePlan to_wire(const PlanMessage& p) {
  WirePlan w{};
  w.sender = p.sender;
  w.sequence_number = p.sequence;
  w.start_stamp = p.start_stamp;
  w.node_spacing = p.node_spacing;
  w.node_count = p.node_count;
  for (std::size_t k = 0; k < distributed::kMaxPlanNodes; ++k) {
    std::copy(p.nodes[k].p.begin(), p.nodes[k].p.end(), w.nodes[k].p);
    std::copy(p.nodes[k].q.begin(), p.nodes[k].q.end(), w.nodes[k].q);
  }
  return w;
}

PlanMessage from_wire(const WirePlan& w) {
  PlanMessage p;
  p.sender = w.sender;
  p.sequence = w.sequence_number;
  p.start_stamp = w.start_stamp;
  p.node_spacing = w.node_spacing;
  p.node_count = w.node_count;
  for (std::size_t k = 0; k < distributed::kMaxPlanNodes; ++k) {
    std::copy(w.nodes[k].p, w.nodes[k].p + 3, p.nodes[k].p.begin());
    std::copy(w.nodes[k].q, w.nodes[k].q + 4, p.nodes[k].q.begin());
  }
  return p;
}

WireMeasurement to_wire(const MeasurementMessage& m) {
  WireMeasurement w{};
  w.sender = m.sender;
  w.sequence_number = m.sequence;
  w.stamp = m.stamp;
  std::copy(m.z.begin(), m.z.end(), w.z);
  std::copy(m.R.begin(), m.R.end(), w.covariance);
  return w;
}

MeasurementMessage from_wire(const WireMeasurement& w) {
  MeasurementMessage m;
  m.sender = w.sender;
  m.sequence = w.sequence_number;
  m.stamp = w.stamp;
  std::copy(w.z, w.z + 3, m.z.begin());
  std::copy(w.covariance, w.covariance + 9, m.R.begin());
  return m;
}

// Reliable, volatile, keep-last `depth`, XCDR1 (as ROS 2 on Cyclone), own samples ignored.
dds_qos_t* endpoint_qos(int32_t depth) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(q, 1, &xcdr1);
  dds_qset_ignorelocal(q, DDS_IGNORELOCAL_PARTICIPANT);
  return q;
}

}  // namespace

const char* loopback_config() { return detail::kLoopbackConfig; }

struct DdsTransport::Impl {
  static constexpr std::size_t kBatch = 16;

  explicit Impl(const DdsSettings& s) : domain_id(s.domain_id), self(s.self), inbox(s.self, s.team_size) {}

  std::uint32_t domain_id;
  distributed::AgentId self;
  dds_entity_t participant = 0, plan_writer = 0, measurement_writer = 0, plan_reader = 0, measurement_reader = 0,
               waitset = 0;
  distributed::Inbox<> inbox;
  std::array<WirePlan, kBatch> plan_samples{};
  std::array<WireMeasurement, kBatch> measurement_samples{};
  std::array<dds_sample_info_t, kBatch> infos{};
  std::array<void*, kBatch> pointers{};

  // Takes every waiting sample of `reader` into the inbox, kBatch at a time.
  template <class Wire, std::size_t N>
  void take(dds_entity_t reader, std::array<Wire, N>& samples) {
    for (;;) {
      for (std::size_t i = 0; i < N; ++i) pointers[i] = &samples[i];
      const dds_return_t n = dds_take(reader, pointers.data(), infos.data(), N, static_cast<uint32_t>(N));
      if (n <= 0) return;
      for (dds_return_t i = 0; i < n; ++i)
        if (infos[static_cast<std::size_t>(i)].valid_data) inbox.receive(from_wire(samples[static_cast<std::size_t>(i)]));
      if (static_cast<std::size_t>(n) < N) return;
    }
  }
};

DdsTransport::DdsTransport(const DdsSettings& s) {
  if (s.team_size == 0 || s.team_size > distributed::kMaxAgents || s.self >= s.team_size)
    throw std::invalid_argument("cotrack::dds: need 0 < team_size <= kMaxAgents and self < team_size");
  if (s.domain_id > 230) throw std::invalid_argument("cotrack::dds: domain id must be 0..230");
  if (!valid_namespace(s.topic_namespace))
    throw std::invalid_argument("cotrack::dds: topic namespace must be letters, digits, '_' and inner '/'");
  acquire_domain(s.domain_id);
  impl_ = std::make_unique<Impl>(s);
  Impl& d = *impl_;
  try {
    d.participant = check(dds_create_participant(s.domain_id, nullptr, nullptr), "cannot create participant");
    const std::string prefix = "rt/" + s.topic_namespace + "/";
    const dds_entity_t plans =
        check(dds_create_topic(d.participant, &cotrack_msg_dds__Plan__desc, (prefix + "plans").c_str(), nullptr, nullptr),
              "cannot create the plans topic");
    const dds_entity_t measurements = check(dds_create_topic(d.participant, &cotrack_msg_dds__CameraMeasurement__desc,
                                                             (prefix + "camera_measurements").c_str(), nullptr, nullptr),
                                            "cannot create the camera_measurements topic");
    dds_qos_t* plan_qos = endpoint_qos(32);
    dds_qos_t* measurement_qos = endpoint_qos(256);
    d.plan_writer = dds_create_writer(d.participant, plans, plan_qos, nullptr);
    d.plan_reader = dds_create_reader(d.participant, plans, plan_qos, nullptr);
    d.measurement_writer = dds_create_writer(d.participant, measurements, measurement_qos, nullptr);
    d.measurement_reader = dds_create_reader(d.participant, measurements, measurement_qos, nullptr);
    dds_delete_qos(plan_qos);
    dds_delete_qos(measurement_qos);
    check(d.plan_writer, "cannot create the plan writer");
    check(d.plan_reader, "cannot create the plan reader");
    check(d.measurement_writer, "cannot create the measurement writer");
    check(d.measurement_reader, "cannot create the measurement reader");
    d.waitset = check(dds_create_waitset(d.participant), "cannot create a waitset");
    for (dds_entity_t reader : {d.plan_reader, d.measurement_reader}) {
      const dds_entity_t cond = check(dds_create_readcondition(reader, DDS_ANY_STATE), "cannot create a read condition");
      const dds_return_t rc = dds_waitset_attach(d.waitset, cond, reader);
      if (rc < 0) fail("cannot attach a read condition", rc);
    }
  } catch (...) {
    if (d.participant > 0) dds_delete(d.participant);
    release_domain(s.domain_id);
    throw;
  }
}

DdsTransport::~DdsTransport() {
  dds_delete(impl_->participant);
  release_domain(impl_->domain_id);
}

bool DdsTransport::publish_plan(const distributed::PlanMessage& plan) {
  if (plan.sender != impl_->self) return false;
  const WirePlan w = to_wire(plan);
  return dds_write(impl_->plan_writer, &w) == DDS_RETCODE_OK;
}

bool DdsTransport::publish_measurement(const distributed::MeasurementMessage& m) {
  if (m.sender != impl_->self) return false;
  const WireMeasurement w = to_wire(m);
  return dds_write(impl_->measurement_writer, &w) == DDS_RETCODE_OK;
}

std::size_t DdsTransport::drain_measurements(std::span<distributed::MeasurementMessage> out) {
  impl_->take(impl_->measurement_reader, impl_->measurement_samples);
  return impl_->inbox.drain_measurements(out);
}

const distributed::PlanMessage* DdsTransport::latest_plan(distributed::AgentId agent) {
  impl_->take(impl_->plan_reader, impl_->plan_samples);
  return impl_->inbox.latest_plan(agent);
}

const distributed::ReceiveCounters& DdsTransport::counters() const { return impl_->inbox.counters(); }

bool DdsTransport::wait_for_data(std::chrono::nanoseconds timeout) {
  return dds_waitset_wait(impl_->waitset, nullptr, 0, timeout.count()) > 0;
}

bool DdsTransport::wait_for_readers(std::uint32_t readers, std::chrono::nanoseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    dds_publication_matched_status_t a{}, b{};
    if (dds_get_publication_matched_status(impl_->plan_writer, &a) == DDS_RETCODE_OK &&
        dds_get_publication_matched_status(impl_->measurement_writer, &b) == DDS_RETCODE_OK &&
        a.current_count >= readers && b.current_count >= readers)
      return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace cotrack::dds
