#pragma once
// Validation of a received message before anything uses it. A message that
// fails is dropped and counted by reason; it never reaches a filter or a plan
// table. The checks here need nothing but the message and the team size; what
// is out of date depends on the receiver's state (the last plan held, the
// sequence numbers seen, the filter's window) and is decided there, with the
// same counters.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "cotrack/distributed/messages.hpp"
#include "cotrack/estimate/intermittent_kf.hpp"

namespace cotrack::distributed {

/// Why a received message was dropped (kAccepted: it was not).
enum class DropReason : std::uint8_t {
  kAccepted,
  kNotFinite,         ///< a NaN or infinite number (z, R, stamp, pose, spacing)
  kBadCovariance,     ///< R not symmetric positive definite
  kWrongSize,         ///< plan node_count 0 or above kMaxPlanNodes; spacing ≤ 0; quaternion not unit
  kUnknownSender,     ///< sender id not in the team
  kOutOfDate,         ///< older than what is held (plan), than the window (measurement) or the duplicate record
  kDuplicate,         ///< a (sender, sequence) already received
  kQueueFull,         ///< the receiver's fixed-size queue was full
};

inline constexpr std::size_t kDropReasonCount = 8;

/// Human-readable name of a DropReason.
constexpr const char* to_string(DropReason r) {
  switch (r) {
    case DropReason::kAccepted: return "accepted";
    case DropReason::kNotFinite: return "not finite";
    case DropReason::kBadCovariance: return "covariance not symmetric positive definite";
    case DropReason::kWrongSize: return "wrong size";
    case DropReason::kUnknownSender: return "unknown sender";
    case DropReason::kOutOfDate: return "out of date";
    case DropReason::kDuplicate: return "duplicate";
    case DropReason::kQueueFull: return "queue full";
  }
  return "unknown";
}

/// Counts of received messages by outcome (kAccepted included).
struct DropCounters {
  std::array<std::uint64_t, kDropReasonCount> count{};

  /// Adds one message with outcome r; returns r.
  DropReason record(DropReason r) {
    ++count[static_cast<std::size_t>(r)];
    return r;
  }
  /// Messages with outcome r.
  std::uint64_t operator[](DropReason r) const { return count[static_cast<std::size_t>(r)]; }
  /// Messages dropped for any reason.
  std::uint64_t dropped() const {
    std::uint64_t n = 0;
    for (std::size_t i = 1; i < kDropReasonCount; ++i) n += count[i];
    return n;
  }
};

/// The checks of a measurement that need only the message and the team size.
inline DropReason check_measurement(const MeasurementMessage& m, std::uint32_t team_size) {
  if (m.sender >= team_size) return DropReason::kUnknownSender;
  if (!std::isfinite(m.stamp) || !m.position().allFinite() || !m.covariance().allFinite())
    return DropReason::kNotFinite;
  if (!cotrack::detail::is_spd<3>(m.covariance())) return DropReason::kBadCovariance;
  return DropReason::kAccepted;
}

/// The checks of a plan that need only the message and the team size.
inline DropReason check_plan(const PlanMessage& p, std::uint32_t team_size) {
  if (p.sender >= team_size) return DropReason::kUnknownSender;
  if (p.node_count == 0 || p.node_count > kMaxPlanNodes) return DropReason::kWrongSize;
  if (!std::isfinite(p.start_stamp) || !std::isfinite(p.node_spacing)) return DropReason::kNotFinite;
  if (!(p.node_spacing > 0.0)) return DropReason::kWrongSize;
  for (std::uint32_t k = 0; k < p.node_count; ++k) {
    const PlanNode& n = p.nodes[k];
    double q2 = 0.0;
    for (double v : n.p)
      if (!std::isfinite(v)) return DropReason::kNotFinite;
    for (double v : n.q) {
      if (!std::isfinite(v)) return DropReason::kNotFinite;
      q2 += v * v;
    }
    // A unit quaternion to single-precision rounding: anything else is not an attitude.
    if (std::abs(q2 - 1.0) > 1e-6) return DropReason::kWrongSize;
  }
  return DropReason::kAccepted;
}

}  // namespace cotrack::distributed
