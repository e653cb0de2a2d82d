// Specification of TrackingNmpc under plant-model mismatch with a lost target.
// One quadrotor with trace-of-P perception (the examples' weight, 5e3) flies
// for 20 s on an RK4 plant that is not the NMPC's model: mass +20 %, rotor
// thrusts ±20 % (alternating), reaction torques +20 %, and a constant 1.2 N
// wind the model does not know. The filter's covariance is held at 1 m² per
// axis, a target not seen for a while, so that w tr P is 1.5e4 per node.
// - Without the perception trace limit (NmpcSettings::perception_trace_limit
//   = 0) and the divergence guard (plan_rate_limit, plan_speed_limit = +inf)
//   the real-time iteration diverges: its plans spin or race off beyond
//   60 rad/s or 40 m/s and the quadrotor loses its height by more than a metre.
// - The guard alone (trace limit 0) sees the plans leave its envelope and
//   solves those steps again from a fresh plan (plan_reset). It does not save
//   this flight: the fresh plans diverge too, and the quadrotor still falls.
// - With the default trace limit and guard every plan stays within 60 rad/s
//   and 40 m/s, no step fails (QpFailed, NumericalFailure), every command is
//   finite and within its bounds, and the quadrotor holds its height reference
//   within 0.5 m. Here the trace limit alone does it: the guard never fires.
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPC used here is compiled once, in instances/

using namespace cotrack;

using Quad = Multirotor<4>;
using Solo = Team<Quad>;

namespace {

constexpr int N = 20;
constexpr int kSteps = 400;  // 20 s at the 50 ms control period

/// The plant's quadrotor: the model with mass, rotor thrusts and reaction torques changed.
Quad mismatched(const Quad& model) {
  auto p = model.params;
  p.mass *= 1.2;
  for (int i = 0; i < 4; ++i) {
    const Vec3<double> z = p.allocation.G_f.col(i);
    const Vec3<double> t = p.allocation.G_t.col(i);
    const double f = i % 2 == 0 ? 1.2 : 0.8;
    p.allocation.G_f.col(i) = f * z;
    p.allocation.G_t.col(i) = f * (t + 0.2 * t.dot(z) * z);
  }
  return Quad(p);
}

/// What a closed-loop flight saw.
struct Flight {
  int failed = 0;          ///< QpFailed or NumericalFailure steps
  int resets = 0;          ///< steps with plan_reset
  int out_of_bounds = 0;   ///< steps whose command was non-finite or beyond its bounds
  double max_plan_rate = 0, max_plan_speed = 0;  ///< over every node of every applied plan [rad/s, m/s]
  double min_height = 1e9, max_height_error = 0;  ///< of the true quadrotor [m]
};

Flight fly(double trace_limit, double rate_limit, double speed_limit) {
  const Quad quad = presets::thesis_quadrotor();
  NmpcSettings s;
  s.perception = PerceptionObjective::TraceP;
  s.perception_weight = 5e3;  // the examples' single-quadrotor tuning (examples/common/tuning.hpp)
  s.perception_trace_limit = trace_limit;
  s.plan_rate_limit = rate_limit;
  s.plan_speed_limit = speed_limit;
  Solo team(quad);
  team.cameras[0].fov_half_angle = 60 * std::numbers::pi / 180;
  team.cameras[0].out_of_view_tail = 0.5;
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(team, ConstantPosition{.noise_scale = 1e-3}, s);
  ReferenceWeights w;
  w.position.z() = 30;
  w.input = 1e-3;
  CHECK(nmpc.set_weights(0, w));
  nmpc.set_static_target(Vec3<double>::Zero());

  const Quad plant_quad = mismatched(quad);
  const Rk4<Quad> plant(plant_quad, 5);
  const Vec3<double> wind(1.0, 0.6, 0.2);  // [N]
  const auto& p = quad.params;
  auto x = team.hover_state({Vec3<double>(1.0, 0.0, 2.0)});
  const Mat3<double> P0 = Mat3<double>::Identity();  // [m²]
  Flight f;
  for (int k = 0; k < kSteps; ++k) {
    AgentReference ref;
    ref.position = Vec3<double>(x(0), x(1), 2.0);  // the thesis's freed horizontal references
    CHECK(nmpc.set_reference(0, ref));
    const NmpcResult r = nmpc.step(x, P0);
    if (r.status == NmpcStatus::QpFailed || r.status == NmpcStatus::NumericalFailure) ++f.failed;
    if (r.plan_reset) ++f.resets;
    if (r.source == InputSource::Plan)
      for (const auto& xs : nmpc.planned_states()) {
        f.max_plan_rate = std::max(f.max_plan_rate, xs.segment<3>(Quad::iw).norm());
        f.max_plan_speed = std::max(f.max_plan_speed, xs.segment<3>(Quad::iv).norm());
      }
    const Vec<double, 4> u = nmpc.rate_command(), g = nmpc.force_command();
    if (!u.allFinite() || !g.allFinite() || (u.array() < p.rate_min.array() - 1e-9).any() ||
        (u.array() > p.rate_max.array() + 1e-9).any() || (g.array() < p.gamma_min.array() - 1e-9).any() ||
        (g.array() > p.gamma_max.array() + 1e-9).any())
      ++f.out_of_bounds;
    x = plant.step(x, u, nmpc.interval());
    x.segment<3>(Quad::iv) += wind / plant_quad.params.mass * nmpc.interval();
    x.segment<4>(Quad::iq).normalize();
    f.min_height = std::min(f.min_height, x(2));
    f.max_height_error = std::max(f.max_height_error, std::abs(x(2) - 2.0));
  }
  std::printf("trace limit %g m², limits %g rad/s, %g m/s: %d failed steps, %d resets, plans up to %.3g rad/s and %.3g m/s, "
              "height %.2f m at the lowest, %.2f m off at most\n",
              trace_limit, rate_limit, speed_limit, f.failed, f.resets, f.max_plan_rate, f.max_plan_speed, f.min_height,
              f.max_height_error);
  return f;
}

void without_trace_limit_and_guard_the_iteration_diverges() {
  const double inf = std::numeric_limits<double>::infinity();
  const Flight f = fly(0.0, inf, inf);
  const NmpcSettings defaults;
  CHECK(f.max_plan_rate > defaults.plan_rate_limit || f.max_plan_speed > defaults.plan_speed_limit);
  CHECK(f.max_height_error > 1.0);
}

void with_the_default_limits_the_iteration_stays_in_its_envelope() {
  const NmpcSettings defaults;
  const Flight f = fly(defaults.perception_trace_limit, defaults.plan_rate_limit, defaults.plan_speed_limit);
  CHECK(f.max_plan_rate <= defaults.plan_rate_limit);
  CHECK(f.max_plan_speed <= defaults.plan_speed_limit);
  CHECK(f.failed == 0);
  CHECK(f.out_of_bounds == 0);
  CHECK(f.max_height_error < 0.5);
}

}  // namespace

void the_guard_alone_resets_the_diverging_plans() {
  const NmpcSettings defaults;
  const Flight f = fly(0.0, defaults.plan_rate_limit, defaults.plan_speed_limit);
  CHECK(f.resets > 0);
  CHECK(f.out_of_bounds == 0);
}

int main() {
  without_trace_limit_and_guard_the_iteration_diverges();
  the_guard_alone_resets_the_diverging_plans();
  with_the_default_limits_the_iteration_stays_in_its_envelope();
  return cotrack_test::report("nmpc_model_mismatch");
}
