#pragma once
// Simulated camera of one agent: a target position measurement
//   z ~ N(target, R),  R = camera.covariance(p, q, target)
// drawn at the agent's current pose, only while the target is inside the
// field-of-view cone (Camera::in_view, a hard check, unlike the NMPC's smooth
// visibility), with an optional dropout probability and a fixed latency.
//
// R is the covariance of ONE measurement (model/camera.hpp: 2.805e-3 m² trace at
// 1 m, thesis table 6.2). A camera sampling at f Hz gives the filter the
// information rate f R⁻¹; the NMPC's embedded Kalman-Bucy filter integrates an
// information rate, which is why ClosedLoop (sim/closed_loop.hpp) hands the NMPC
// cameras with R / f (information_rate_camera below).
//
// Latency: a measurement taken at t is delivered at t + latency and then fused
// as if current (the filter has no out-of-sequence update); this is how a slow
// vision pipeline feeding a plain Kalman filter behaves.

#include <cmath>
#include <cstdint>
#include <deque>
#include <stdexcept>
#include <string>

#include "cotrack/math/types.hpp"
#include "cotrack/model/camera.hpp"
#include "cotrack/sim/random.hpp"

namespace cotrack::sim {

/// Imperfections of a simulated camera, validated by CameraSimulator's constructor.
struct CameraImperfections {
  double dropout_probability = 0.0;  ///< chance that a measurement of a visible target is lost, in [0, 1)
  double latency = 0.0;              ///< delay between taking and delivering a measurement [s], ≥ 0
};

/// One simulated measurement of the target by agent `agent`.
struct SimulatedMeasurement {
  int agent = 0;
  double taken = 0.0;      ///< time of the image [s]
  double delivered = 0.0;  ///< time it reaches the filter [s]
  Vec3<double> z = Vec3<double>::Zero();                 ///< measured target position (world) [m]
  Mat3<double> R = Mat3<double>::Identity();             ///< its covariance [m²]
};

/// A camera that reports what `camera` would see from an agent's pose.
class CameraSimulator {
 public:
  /// Throws std::invalid_argument for an invalid camera or imperfections.
  CameraSimulator(const Camera& camera, int agent, const CameraImperfections& imperfections, std::uint64_t seed)
      : camera_(camera), agent_(agent), imperfections_(imperfections), random_(seed) {
    if (camera.validate() != CameraStatus::ok)
      throw std::invalid_argument(std::string("cotrack::sim::CameraSimulator: ") + to_string(camera.validate()));
    if (!(imperfections.dropout_probability >= 0 && imperfections.dropout_probability < 1))
      throw std::invalid_argument("cotrack::sim::CameraSimulator: dropout_probability must be in [0, 1)");
    if (!(imperfections.latency >= 0) || !std::isfinite(imperfections.latency))
      throw std::invalid_argument("cotrack::sim::CameraSimulator: latency must be finite and >= 0");
  }

  /// Takes an image at time t from a body at (p, q) (world frame, body to world)
  /// of the target at `target`: queues a measurement if the target is in view
  /// and it is not dropped. Returns whether the target was in view.
  bool observe(double t, const Vec3<double>& p, const Vec4<double>& q, const Vec3<double>& target) {
    in_view_ = camera_.in_view(p, q, target);
    if (!in_view_) return false;
    // Draw the dropout even at probability 0 so the noise stream does not depend on it.
    const bool dropped = random_.uniform() < imperfections_.dropout_probability;
    SimulatedMeasurement m;
    m.agent = agent_;
    m.taken = t;
    m.delivered = t + imperfections_.latency;
    m.R = camera_.covariance(p, q, target);
    m.z = target + random_.normal3(m.R);
    if (!dropped) queue_.push_back(m);
    return true;
  }

  /// Calls sink(m) for every queued measurement delivered by time t (oldest
  /// first) and removes it; returns how many.
  template <class F>
  int deliver(double t, F&& sink) {
    int n = 0;
    while (!queue_.empty() && queue_.front().delivered <= t + 1e-12) {
      sink(queue_.front());
      queue_.pop_front();
      ++n;
    }
    return n;
  }

  /// Whether the target was inside the field of view at the last observe().
  bool in_view() const { return in_view_; }
  /// The simulated camera.
  const Camera& camera() const { return camera_; }

 private:
  Camera camera_;
  int agent_;
  CameraImperfections imperfections_;
  RandomSource random_;
  std::deque<SimulatedMeasurement> queue_;
  bool in_view_ = false;
};

/// `camera` with both variances divided by the sampling rate f [Hz], so that its
/// R⁻¹ is the information RATE f R⁻¹ [1/(m² s)] of the real camera: what the
/// NMPC's embedded Kalman-Bucy filter needs to predict the covariance that the
/// intermittent filter, fusing f measurements per second, will reach.
inline Camera information_rate_camera(const Camera& camera, double rate_hz) {
  Camera c = camera;
  c.f_xy /= rate_hz;
  c.f_z /= rate_hz;
  return c;
}

}  // namespace cotrack::sim
