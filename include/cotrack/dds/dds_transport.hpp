#pragma once
// The distributed team's Transport (distributed/transport.hpp) over Eclipse
// Cyclone DDS: needs the optional CMake target cotrack::dds.
//
// One DdsTransport is one agent's DDS participant with a writer and a reader
// on each of two topics, named as ROS 2 names its topics and types on DDS:
//   rt/<namespace>/plans                cotrack::msg::dds_::Plan_
//   rt/<namespace>/camera_measurements  cotrack::msg::dds_::CameraMeasurement_
// Both reliable, volatile, keep-last (plans 32, measurements 256), XCDR1.
// The participant ignores its own samples; everything received passes an
// Inbox (validation, counters) before it is drained or held.
//
// Network safety: the participant's domain is created with the loopback-only
// configuration compiled into the library (dds/cyclonedds-loopback.xml:
// interface 127.0.0.1, multicast off, 127.0.0.1 its only peer), whatever
// CYCLONEDDS_URI says; the caller chooses only the domain id.
//
// Cyclone allocates inside dds_write and dds_take (its serialised samples);
// cotrack's own code around them copies fixed-size structs and allocates
// nothing after construction.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "cotrack/distributed/inbox.hpp"
#include "cotrack/distributed/messages.hpp"
#include "cotrack/distributed/transport.hpp"

namespace cotrack::dds {

/// Who an agent is on DDS.
struct DdsSettings {
  std::uint32_t domain_id = 0;         ///< DDS domain id (0..230), chosen by the caller
  std::string topic_namespace = "cotrack";  ///< topics rt/<topic_namespace>/...
  distributed::AgentId self = 0;       ///< this agent's id
  std::uint32_t team_size = 1;         ///< agents in the team, ≤ distributed::kMaxAgents
};

/// One agent's DDS endpoint; satisfies distributed::Transport.
class DdsTransport {
 public:
  /// Creates the participant, topics, readers and writers; throws
  /// std::runtime_error with Cyclone's message if DDS refuses.
  explicit DdsTransport(const DdsSettings& settings);
  ~DdsTransport();
  DdsTransport(const DdsTransport&) = delete;
  DdsTransport& operator=(const DdsTransport&) = delete;

  /// Writes the plan (its sender must be this agent); false on a DDS error.
  bool publish_plan(const distributed::PlanMessage& plan);
  /// Writes the measurement (its sender must be this agent); false on a DDS error.
  bool publish_measurement(const distributed::MeasurementMessage& m);
  /// Takes what DDS received into the inbox, then drains it into `out`.
  std::size_t drain_measurements(std::span<distributed::MeasurementMessage> out);
  /// Takes what DDS received into the inbox, then returns `agent`'s newest plan.
  const distributed::PlanMessage* latest_plan(distributed::AgentId agent);
  /// What was received, by outcome.
  const distributed::ReceiveCounters& counters() const;

  /// Blocks until a sample is waiting on either topic or `timeout` passes;
  /// true if one is waiting.
  bool wait_for_data(std::chrono::nanoseconds timeout);
  /// Blocks until both writers have matched `readers` remote readers or
  /// `timeout` passes (discovery); true if they have.
  bool wait_for_readers(std::uint32_t readers, std::chrono::nanoseconds timeout);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

static_assert(distributed::Transport<DdsTransport>);

/// The loopback-only Cyclone DDS configuration every DdsTransport uses.
const char* loopback_config();

}  // namespace cotrack::dds
