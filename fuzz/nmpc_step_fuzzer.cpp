// libFuzzer target: arbitrary bytes as the settings, obstacles, target
// prediction, states and covariances of the one-quadrotor TrackingNmpc that the
// tests use, checking step()'s contract (nmpc/status.hpp): it never crashes or
// throws (step is noexcept: a throw would terminate); the rate and force
// commands are finite and within the rotor bounds; the status is a named one,
// and says how the input was obtained (Plan exactly for the solved kinds); bad
// input is answered by its Invalid* status; and after the fuzzed calls, valid
// calls still give a usable plan. The constructor must refuse invalid settings
// with std::invalid_argument and nothing else. Encoding: fuzz_input.hpp and the
// order of the reads below (fuzz/make_seeds.py writes the seeds).
#include <cotrack/model/presets.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "fuzz_input.hpp"
#include "shared_instances.hpp"  // the one-quadrotor NMPC, compiled once in instances/

namespace {

using namespace cotrack;
using Nmpc = TrackingNmpc<instances::OneQuadrotor, ConstantPosition, 20>;
using State = Nmpc::State;
using Covariance = Nmpc::CovarianceMatrix;
constexpr int kMaxObstacles = 3;

#define FUZZ_CHECK(condition)                                                             \
  do {                                                                                    \
    if (!(condition)) {                                                                   \
      std::fprintf(stderr, "nmpc_step_fuzzer: check failed: %s (line %d)\n", #condition, \
                   __LINE__);                                                             \
      std::abort();                                                                       \
    }                                                                                     \
  } while (false)

NmpcSettings read_settings(fuzz::FuzzInput& in) {
  NmpcSettings s;
  const std::uint8_t mode = in.byte();
  s.max_obstacles = 2;
  s.distance_constraints.enabled = (mode & 2) != 0;
  if ((mode & 1) == 0) return s;  // the defaults, with room for obstacles
  s.horizon = in.number(0.05, 3);
  s.control_period = in.number(0, 0.2);
  s.sqp_iterations = 1 + in.byte() % 3;
  s.perception = static_cast<PerceptionObjective>(in.byte() % 4);
  s.perception_weight = in.number(0, 1000);
  s.variance_guard = in.number(1e-10, 1e-4);
  s.information_floor = in.number(1e-8, 1e-3);
  s.avoidance.weight = in.number(0, 10);
  s.avoidance.agent_distance = in.number(0, 2);
  s.avoidance.obstacle_margin = in.number(0, 1);
  s.distance_constraints.agent_distance = in.number(0, 2);
  s.distance_constraints.obstacle_margin = in.number(0, 1);
  s.distance_constraints.violation_weight = in.number(1, 1e5);
  s.distance_constraints.recovery_speed = in.number(0.1, 3);
  s.distance_constraints.recovery_acceleration = in.number(0.1, 5);
  s.max_obstacles = in.byte() % (kMaxObstacles + 1);
  s.quaternion_tolerance = in.number(1e-6, 0.1);
  s.plan_force_tolerance = in.number(1e-9, 1e-3);
  s.qp.max_iterations = 1 + (in.byte() | (in.byte() << 8)) % 400;
  return s;
}

State read_state(fuzz::FuzzInput& in) {
  State x;
  for (int i = 0; i < 3; ++i) x(i) = in.number(-5, 5);        // position [m]
  for (int i = 3; i < 7; ++i) x(i) = in.number(-1, 1);        // attitude quaternion
  for (int i = 7; i < 10; ++i) x(i) = in.number(-5, 5);       // velocity [m/s]
  for (int i = 10; i < 13; ++i) x(i) = in.number(-10, 10);    // angular velocity [rad/s]
  for (int i = 13; i < 17; ++i) x(i) = in.number(-2, 12);     // rotor forces [N]
  // Most real states carry a unit quaternion: normalise it when the bytes ask.
  const double q_norm = x.segment<4>(3).norm();
  if ((in.byte() & 1) && std::isfinite(q_norm) && q_norm > 1e-3) x.segment<4>(3) /= q_norm;
  return x;
}

Covariance read_covariance(fuzz::FuzzInput& in) {
  Covariance P;
  if (in.byte() & 1) {  // L Lᵀ: positive semi-definite unless the numbers are bad
    Covariance L = Covariance::Zero();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j <= i; ++j) L(i, j) = in.number(-0.3, 0.3);
    P = L * L.transpose();
  } else {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) P(i, j) = in.number(-1, 1);
  }
  return P;
}

/// COTRACK_FUZZ_VERBOSE=1 prints every step's outcome, to read a finding.
void trace(const char* what, const NmpcResult& r) {
  static const bool verbose = std::getenv("COTRACK_FUZZ_VERBOSE") != nullptr;
  if (verbose)
    std::fprintf(stderr, "%s: %s from %s (qp %s, %d iterations)\n", what, to_string(r.status), to_string(r.source),
                 to_string(r.qp_status), r.qp_iterations);
}

bool plan_kind(NmpcStatus s) {
  return s == NmpcStatus::Ok || s == NmpcStatus::QpIterationLimit || s == NmpcStatus::QpInaccurate;
}

/// The commands of the last step: finite and within the quadrotor's bounds.
void check_commands(const Nmpc& nmpc) {
  const auto& p = nmpc.team().agent<0>().params;
  const auto& rate = nmpc.rate_command();
  const auto& force = nmpc.force_command();
  FUZZ_CHECK(rate.allFinite() && force.allFinite());
  FUZZ_CHECK((rate.array() >= p.rate_min.array() - 1e-9).all() && (rate.array() <= p.rate_max.array() + 1e-9).all());
  FUZZ_CHECK((force.array() >= p.gamma_min.array() - 1e-9).all() &&
             (force.array() <= p.gamma_max.array() + 1e-9).all());
}

