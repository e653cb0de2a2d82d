#pragma once
// The receiving side of a transport, shared by the in-process and the DDS
// transports: every message that arrives passes the checks of
// message_validation.hpp, then
//   - a plan replaces the sender's held plan only if it is newer (start stamp,
//     then sequence); an older or equal one is out of date;
//   - a measurement is checked against the sender's recent sequence numbers
//     (a duplicate is dropped; one more than 64 behind the newest is out of
//     date) and queued for drain_measurements.
// Fixed-size storage: receiving and draining allocate nothing.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "cotrack/distributed/message_validation.hpp"
#include "cotrack/distributed/messages.hpp"

namespace cotrack::distributed {

/// Largest team a transport serves.
inline constexpr std::uint32_t kMaxAgents = 32;

/// What a receiver counted, by message kind.
struct ReceiveCounters {
  DropCounters plans;
  DropCounters measurements;
};

/// Agent `self`'s received plans and pending measurements.
template <std::size_t QueueCapacity = 512>
class Inbox {
 public:
  /// The inbox of agent `self` in a team of team_size (≤ kMaxAgents) agents;
  /// a message from `self` or from an id ≥ team_size has an unknown sender.
  Inbox(AgentId self, std::uint32_t team_size) : self_(self), team_size_(team_size < kMaxAgents ? team_size : kMaxAgents) {}

  /// Validates a plan and keeps it if newer than the one held from its sender.
  DropReason receive(const PlanMessage& p) {
    DropReason r = sender_known(p.sender) ? check_plan(p, team_size_) : DropReason::kUnknownSender;
    if (r == DropReason::kAccepted) {
      const Held& held = plans_[p.sender];
      if (held.valid && (p.start_stamp < held.plan.start_stamp ||
                         (p.start_stamp == held.plan.start_stamp && p.sequence <= held.plan.sequence)))
        r = DropReason::kOutOfDate;
    }
    if (r == DropReason::kAccepted) plans_[p.sender] = Held{true, p};
    return counters_.plans.record(r);
  }

  /// Validates a measurement and queues it if it is new.
  DropReason receive(const MeasurementMessage& m) {
    DropReason r = sender_known(m.sender) ? check_measurement(m, team_size_) : DropReason::kUnknownSender;
    if (r == DropReason::kAccepted && size_ == QueueCapacity) r = DropReason::kQueueFull;
    if (r == DropReason::kAccepted) r = seen_[m.sender].mark(m.sequence);
    if (r == DropReason::kAccepted) {
      queue_[(head_ + size_) % QueueCapacity] = m;
      ++size_;
    }
    return counters_.measurements.record(r);
  }

  /// Moves up to out.size() queued measurements, oldest received first, into
  /// `out`; returns how many.
  std::size_t drain_measurements(std::span<MeasurementMessage> out) {
    std::size_t n = 0;
    for (; n < out.size() && size_ > 0; ++n) {
      out[n] = queue_[head_];
      head_ = (head_ + 1) % QueueCapacity;
      --size_;
    }
    return n;
  }

  /// The newest valid plan received from `sender`, or nullptr if none.
  const PlanMessage* latest_plan(AgentId sender) const {
    return sender < team_size_ && plans_[sender].valid ? &plans_[sender].plan : nullptr;
  }

  /// Counts of everything received, by outcome.
  const ReceiveCounters& counters() const { return counters_; }
  /// Measurements queued and not yet drained.
  std::size_t pending() const { return size_; }

 private:
  struct Held {
    bool valid = false;
    PlanMessage plan;
  };
  // The newest sequence number of one sender and which of the 64 before it arrived.
  struct SequenceRecord {
    bool any = false;
    std::uint32_t newest = 0;
    std::uint64_t seen = 0;  // bit d: newest - d received
    DropReason mark(std::uint32_t s) {
      if (!any) {
        any = true;
        newest = s;
        seen = 1;
        return DropReason::kAccepted;
      }
      if (s > newest) {
        const std::uint32_t shift = s - newest;
        seen = shift >= 64 ? 1 : (seen << shift) | 1;
        newest = s;
        return DropReason::kAccepted;
      }
      const std::uint32_t d = newest - s;
      if (d >= 64) return DropReason::kOutOfDate;
      const std::uint64_t bit = std::uint64_t{1} << d;
      if (seen & bit) return DropReason::kDuplicate;
      seen |= bit;
      return DropReason::kAccepted;
    }
  };

  bool sender_known(AgentId a) const { return a < team_size_ && a != self_; }

  AgentId self_;
  std::uint32_t team_size_;
  std::array<Held, kMaxAgents> plans_{};
  std::array<SequenceRecord, kMaxAgents> seen_{};
  std::array<MeasurementMessage, QueueCapacity> queue_{};
  std::size_t head_ = 0, size_ = 0;
  ReceiveCounters counters_{};
};

}  // namespace cotrack::distributed
