#pragma once
// One agent's filter of the target in a distributed team: it fuses its own and
// every received measurement in the order they were taken, although received
// ones arrive late and out of order.
//
// Method: a short buffer and a re-run. The filter keeps an anchor, the
// intermittent Kalman filter's estimate (estimate/intermittent_kf.hpp) at the
// start of a window of `window` seconds behind the present, and the
// measurements taken inside the window, sorted by (stamp, sender, sequence).
// The estimate at the present is the anchor re-run through the buffer:
// predict to each stamp, update, predict to now. As time advances, the
// measurements that leave the window are folded into the anchor for good; a
// measurement older than the anchor is dropped and counted (kOutOfDate).
//
// Why this and not an information-form filter: the target model's prediction
// (A, Q) does not commute with the updates, so a late measurement cannot be
// added to an information sum without re-predicting from its stamp anyway;
// the re-run is exact (it is the time-ordered filter), reuses the tested
// filter as it is, and its cost (one predict and update per buffered
// measurement, a few µs for a 6-state model) is small at the rates a camera
// team produces. Because the order of the re-run depends only on the
// measurements, two filters that hold the same measurements agree to the bit,
// whatever order and delay they arrived in.
//
// Fixed-size storage: no call allocates; only the constructor throws.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "cotrack/distributed/message_validation.hpp"
#include "cotrack/distributed/messages.hpp"
#include "cotrack/estimate/intermittent_kf.hpp"
#include "cotrack/model/concepts.hpp"

namespace cotrack::distributed {

/// Time-ordered fusion of late and out-of-order measurements of the target
/// over a sliding window; holds at most Capacity measurements.
template <TargetMotionModel T, std::size_t Capacity = 256>
class WindowedFusion {
 public:
  using Filter = IntermittentKF<T>;
  using State = typename Filter::State;
  using Covariance = typename Filter::Covariance;

  /// Starts from (x0, P0) at time t0 [s]; window > 0 [s] is how late a
  /// measurement may arrive and still be used. Throws std::invalid_argument
  /// if x0, P0, t0 or window is invalid.
  WindowedFusion(T model, const State& x0, const Covariance& P0, double t0, double window)
      : anchor_(std::move(model), x0, P0), present_(anchor_), anchor_time_(t0), now_(t0), window_(window) {
    if (!std::isfinite(t0) || !std::isfinite(window) || !(window > 0.0))
      throw std::invalid_argument("cotrack::WindowedFusion: t0 must be finite and window > 0");
  }

  /// Buffers a measurement taken at m.stamp. Dropped (and counted) if not
  /// finite, R not positive definite, or its stamp outside
  /// [window start, now + window]; the estimate changes at the next advance_to.
  DropReason add(const MeasurementMessage& m) {
    if (!std::isfinite(m.stamp) || !m.position().allFinite()) return counters_.record(DropReason::kNotFinite);
    if (!cotrack::detail::is_spd<3>(m.covariance())) return counters_.record(DropReason::kBadCovariance);
    if (m.stamp < anchor_time_ || m.stamp > now_ + window_) return counters_.record(DropReason::kOutOfDate);
    if (size_ == Capacity) {
      // Full: the oldest measurement leaves the window early, folded into the anchor.
      if (before(m, buffer_[0])) return counters_.record(DropReason::kQueueFull);
      fold_oldest();
    }
    std::size_t i = size_;
    for (; i > 0 && before(m, buffer_[i - 1]); --i) buffer_[i] = buffer_[i - 1];
    buffer_[i] = m;
    ++size_;
    return counters_.record(DropReason::kAccepted);
  }

  /// Moves the present to t ≥ now [s]: folds what left the window into the
  /// anchor and re-runs the buffer. kInvalidTimeStep (nothing changed) if t is
  /// not finite or before now; otherwise the first failing filter status (a
  /// measurement the filter rejects is skipped).
  KfStatus advance_to(double t) {
    if (!std::isfinite(t) || t < now_) return KfStatus::kInvalidTimeStep;
    now_ = t;
    const double start = t - window_;
    KfStatus first = KfStatus::kOk;
    while (size_ > 0 && buffer_[0].stamp < start) keep_first(first, fold_oldest());
    if (start > anchor_time_) {
      keep_first(first, anchor_.predict(start - anchor_time_));
      anchor_time_ = start;
    }
    present_ = anchor_;
    double at = anchor_time_;
    for (std::size_t i = 0; i < size_ && buffer_[i].stamp <= now_; ++i) {
      keep_first(first, present_.predict(buffer_[i].stamp - at));
      keep_first(first, present_.update(buffer_[i].position(), buffer_[i].covariance()));
      at = buffer_[i].stamp;
    }
    keep_first(first, present_.predict(now_ - at));
    return first;
  }

  /// The estimate at the present, as an IntermittentKF (mean, covariance,
  /// position, extrapolate for the NMPC's horizon).
  const Filter& estimate() const { return present_; }
  /// The present [s] (the last advance_to).
  double time() const { return now_; }
  /// The window's start [s]: measurements older than this are dropped.
  double window_start() const { return anchor_time_; }
  /// Measurements in the window.
  std::size_t buffered() const { return size_; }
  /// Outcome of every add, by reason.
  const DropCounters& counters() const { return counters_; }

 private:
  static bool before(const MeasurementMessage& a, const MeasurementMessage& b) {
    return std::tie(a.stamp, a.sender, a.sequence) < std::tie(b.stamp, b.sender, b.sequence);
  }
  static void keep_first(KfStatus& first, KfStatus s) {
    if (first == KfStatus::kOk) first = s;
  }

  // The anchor moves to the oldest measurement's stamp and takes it in.
  KfStatus fold_oldest() {
    const MeasurementMessage& m = buffer_[0];
    KfStatus s = anchor_.predict(m.stamp - anchor_time_);
    anchor_time_ = m.stamp;
    const KfStatus u = anchor_.update(m.position(), m.covariance());
    if (s == KfStatus::kOk) s = u;
    for (std::size_t i = 1; i < size_; ++i) buffer_[i - 1] = buffer_[i];
    --size_;
    return s;
  }

  Filter anchor_;   // estimate at anchor_time_, every measurement before it fused
  Filter present_;  // estimate at now_
  double anchor_time_, now_, window_;
  std::array<MeasurementMessage, Capacity> buffer_{};
  std::size_t size_ = 0;
  DropCounters counters_{};
};

}  // namespace cotrack::distributed