/// One step's result against the input it was given.
void check_result(const Nmpc& nmpc, const NmpcResult& r, bool target_valid, const State& x, const Covariance& P) {
  check_commands(nmpc);
  FUZZ_CHECK(std::strcmp(to_string(r.status), "unknown") != 0);
  FUZZ_CHECK(std::strcmp(to_string(r.source), "unknown") != 0);
  FUZZ_CHECK((r.source == InputSource::Plan) == plan_kind(r.status));
  const double q_error = std::abs(x.segment<4>(3).norm() - 1.0);
  const bool quaternion_ok = q_error <= nmpc.settings().quaternion_tolerance;
  const bool P_finite_symmetric =
      P.allFinite() && (P - P.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * std::max(P.cwiseAbs().maxCoeff(), 1e-300);
  if (!target_valid) FUZZ_CHECK(r.status == NmpcStatus::InvalidTarget);
  else if (!x.allFinite() || !quaternion_ok) FUZZ_CHECK(r.status == NmpcStatus::InvalidState);
  else if (!P_finite_symmetric || P.diagonal().minCoeff() <= 0) FUZZ_CHECK(r.status == NmpcStatus::InvalidCovariance);
  else FUZZ_CHECK(r.status != NmpcStatus::InvalidTarget && r.status != NmpcStatus::InvalidState);
  if (plan_kind(r.status)) FUZZ_CHECK(nmpc.planned_inputs()[0].allFinite());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::FuzzInput in(data, size);
  const NmpcSettings settings = read_settings(in);
  // What the constructor accepts: valid settings whose interval h = T/N is a normal number.
  const bool settings_valid =
      settings.validate() == nullptr && std::isnormal(settings.horizon / Nmpc::horizon_nodes);
  const bool default_settings = size == 0 || (data[0] & 1) == 0;
  const instances::Quadrotor quad = presets::thesis_quadrotor();
  if (!settings_valid) {
    bool refused = false;
    try {
      Nmpc refused_nmpc(instances::OneQuadrotor(quad), ConstantPosition{}, settings);
    } catch (const std::invalid_argument&) {
      refused = true;
    }
    FUZZ_CHECK(refused);
    return 0;
  }
  Nmpc nmpc(instances::OneQuadrotor(quad), ConstantPosition{}, settings);

  SphereObstacle obstacles[kMaxObstacles + 1];
  const int count = in.byte() % (settings.max_obstacles + 2);
  bool obstacles_valid = count <= settings.max_obstacles;
  for (int i = 0; i < count; ++i) {
    for (int c = 0; c < 3; ++c) obstacles[i].center(c) = in.number(-5, 5);
    obstacles[i].radius = in.number(-0.5, 2);
    obstacles_valid = obstacles_valid && obstacles[i].center.allFinite() && std::isfinite(obstacles[i].radius) &&
                      obstacles[i].radius >= 0;
  }
  FUZZ_CHECK(nmpc.set_obstacles(obstacles, count) == obstacles_valid);

  bool target_valid = true;  // a fresh NMPC's target (the origin) is valid
  auto set_target = [&](std::uint8_t kind) {
    if (kind % 3 == 0) {
      Vec3<double> p;
      for (int c = 0; c < 3; ++c) p(c) = in.number(-5, 5);
      target_valid = nmpc.set_static_target(p) == NmpcStatus::Ok;
      FUZZ_CHECK(target_valid == p.allFinite());
    } else if (kind % 3 == 1) {
      Nmpc::TargetPrediction prediction;
      for (int k = 0; k < prediction.cols(); ++k)
        for (int c = 0; c < 3; ++c) prediction(c, k) = in.number(-5, 5);
      target_valid = nmpc.set_target_prediction(prediction) == NmpcStatus::Ok;
      FUZZ_CHECK(target_valid == prediction.allFinite());
    }
  };
  set_target(in.byte());

  const int steps = 1 + in.byte() % 4;
  for (int i = 0; i < steps; ++i) {
    const std::uint8_t what = in.byte();
    if (what & 1) set_target(in.byte());
    if (what & 2) nmpc.reset();
    const State x = read_state(in);
    const Covariance P = read_covariance(in);
    const NmpcResult r = nmpc.step(x, P);
    trace("fuzzed step", r);
    check_result(nmpc, r, target_valid, x, P);
  }

  // Valid input again, at hover: the controller keeps working. With the
  // default settings it must plan again within five calls; with fuzzed ones
  // (one QP iteration, a 3 s horizon, ...) a failed QP is an honest answer.
  FUZZ_CHECK(nmpc.set_static_target(Vec3<double>::Zero()) == NmpcStatus::Ok);
  const State hover = quad.hover_state(Vec3<double>(0.4, 0.2, 2.0));
  const Covariance P0 = Covariance::Identity() * 1e-2;
  bool planned = false;
  for (int i = 0; i < 5 && !planned; ++i) {
    const NmpcResult r = nmpc.step(hover, P0);
    trace("valid step", r);
    check_result(nmpc, r, true, hover, P0);
    FUZZ_CHECK(r.status != NmpcStatus::InvalidCovariance);
    planned = r.source == InputSource::Plan;
  }
  if (default_settings) FUZZ_CHECK(planned);
  return 0;
}
