// Specification of distributed/windowed_fusion.hpp:
// - exactness: measurements from three agents, received shuffled and late
//   (delays up to 0.2 s, window 0.3 s), give the estimate of an intermittent
//   Kalman filter that processed them in time order (1e-12 relative);
// - agreement: two filters that receive the same measurements in different
//   orders and with different delays within the window agree to 1e-12;
// - a late measurement within the window changes the estimate; one older than
//   the window, one stamped beyond the window into the future, NaN or a bad R
//   is dropped, counted under its reason, and leaves the estimate as it was;
// - a full buffer folds its oldest measurement early and stays exact;
// - consistency: three agents at 20 Hz exchanging measurements over the
//   in-process transport with 20 % loss and 0–100 ms delay; over 100 seeded
//   runs against a simulated target, every agent's average NEES lies in its
//   95 % chi-square interval, and the agents' filters differ (loss);
// - add and advance_to allocate nothing.
#include <cotrack/distributed/in_process_transport.hpp>
#include <cotrack/distributed/windowed_fusion.hpp>
#include <cotrack/model/target.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "check.hpp"

using namespace cotrack;
using namespace cotrack::distributed;

namespace {

using Model = ConstantVelocity;
using Fusion = WindowedFusion<Model>;
using State = Fusion::State;
using Cov = Fusion::Covariance;

const Model kModel{.noise_scale = 0.2};
const Cov kP0 = 0.5 * Cov::Identity();

// x ~ N(0, C) through the Cholesky factor of C (C positive definite).
template <int N>
Vec<double, N> gaussian(std::mt19937_64& rng, const Mat<double, N, N>& C) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec<double, N> w;
  for (int i = 0; i < N; ++i) w(i) = n(rng);
  return Eigen::LLT<Mat<double, N, N>>(C).matrixL() * w;
}

// A camera's covariance: 2 mm² across its ray, 0.1 m² along it.
Mat3<double> camera_covariance(const Vec3<double>& camera, const Vec3<double>& target) {
  const Vec3<double> r = (target - camera).normalized();
  return 0.002 * Mat3<double>::Identity() + 0.098 * r * r.transpose();
}

const std::array<Vec3<double>, 3> kCameras = {Vec3<double>(2.0, 0.0, 1.5), Vec3<double>(-1.0, 1.7, 1.5),
                                              Vec3<double>(-1.0, -1.7, 1.5)};

// Agent i measures at 0.05 k + 0.01 i: the team's measurements interleave.
double stamp_of(int k, int agent) { return 0.05 * k + 0.01 * agent; }

// Measurements of a simulated target: periods × 3 agents, in time order.
std::vector<MeasurementMessage> simulate(int periods, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  State truth = gaussian<6>(rng, kP0);
  double t = 0.0;
  std::vector<MeasurementMessage> ms;
  for (int k = 0; k < periods; ++k)
    for (int a = 0; a < 3; ++a) {
      const double s = stamp_of(k, a);
      truth = (kModel.A(s - t) * truth + gaussian<6>(rng, kModel.Q(s - t))).eval();
      t = s;
      const Vec3<double> p = truth.head<3>();
      const Mat3<double> R = camera_covariance(kCameras[static_cast<std::size_t>(a)], p);
      MeasurementMessage m;
      m.sender = static_cast<AgentId>(a);
      m.sequence = static_cast<std::uint32_t>(k);
      m.stamp = s;
      m.set(p + gaussian<3>(rng, R), R);
      ms.push_back(m);
    }
  return ms;
}

// The reference: one intermittent KF through all measurements in time order, then to t_end.
IntermittentKF<Model> time_ordered(const std::vector<MeasurementMessage>& ms, double t_end) {
  IntermittentKF<Model> kf(kModel, State::Zero(), kP0);
  double t = 0.0;
  for (const MeasurementMessage& m : ms) {
    CHECK(kf.predict(m.stamp - t) == KfStatus::kOk);
    CHECK(kf.update(m.position(), m.covariance()) == KfStatus::kOk);
    t = m.stamp;
  }
  CHECK(kf.predict(t_end - t) == KfStatus::kOk);
  return kf;
}

