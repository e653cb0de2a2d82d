#pragma once
// What an agent needs from the network, as a concept rather than an abstract
// class: the agent loop is a template anyway (like the team it flies), so the
// transport is chosen at compile time with no virtual call in the control
// period, and a type that forgets a member fails to compile where it is used
// rather than at run time. Implementations: InProcessEndpoint
// (in_process_transport.hpp, tests and simulations) and DdsTransport
// (cotrack/dds/dds_transport.hpp, the optional cotrack::dds target).
//
// Contract shared by both: publishing copies the message and allocates
// nothing in cotrack's code; every received message is validated by an Inbox
// (inbox.hpp) and counted; an agent never receives its own messages.

#include <concepts>
#include <cstddef>
#include <span>

#include "cotrack/distributed/inbox.hpp"
#include "cotrack/distributed/messages.hpp"

namespace cotrack::distributed {

/// An agent's endpoint on the team's network.
template <class T>
concept Transport = requires(T& t, const T& ct, const PlanMessage& plan, const MeasurementMessage& measurement,
                             std::span<MeasurementMessage> out, AgentId agent) {
  /// Sends the agent's plan to every other agent; false if the network refused it.
  { t.publish_plan(plan) } -> std::same_as<bool>;
  /// Sends one of the agent's measurements to every other agent; false if refused.
  { t.publish_measurement(measurement) } -> std::same_as<bool>;
  /// Moves the valid measurements received since the last call into `out`
  /// (at most out.size()); returns how many.
  { t.drain_measurements(out) } -> std::same_as<std::size_t>;
  /// The newest valid plan received from `agent`, or nullptr.
  { t.latest_plan(agent) } -> std::same_as<const PlanMessage*>;
  /// What was received and dropped, by reason.
  { ct.counters() } -> std::same_as<const ReceiveCounters&>;
};

}  // namespace cotrack::distributed
