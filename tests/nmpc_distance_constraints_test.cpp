// Specification of TrackingNmpc's hard minimum-distance constraints (eq. 4.34,
// ocp/distance_constraints.hpp), in closed loop on an RK4 plant:
// - two quadrotors whose references are 0.3 m apart stop at the minimum distance
//   (and, without the constraints, do come closer: it is the constraint that holds
//   them apart);
// - a quadrotor whose reference lies inside a sphere obstacle stops at its surface
//   plus the margin;
// - agents that start too close separate along the recovery ramp (1 m/s after
//   2 m/s², by default) without a failed step or a capped QP, and overshoot by
//   centimetres, not metres;
// - a back-off raises what the rows ask by itself (constraint tightening);
// - a closing-speed back-off keeps a pair thrown at each other apart on a
//   plant heavier than the model, which without it brakes too late; at rest it
//   asks nothing more;
// - the control step still allocates nothing.
#include "alloc_counter.hpp"

#include <cotrack/integrate/rk4.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPCs used here are compiled once, in instances/

using namespace cotrack;

using Quad = Multirotor<4>;
using Pair = HomogeneousTeam<Quad, 2>;
using Solo = Team<Quad>;

namespace {

constexpr int N = 20;

NmpcSettings settings_with(bool hard, int obstacles = 0, double back_off = 0, double closing_back_off = 0) {
  NmpcSettings s;
  s.perception = PerceptionObjective::None;
  s.distance_constraints.enabled = hard;
  s.distance_constraints.agent_distance = 1.0;
  s.distance_constraints.obstacle_margin = 0.3;
  s.distance_constraints.back_off = back_off;
  s.distance_constraints.closing_back_off = closing_back_off;
  s.max_obstacles = obstacles;
  return s;
}

ReferenceWeights position_weights() {
  ReferenceWeights w;
  w.position = Vec3<double>(1, 1, 1);  // pull hard towards the references
  w.input = 1e-3;
  return w;
}

/// What a closed-loop flight of the pair did.
struct PairFlight {
  double closest = 1e9;        ///< smallest distance between the agents [m]
  double farthest = 0;         ///< largest distance between the agents [m]
  double final_distance = 0;   ///< at the end [m]
  double recovered_at = -1;    ///< first time the agents were d_min apart (within 5 mm) [s]
  double worst_violation = 0;  ///< largest slack the QPs accepted [m]
  bool first_step_relaxed = false;
  int fallbacks = 0;           ///< steps whose input did not come from a new plan
  int unexplained = 0;         ///< fallbacks whose status still said Ok
  int capped = 0;              ///< QPs that hit their iteration cap
};

/// A closed-loop flight of the pair: references 0.3 m apart, d_min 1.0 m.
struct PairCase {
  bool hard = true;              ///< distance rows on
  int steps = 120;               ///< control periods
  double start_separation = 2.0; ///< along x, centred on the origin [m]
  double back_off = 0;           ///< DistanceConstraintSettings::back_off [m]
  double closing_back_off = 0;   ///< DistanceConstraintSettings::closing_back_off [s²/m]
  double approach_speed = 0;     ///< each agent's initial speed towards the other [m/s]
  double plant_mass_scale = 1;   ///< the plant's mass over the model's
};

/// Flies the pair of `c` towards references 0.3 m apart.
PairFlight fly_pair(const PairCase& c) {
  const Quad quad = presets::thesis_quadrotor();
  TrackingNmpc<Pair, ConstantPosition, N> nmpc(Pair(quad, quad), ConstantPosition{},
                                               settings_with(c.hard, 0, c.back_off, c.closing_back_off));
  nmpc.set_static_target(Vec3<double>::Zero());
  for (int i = 0; i < 2; ++i) {
    AgentReference r;
    r.position = Vec3<double>(i == 0 ? -0.15 : 0.15, 0, 2);
    nmpc.set_reference(i, r);
    nmpc.set_weights(i, position_weights());
  }
  auto x = Pair(quad, quad).hover_state(
      {Vec3<double>(-c.start_separation / 2, 0, 2), Vec3<double>(c.start_separation / 2, 0, 2)});
  x(Quad::iv) = c.approach_speed;
  x(17 + Quad::iv) = -c.approach_speed;
  auto plant_params = quad.params;
  plant_params.mass *= c.plant_mass_scale;
  const Rk4<Quad> plant(Quad(plant_params), 5);
  PairFlight flight;
  for (int i = 0; i < c.steps; ++i) {
    const NmpcResult r = nmpc.step(x, Mat3<double>::Identity() * 1e-2);
    if (i == 0) flight.first_step_relaxed = r.distance_relaxed;
    flight.fallbacks += r.source != InputSource::Plan;
    flight.unexplained += r.source != InputSource::Plan && r.status == NmpcStatus::Ok;
    flight.capped += r.status == NmpcStatus::QpIterationLimit;
    flight.worst_violation = std::max(flight.worst_violation, r.distance_violation);
    CHECK(r.distance_violation >= 0 && std::isfinite(r.distance_violation));
    for (int a = 0; a < 2; ++a) {
      auto xa = x.segment<17>(17 * a);
      xa = plant.step(Vec<double, 17>(xa), Vec<double, 4>(nmpc.rate_command().segment<4>(4 * a)), nmpc.interval());
      xa.segment<4>(3).normalize();
    }
    flight.final_distance = (x.segment<3>(0) - x.segment<3>(17)).norm();
    flight.closest = std::min(flight.closest, flight.final_distance);
    flight.farthest = std::max(flight.farthest, flight.final_distance);
    if (flight.recovered_at < 0 && flight.final_distance > 0.995) flight.recovered_at = (i + 1) * nmpc.interval();
  }
  return flight;
}

void agents_keep_the_minimum_distance() {
  const PairFlight free = fly_pair({.hard = false});
  const PairFlight held = fly_pair({});
  std::printf("references 0.3 m apart, d_min 1.0 m: closest approach %.4f m unconstrained, %.4f m constrained\n",
              free.closest, held.closest);
  CHECK(free.closest < 0.6);   // the references really pull them together
  CHECK(held.closest > 0.995);  // linearised at the plan: a few mm of linearisation error at most
  CHECK(held.final_distance < 1.02);  // and they do go as close as allowed
  CHECK(held.fallbacks == 0);
  CHECK(held.worst_violation < 1e-6);  // rows that can be met take no slack
}

void back_off_raises_the_distance_asked() {
  const PairFlight held = fly_pair({.back_off = 0.1});
  std::printf("d_min 1.0 m with a 0.1 m back-off: closest approach %.4f m, final %.4f m\n", held.closest,
              held.final_distance);
  CHECK(held.closest > 1.095);
  CHECK(held.final_distance < 1.12);
  CHECK(held.fallbacks == 0);
  CHECK(held.worst_violation < 1e-6);
}

void closing_back_off_brakes_a_heavier_plant_in_time() {
  // Thrown at each other at 3 m/s each from 4 m apart, on a plant 40 % heavier
  // than the model: the plans brake as hard as the model can, the plant
  // cannot. With K = 0.04 s²/m (the campaign's) the rows ask K v² more while
  // the pair closes at v, which covers the heavier plant's longer braking (the
  // shortfall ε v²/2a).
  const PairCase thrown{.steps = 80, .start_separation = 4.0, .approach_speed = 3.0, .plant_mass_scale = 1.4};
  PairCase tightened = thrown;
  tightened.closing_back_off = 0.04;
  const PairFlight plain = fly_pair(thrown), held = fly_pair(tightened);
  const PairFlight at_rest = fly_pair({.closing_back_off = 0.04});
  std::printf("pair closing at 6 m/s on a 40 %% heavier plant, d_min 1.0 m: closest %.4f m without, %.4f m with a "
              "closing back-off of 0.04 s²/m; from rest %.4f m closest, %.4f m final\n",
              plain.closest, held.closest, at_rest.closest, at_rest.final_distance);
  CHECK(plain.closest < 0.985);  // the model's braking is not the plant's
  CHECK(held.closest > 0.995);   // within the millimetres of linearisation at the nodes
  CHECK(held.fallbacks == 0);
  CHECK(at_rest.final_distance < 1.02);  // no closing speed, no tightening
  CHECK(at_rest.closest > 0.995);
}

void agents_that_start_too_close_separate() {
  // 0.5 m apart with d_min 1.0 m: the rows ask for the gap to open along the
  // recovery ramp (it reaches 0.5 m after 0.75 s); the first node's row is out of
  // reach of the rate bounds and is relaxed. Demanding d_min at once made the QPs
  // plan bang-bang separations: capped QPs, a fallback, metres of overshoot.
  const PairFlight flight = fly_pair({.start_separation = 0.5});
  std::printf("start 0.5 m apart (d_min 1.0 m): first step relaxed %d, d_min reached after %.2f s, farthest %.3f m, "
              "after 6 s %.4f m apart, largest slack %.2g m, %d capped QPs, %d fallbacks\n",
              flight.first_step_relaxed, flight.recovered_at, flight.farthest, flight.final_distance,
              flight.worst_violation, flight.capped, flight.fallbacks);
  CHECK(flight.first_step_relaxed);
  CHECK(flight.closest > 0.5 - 1e-6);  // never closer than at the start
  CHECK(flight.recovered_at > 0 && flight.recovered_at < 1.0);
  CHECK(flight.farthest < 1.5);
  CHECK(flight.capped == 0);
  CHECK(flight.fallbacks == 0);
  CHECK(flight.final_distance > 0.995 && flight.final_distance < 1.02);
}

void obstacle_surface_stops_the_agent() {
  const Quad quad = presets::thesis_quadrotor();
  TrackingNmpc<Solo, ConstantPosition, N> nmpc(Solo(quad), ConstantPosition{}, settings_with(true, 2));
  nmpc.set_static_target(Vec3<double>::Zero());
  const SphereObstacle obstacles[2] = {{Vec3<double>(1.0, 0, 2), 0.4}, {Vec3<double>(-5, -5, 2), 1.0}};
  CHECK(nmpc.set_obstacles(obstacles, 2));
  AgentReference r;
  r.position = obstacles[0].center;  // the reference lies inside the first sphere
  nmpc.set_reference(0, r);
  nmpc.set_weights(0, position_weights());
  Vec<double, 17> x = quad.hover_state(Vec3<double>(-0.5, 0, 2));
  const Rk4<Quad> plant(quad, 5);
  double closest = 1e9;
  long worst_allocations = 0;
  for (int i = 0; i < 120; ++i) {
    cotrack_test::AllocationCounter count;
    const NmpcResult res = nmpc.step(x, Mat3<double>::Identity() * 1e-2);
    worst_allocations = std::max(worst_allocations, count.allocations());
    CHECK(res.source == InputSource::Plan);
    x = plant.step(x, nmpc.rate_command(), nmpc.interval());
    x.segment<4>(3).normalize();
    closest = std::min(closest, (x.head<3>() - obstacles[0].center).norm());
  }
  const double final_distance = (x.head<3>() - obstacles[0].center).norm();
  std::printf("obstacle r 0.4 m + margin 0.3 m: closest %.4f m, final %.4f m from its centre; %ld allocations\n",
              closest, final_distance, worst_allocations);
  CHECK(closest > 0.695);
  CHECK(final_distance < 0.72);
  CHECK(worst_allocations == 0);
}

void settings_are_validated() {
  NmpcSettings s;
  s.distance_constraints.agent_distance = -1;
  CHECK(s.validate() != nullptr);
  s.distance_constraints.agent_distance = 1;
  s.distance_constraints.obstacle_margin = std::numeric_limits<double>::quiet_NaN();
  CHECK(s.validate() != nullptr);
  s.distance_constraints.obstacle_margin = 0.3;
  CHECK(s.validate() == nullptr);
  s.distance_constraints.violation_weight = 0;
  CHECK(s.validate() != nullptr);
  s.distance_constraints.violation_weight = 1e4;
  s.distance_constraints.recovery_speed = -1;
  CHECK(s.validate() != nullptr);
  s.distance_constraints.recovery_speed = 1;
  s.distance_constraints.recovery_acceleration = std::numeric_limits<double>::infinity();
  CHECK(s.validate() != nullptr);
  s.distance_constraints.recovery_acceleration = 2;
  CHECK(s.validate() == nullptr);
  s.distance_constraints.back_off = -0.1;
  CHECK(s.validate() != nullptr);
  s.distance_constraints.back_off = std::numeric_limits<double>::quiet_NaN();
  CHECK(s.validate() != nullptr);
  s.distance_constraints.back_off = 0;
  s.distance_constraints.closing_back_off = -0.01;
  CHECK(s.validate() != nullptr);
  s.distance_constraints.closing_back_off = std::numeric_limits<double>::infinity();
  CHECK(s.validate() != nullptr);
  s.distance_constraints.closing_back_off = 0.02;
  CHECK(s.validate() == nullptr);
}

}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());  // the zero-allocation checks below are not blind
  agents_keep_the_minimum_distance();
  back_off_raises_the_distance_asked();
  closing_back_off_brakes_a_heavier_plant_in_time();
  agents_that_start_too_close_separate();
  obstacle_surface_stops_the_agent();
  settings_are_validated();
  return cotrack_test::report("nmpc_distance_constraints");
}