// Feeds `ms` to a fusion filter, each arriving `delay` in [0, max_delay] after
// its stamp (shuffled by the delays), advancing the present every 20 ms to t_end.
Fusion receive_late(const std::vector<MeasurementMessage>& ms, double max_delay, double window, double t_end,
                    std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> delay(0.0, max_delay);
  std::vector<std::pair<double, MeasurementMessage>> arrivals;
  for (const MeasurementMessage& m : ms) arrivals.push_back({m.stamp + delay(rng), m});
  std::sort(arrivals.begin(), arrivals.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  Fusion f(kModel, State::Zero(), kP0, 0.0, window);
  std::size_t next = 0;
  for (double t = 0.02; t <= t_end + 1e-9; t += 0.02) {
    for (; next < arrivals.size() && arrivals[next].first <= t; ++next)
      CHECK(f.add(arrivals[next].second) == DropReason::kAccepted);
    CHECK(f.advance_to(t) == KfStatus::kOk);
  }
  CHECK(next == arrivals.size());
  return f;
}

double relative_difference(const IntermittentKF<Model>& a, const IntermittentKF<Model>& b) {
  return std::max((a.mean() - b.mean()).norm() / (1.0 + b.mean().norm()),
                  (a.covariance() - b.covariance()).norm() / b.covariance().norm());
}

void test_exact_and_order_independent() {
  const std::vector<MeasurementMessage> ms = simulate(40, 11);  // 2 s
  const double t_end = 2.4;
  const IntermittentKF<Model> reference = time_ordered(ms, t_end);
  const Fusion a = receive_late(ms, 0.2, 0.3, t_end, 1);
  const Fusion b = receive_late(ms, 0.2, 0.3, t_end, 2);
  const Fusion c = receive_late(ms, 0.0, 0.3, t_end, 3);  // in order, on time
  std::printf("  vs time-ordered KF: %.2e %.2e %.2e; a vs b %.2e\n", relative_difference(a.estimate(), reference),
              relative_difference(b.estimate(), reference), relative_difference(c.estimate(), reference),
              relative_difference(a.estimate(), b.estimate()));
  CHECK(relative_difference(a.estimate(), reference) < 1e-12);
  CHECK(relative_difference(c.estimate(), reference) < 1e-12);
  CHECK(relative_difference(a.estimate(), b.estimate()) < 1e-12);
  CHECK(a.counters()[DropReason::kAccepted] == ms.size() && a.counters().dropped() == 0);

  // A window shorter than the delays: late measurements are dropped as out of date, so the estimate differs.
  Fusion short_window(kModel, State::Zero(), kP0, 0.0, 0.05);
  std::size_t dropped = 0;
  for (int k = 0; k < 40; ++k) {
    const double t = stamp_of(k, 2) + 0.1;  // every measurement of period k arrives 0.1-0.12 s late
    for (int i = 0; i < 3; ++i)
      dropped += short_window.add(ms[static_cast<std::size_t>(3 * k + i)]) == DropReason::kOutOfDate;
    CHECK(short_window.advance_to(t) == KfStatus::kOk);
  }
  CHECK(dropped > 0 && short_window.counters()[DropReason::kOutOfDate] == dropped);
}

void test_late_and_rejected() {
  Fusion f(kModel, State::Zero(), kP0, 0.0, 0.3);
  MeasurementMessage on_time;
  on_time.sender = 0;
  on_time.stamp = 0.5;
  on_time.set(Vec3<double>(1.0, 0.0, 0.0), 0.01 * Mat3<double>::Identity());
  CHECK(f.advance_to(0.5) == KfStatus::kOk);
  CHECK(f.add(on_time) == DropReason::kAccepted);
  CHECK(f.advance_to(0.6) == KfStatus::kOk);
  const Fusion before = f;

  MeasurementMessage late = on_time;  // taken at 0.4, before the one fused already, arrives at 0.6
  late.sender = 1;
  late.stamp = 0.4;
  late.set(Vec3<double>(0.0, 1.0, 0.0), 0.01 * Mat3<double>::Identity());
  CHECK(f.add(late) == DropReason::kAccepted);
  CHECK(f.advance_to(0.6) == KfStatus::kOk);
  CHECK((f.estimate().mean() - before.estimate().mean()).norm() > 0.1);  // it was used
  // ... and in its place in time: the same as receiving it first.
  Fusion in_order(kModel, State::Zero(), kP0, 0.0, 0.3);
  CHECK(in_order.advance_to(0.5) == KfStatus::kOk);
  CHECK(in_order.add(late) == DropReason::kAccepted);
  CHECK(in_order.add(on_time) == DropReason::kAccepted);
  CHECK(in_order.advance_to(0.6) == KfStatus::kOk);
  CHECK(relative_difference(in_order.estimate(), f.estimate()) < 1e-12);

  const Fusion held = f;
  MeasurementMessage bad = on_time;
  bad.stamp = 0.6 - 0.3 - 1e-6;  // just before the window
  CHECK(f.add(bad) == DropReason::kOutOfDate);
  bad.stamp = 0.6 + 0.3 + 1e-6;  // beyond the window into the future
  CHECK(f.add(bad) == DropReason::kOutOfDate);
  bad = on_time;
  bad.z[2] = std::numeric_limits<double>::quiet_NaN();
  CHECK(f.add(bad) == DropReason::kNotFinite);
  bad = on_time;
  bad.R[4] = 0.0;
  CHECK(f.add(bad) == DropReason::kBadCovariance);
  CHECK(f.buffered() == held.buffered());
  CHECK(f.advance_to(0.6) == KfStatus::kOk);
  CHECK(f.estimate().mean() == held.estimate().mean() && f.estimate().covariance() == held.estimate().covariance());
  CHECK(f.counters()[DropReason::kOutOfDate] == 2 && f.counters()[DropReason::kNotFinite] == 1 &&
        f.counters()[DropReason::kBadCovariance] == 1);
  CHECK(f.advance_to(0.5) == KfStatus::kInvalidTimeStep);  // time does not run back
}

void test_full_buffer() {
  const std::vector<MeasurementMessage> ms = simulate(20, 12);  // 60 measurements
  WindowedFusion<Model, 8> small(kModel, State::Zero(), kP0, 0.0, 10.0);
  for (const MeasurementMessage& m : ms) CHECK(small.add(m) == DropReason::kAccepted);
  CHECK(small.buffered() == 8);
  CHECK(small.advance_to(1.2) == KfStatus::kOk);
  CHECK(relative_difference(small.estimate(), time_ordered(ms, 1.2)) < 1e-12);
  CHECK(small.window_start() == ms[ms.size() - 9].stamp);  // the 52nd was the last one folded
  MeasurementMessage older = ms[0];
  older.sender = 2;
  CHECK(small.add(older) == DropReason::kOutOfDate);
}

// One seeded run of three agents over a lossy, delaying in-process network;
// adds each agent's NEES at the end to nees[i]; returns the largest
// difference between two agents' means.
double lossy_team_run(std::uint64_t seed, std::array<double, 3>& nees, bool count_allocations) {
  std::mt19937_64 rng(seed);
  InProcessNetwork net(3, LinkModel{.min_delay = 0.0, .max_delay = 0.1, .loss_rate = 0.2}, seed + 1000);
  std::vector<Fusion> filters(3, Fusion(kModel, State::Zero(), kP0, 0.0, 0.25));
  State truth = gaussian<6>(rng, kP0);
  double t = 0.0;
  std::array<MeasurementMessage, 64> inbox;
  const int periods = 60;  // 3 s
  cotrack_test::AllocationCounter allocations;
  for (int k = 0; k < periods; ++k)
    for (int a = 0; a < 3; ++a) {
      const double s = stamp_of(k, a);
      truth = (kModel.A(s - t) * truth + gaussian<6>(rng, kModel.Q(s - t))).eval();
      t = s;
      net.set_time(s);
      const Vec3<double> p = truth.head<3>();
      const Mat3<double> R = camera_covariance(kCameras[static_cast<std::size_t>(a)], p);
      MeasurementMessage m;
      m.sender = static_cast<AgentId>(a);
      m.sequence = static_cast<std::uint32_t>(k);
      m.stamp = s;
      m.set(p + gaussian<3>(rng, R), R);
      CHECK(filters[static_cast<std::size_t>(a)].add(m) == DropReason::kAccepted);
      CHECK(net.endpoint(m.sender).publish_measurement(m));
      for (AgentId i = 0; i < 3; ++i) {
        Fusion& f = filters[i];
        const std::size_t n = net.endpoint(i).drain_measurements(inbox);
        for (std::size_t j = 0; j < n; ++j) CHECK(f.add(inbox[j]) == DropReason::kAccepted);
        CHECK(f.advance_to(s) == KfStatus::kOk);
      }
    }
  if (count_allocations) CHECK(allocations.allocations() == 0);
  double spread = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    const State e = truth - filters[i].estimate().mean();
    nees[i] += e.dot(filters[i].estimate().covariance().ldlt().solve(e));
    spread = std::max(spread, (filters[i].estimate().mean() - filters[0].estimate().mean()).norm());
  }
  return spread;
}

