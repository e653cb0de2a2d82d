// Specification of the control step's allocation promise: TrackingNmpc::step
// (preparation and feedback) makes no heap allocation, counted at the malloc
// level (tests/alloc_counter.hpp, which sees Eigen's allocations too), for
// teams of 1, 2, 4 and 8 quadrotors with every coupling term on: perception,
// soft avoidance, hard distance rows with obstacles, hard field-of-view rows
// (optical and level axes). The eight-quadrotor team has more than 128 active
// coupling rows per group of nodes, the size at which condensing used to fall
// back to Eigen's (allocating) rank update. The first
// step (which builds the plan), warm steps with offset-free MPC's disturbance
// observer and set_disturbance, and the rejected-input paths are all counted.
#include "alloc_counter.hpp"

#include <cotrack/estimate/disturbance_observer.hpp>
#include <cotrack/model/presets.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <utility>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPCs used here are compiled once, in instances/

using namespace cotrack;

namespace {

template <class TeamT, std::size_t... I>
TeamT quadrotors(std::index_sequence<I...>) {
  return TeamT(((void)I, presets::thesis_quadrotor())...);
}

/// Perception, avoidance between every pair (agent_distance beyond the circle's
/// diameter, so every pair's hinge is active), hard distance rows with two
/// obstacles near the agents, and hard field-of-view rows for every agent.
NmpcSettings coupled_settings() {
  NmpcSettings s;
  s.perception_weight = 10;
  s.avoidance.weight = 1.0;
  s.avoidance.agent_distance = 2.5;
  s.distance_constraints.enabled = true;
  s.max_obstacles = 2;
  s.fov_constraints.enabled = true;
  return s;
}

template <class TeamT>
void control_step_allocates_nothing() {
  constexpr int K = TeamT::size;
  using Nmpc = TrackingNmpc<TeamT, ConstantPosition, 20>;
  Nmpc nmpc(quadrotors<TeamT>(std::make_index_sequence<K>{}), ConstantPosition{}, coupled_settings());
  std::array<Vec3<double>, K> positions;
  for (int i = 0; i < K; ++i) {
    const double angle = 2 * std::numbers::pi * i / K;
    positions[static_cast<std::size_t>(i)] = Vec3<double>(std::cos(angle), std::sin(angle), 2.0);
    AgentReference ref;
    ref.position = positions[static_cast<std::size_t>(i)];
    CHECK(nmpc.set_reference(i, ref));
  }
  const SphereObstacle obstacles[2] = {{Vec3<double>(1.0, 0.0, 2.9), 0.3}, {Vec3<double>(-1.0, 0.0, 1.1), 0.3}};
  CHECK(nmpc.set_obstacles(obstacles, 2));
  CHECK(nmpc.set_static_target(Vec3<double>(0.1, 0.0, 0.0)) == NmpcStatus::Ok);
  typename Nmpc::State x = nmpc.team().hover_state(positions);
  const Mat3<double> P0 = Mat3<double>::Identity() * 1e-2;

  DisturbanceObserver<TeamT> observer(nmpc.team());
  typename Nmpc::State x_prev = x;
  typename Nmpc::Input u_prev = Nmpc::Input::Zero();
  long allocations = 0;
  int planned = 0, observed = 0;
  const auto counted_step = [&](const typename Nmpc::State& state, const Mat3<double>& P) {
    cotrack_test::AllocationCounter count;
    if (observer.update(x_prev, u_prev, state, nmpc.interval()) && observer.apply_to(nmpc)) ++observed;
    const NmpcResult r = nmpc.step(state, P);
    allocations += count.allocations();
    x_prev = state;
    u_prev = nmpc.rate_command();
    return r;
  };
  // The first step (forward simulation, first linearisation) and warm steps
  // along the plan with a small disturbance.
  for (int i = 0; i < 6; ++i) {
    const NmpcResult r = counted_step(x, P0);
    planned += r.source == InputSource::Plan;
    x = nmpc.planned_states()[1];
    x(0) += 1e-3 * ((i % 3) - 1);
  }
  // Rejected input: a NaN state, an indefinite covariance.
  typename Nmpc::State bad = x;
  bad(1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(counted_step(bad, P0).status == NmpcStatus::InvalidState);
  Mat3<double> indefinite = P0;
  indefinite(2, 2) = -1e-2;
  CHECK(counted_step(x, indefinite).status == NmpcStatus::InvalidCovariance);
  std::printf("%d agents: %ld allocations in 8 control steps, %d of 6 from a new plan\n", K, allocations, planned);
  CHECK(allocations == 0);
  // Allocation-free only means something if the full path ran, the
  // field-of-view rows (one per agent, node and axis, after the force and
  // distance rows) built too.
  CHECK(planned == 6);
  CHECK(observed == 6);  // the two rejected states were refused by the observer too
  CHECK(observer.linear(0).norm() > 0);
  constexpr int N = 20, force_rows = N * TeamT::nu, distance_rows = N * (K * (K - 1) / 2 + 2 * K);
  const Eigen::MatrixXd& A = nmpc.qp_constraints();
  CHECK(A.rows() == force_rows + distance_rows + N * 2 * K);
  CHECK(A.block(force_rows + distance_rows, 0, N * 2 * K, N * TeamT::nu).norm() > 0);
}

}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());
  control_step_allocates_nothing<instances::OneQuadrotor>();
  control_step_allocates_nothing<instances::TwoQuadrotors>();
  control_step_allocates_nothing<instances::FourQuadrotors>();
  control_step_allocates_nothing<instances::EightQuadrotors>();
  return cotrack_test::report("nmpc_allocation");
}
