#pragma once
// Several agents in one process, for tests and simulations: an
// InProcessNetwork holds one InProcessEndpoint (a Transport) per agent and the
// messages in flight between them. The network has its own clock, set by the
// caller (set_time, seconds); a message published at time t reaches each other
// agent at t + d, d drawn uniformly in [min_delay, max_delay] per receiver (so
// messages can overtake each other), unless it is lost (probability loss_rate
// per receiver) or its sender's link is cut. All randomness comes from one
// seeded generator: a run is repeatable.
//
// Storage is reserved at construction: publishing and receiving allocate
// nothing; a message that finds the in-flight store full is counted and lost.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <random>
#include <span>
#include <stdexcept>
#include <vector>

#include "cotrack/distributed/inbox.hpp"
#include "cotrack/distributed/messages.hpp"
#include "cotrack/distributed/transport.hpp"

namespace cotrack::distributed {

/// Delay and loss of every link of an InProcessNetwork.
struct LinkModel {
  double min_delay = 0.0;  ///< [s]
  double max_delay = 0.0;  ///< [s], ≥ min_delay
  double loss_rate = 0.0;  ///< probability that one receiver misses one message, [0, 1]
};

/// What the network did to the messages of one sender.
struct LinkCounters {
  std::uint64_t sent = 0;      ///< copies handed to the network (one per receiver)
  std::uint64_t lost = 0;      ///< of those, lost at random
  std::uint64_t cut = 0;       ///< of those, dropped because the sender's link was cut
  std::uint64_t overflow = 0;  ///< of those, dropped because the in-flight store was full
};

class InProcessNetwork;

/// Agent `id`'s endpoint on an InProcessNetwork; satisfies Transport.
class InProcessEndpoint {
 public:
  /// Sends `plan` to every other agent (delayed, maybe lost); true unless the
  /// plan's sender is not this agent.
  bool publish_plan(const PlanMessage& plan);
  /// Sends `m` to every other agent (delayed, maybe lost); true unless the
  /// measurement's sender is not this agent.
  bool publish_measurement(const MeasurementMessage& m);
  /// Delivers what is due at the network's time, then drains the inbox.
  std::size_t drain_measurements(std::span<MeasurementMessage> out);
  /// Delivers what is due at the network's time, then returns the newest plan of `agent`.
  const PlanMessage* latest_plan(AgentId agent);
  /// What this agent received, by outcome.
  const ReceiveCounters& counters() const { return inbox_.counters(); }
  /// This agent's id.
  AgentId id() const { return id_; }

 private:
  friend class InProcessNetwork;
  InProcessEndpoint(InProcessNetwork& net, AgentId id, std::uint32_t team_size)
      : net_(&net), id_(id), inbox_(id, team_size) {}
  InProcessNetwork* net_;
  AgentId id_;
  Inbox<> inbox_;
};

static_assert(Transport<InProcessEndpoint>);

/// The links between team_size agents in one process.
class InProcessNetwork {
 public:
  /// team_size ≤ kMaxAgents agents; `in_flight_capacity` messages of each kind
  /// may be in flight at once. Throws std::invalid_argument on a bad size or link model.
  InProcessNetwork(std::uint32_t team_size, LinkModel link, std::uint64_t seed,
                   std::size_t in_flight_capacity = 4096)
      : link_(link), rng_(seed), team_size_(team_size), cut_(team_size, false), links_(team_size) {
    if (team_size == 0 || team_size > kMaxAgents)
      throw std::invalid_argument("cotrack::InProcessNetwork: team size must be 1..kMaxAgents");
    if (!(link.min_delay >= 0.0) || !(link.max_delay >= link.min_delay) || !(link.loss_rate >= 0.0) ||
        !(link.loss_rate <= 1.0))
      throw std::invalid_argument("cotrack::InProcessNetwork: need 0 <= min_delay <= max_delay, 0 <= loss_rate <= 1");
    plans_.reserve(in_flight_capacity);
    measurements_.reserve(in_flight_capacity);
    endpoints_.reserve(team_size);
    for (AgentId a = 0; a < team_size; ++a)
      endpoints_.push_back(std::unique_ptr<InProcessEndpoint>(new InProcessEndpoint(*this, a, team_size)));
  }
  InProcessNetwork(const InProcessNetwork&) = delete;
  InProcessNetwork& operator=(const InProcessNetwork&) = delete;

