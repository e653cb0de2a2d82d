// Specification of what TrackingNmpc applies when its QP hits the iteration
// cap (NmpcStatus::QpIterationLimit): the capped QP's last dual iterate meets
// only the constraints in its working set, so it is moved onto the rotor-force
// rows before it becomes the plan. One quadrotor flies to a reference 10 m away
// on an RK4 plant with a QP capped at a few iterations:
// - many steps are capped, and every plan they leave keeps its rotor forces
//   within [γ_min, γ_max] at every node (to plan_force_tolerance) and its
//   rates within the rate bounds;
// - the flight still makes progress towards the reference, and the capped
//   steps report a finite, non-negative distance slack.
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

#include <algorithm>
#include <cmath>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPC used here is compiled once, in instances/

using namespace cotrack;

using Quad = Multirotor<4>;
using Solo = Team<Quad>;

namespace {

constexpr int N = 20;

void capped_steps_leave_plans_within_the_force_bounds() {
  const Quad quad = presets::thesis_quadrotor();
  NmpcSettings s;
  s.perception = PerceptionObjective::None;
  s.distance_constraints.enabled = true;  // the slack is reported from the moved step
  s.max_obstacles = 1;
  s.qp.max_iterations = 2;
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(quad), ConstantPosition{}, s);
  const SphereObstacle far_away{Vec3<double>(-5, 0, 2), 0.3};
  CHECK(nmpc.set_obstacles(&far_away, 1));
  nmpc.set_static_target(Vec3<double>::Zero());
  AgentReference ref;
  ref.position = Vec3<double>(10, 0, 2);
  CHECK(nmpc.set_reference(0, ref));
  ReferenceWeights w;
  w.position = Vec3<double>(100, 100, 100);
  w.input = 1e-3;
  CHECK(nmpc.set_weights(0, w));
  auto x = Solo(quad).hover_state({Vec3<double>(0, 0, 2)});
  const Rk4<Quad> plant(quad, 5);
  const auto& p = quad.params;
  const double tol = s.plan_force_tolerance;
  int capped = 0;
  double worst_force = -1e9, worst_rate = -1e9;
  for (int i = 0; i < 60; ++i) {
    const NmpcResult r = nmpc.step(x, Mat3<double>::Identity() * 1e-2);
    if (r.status == NmpcStatus::QpIterationLimit) {
      ++capped;
      CHECK(std::isfinite(r.distance_violation) && r.distance_violation >= 0);
      for (int k = 0; k <= N; ++k) {
        const Vec<double, 4> gamma = nmpc.planned_states()[static_cast<std::size_t>(k)].segment<4>(Quad::ig);
        worst_force = std::max({worst_force, (gamma - p.gamma_max).maxCoeff(), (p.gamma_min - gamma).maxCoeff()});
      }
      for (const auto& u : nmpc.planned_inputs())
        worst_rate = std::max({worst_rate, (u - p.rate_max).maxCoeff(), (p.rate_min - u).maxCoeff()});
    }
    x = plant.step(x, Vec<double, 4>(nmpc.rate_command()), nmpc.interval());
    x.segment<4>(Quad::iq).normalize();
  }
  CHECK(capped >= 20);
  CHECK(worst_force <= tol);
  CHECK(worst_rate <= 1e-9);
  CHECK(x(0) > 1.0);  // on its way to x = 10 m
  std::printf("capped %d of 60 steps, worst planned force beyond its bounds %.3g N, final x %.2f m\n", capped,
              worst_force, x(0));
}

}  // namespace

int main() {
  capped_steps_leave_plans_within_the_force_bounds();
  return cotrack_test::report("nmpc_capped_qp");
}