// Wilson–Hilferty: the chi-square quantile of `dof` degrees of freedom at standard normal score z.
double chi_square_quantile(double dof, double z) {
  const double h = 2.0 / (9.0 * dof);
  return dof * std::pow(1.0 - h + z * std::sqrt(h), 3);
}

void test_consistent_under_loss() {
  const int runs = 100;
  std::array<double, 3> nees{};
  double spread = 0.0;
  for (int r = 0; r < runs; ++r) spread = std::max(spread, lossy_team_run(100 + r, nees, r == 0));
  const double lo = chi_square_quantile(6.0 * runs, -1.959964) / runs;
  const double hi = chi_square_quantile(6.0 * runs, 1.959964) / runs;
  for (std::size_t i = 0; i < 3; ++i) {
    std::printf("  agent %zu: average NEES %.3f over %d runs, 95%% interval [%.3f, %.3f]\n", i, nees[i] / runs, runs,
                lo, hi);
    CHECK(nees[i] / runs > lo && nees[i] / runs < hi);
  }
  std::printf("  largest norm of the difference of two agents' means: %.3g\n", spread);
  CHECK(spread > 1e-6);  // loss: the agents did not hear the same messages
}

}  // namespace

int main() {
  test_exact_and_order_independent();
  test_late_and_rejected();
  test_full_buffer();
  test_consistent_under_loss();
  return cotrack_test::report("windowed_fusion");
}