  /// Agent a's endpoint (a < team size).
  InProcessEndpoint& endpoint(AgentId a) { return *endpoints_.at(a); }
  /// Sets the network's clock [s]; messages due by then become receivable.
  void set_time(double t) { now_ = t; }
  /// The network's clock [s].
  double time() const { return now_; }
  /// Cuts (true) or restores (false) every link from `sender`: while cut, its
  /// messages reach no one (those already in flight still arrive).
  void cut_link(AgentId sender, bool cut) { cut_.at(sender) = cut; }
  /// Changes delay and loss from now on.
  void set_link_model(LinkModel link) { link_ = link; }
  /// What the network did to `sender`'s messages.
  const LinkCounters& link_counters(AgentId sender) const { return links_.at(sender); }
  /// Hands `p` to `receiver` now, bypassing delay, loss and the sender check:
  /// how tests deliver a forged or malformed message.
  DropReason deliver_now(AgentId receiver, const PlanMessage& p) { return endpoint(receiver).inbox_.receive(p); }
  /// As deliver_now for a measurement.
  DropReason deliver_now(AgentId receiver, const MeasurementMessage& m) {
    return endpoint(receiver).inbox_.receive(m);
  }

 private:
  friend class InProcessEndpoint;
  template <class M>
  struct InFlight {
    double due;
    AgentId receiver;
    M message;
  };

  template <class M>
  void send(std::vector<InFlight<M>>& store, const M& m) {
    LinkCounters& c = links_[m.sender];
    for (AgentId r = 0; r < team_size_; ++r) {
      if (r == m.sender) continue;
      ++c.sent;
      // Draw both numbers for every copy, so that a cut changes nothing else in the run.
      const double u_loss = unit_(rng_), u_delay = unit_(rng_);
      if (cut_[m.sender]) {
        ++c.cut;
      } else if (u_loss < link_.loss_rate) {
        ++c.lost;
      } else if (store.size() == store.capacity()) {
        ++c.overflow;
      } else {
        store.push_back({now_ + link_.min_delay + u_delay * (link_.max_delay - link_.min_delay), r, m});
      }
    }
  }

  // Moves what is due for `receiver` into its inbox, keeping the others in order.
  template <class M>
  void deliver(std::vector<InFlight<M>>& store, AgentId receiver) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < store.size(); ++i) {
      if (store[i].receiver == receiver && store[i].due <= now_)
        endpoints_[receiver]->inbox_.receive(store[i].message);
      else
        store[kept++] = store[i];
    }
    store.erase(store.begin() + static_cast<std::ptrdiff_t>(kept), store.end());
  }

  LinkModel link_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> unit_{0.0, 1.0};
  std::uint32_t team_size_;
  double now_ = 0.0;
  std::vector<bool> cut_;
  std::vector<LinkCounters> links_;
  std::vector<InFlight<PlanMessage>> plans_;
  std::vector<InFlight<MeasurementMessage>> measurements_;
  std::vector<std::unique_ptr<InProcessEndpoint>> endpoints_;
};

inline bool InProcessEndpoint::publish_plan(const PlanMessage& plan) {
  if (plan.sender != id_) return false;
  net_->send(net_->plans_, plan);
  return true;
}

inline bool InProcessEndpoint::publish_measurement(const MeasurementMessage& m) {
  if (m.sender != id_) return false;
  net_->send(net_->measurements_, m);
  return true;
}

inline std::size_t InProcessEndpoint::drain_measurements(std::span<MeasurementMessage> out) {
  net_->deliver(net_->measurements_, id_);
  return inbox_.drain_measurements(out);
}

inline const PlanMessage* InProcessEndpoint::latest_plan(AgentId agent) {
  net_->deliver(net_->plans_, id_);
  return inbox_.latest_plan(agent);
}

}  // namespace cotrack::distributed
