#pragma once
// The closed loop that bench_nmpc times and nmpc_profile counts: K thesis
// quadrotors on a 1.2 m circle at 2 m height, perception weight 10, avoidance on
// for teams, a slowly moving target. Between calls the state advances along the
// plan with a 1 mm disturbance, so the QP always has work.
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

#include <array>
#include <cmath>
#include <utility>

#include "shared_instances.hpp"  // the NMPCs timed here are compiled once, in instances/

namespace cotrack::bench {

/// One NMPC in its benchmark closed loop, settled by 20 steps on construction.
template <class TeamT, class Target, int N, bool HardDistances = false>
class RtiClosedLoop {
 public:
  using Nmpc = TrackingNmpc<TeamT, Target, N>;

  RtiClosedLoop() : team_(quadrotors(std::make_index_sequence<TeamT::size>{})), nmpc_(team_, Target{}, settings()) {
    std::array<Vec3<double>, TeamT::size> positions;
    for (int i = 0; i < TeamT::size; ++i) {
      const double angle = 2 * 3.14159265358979 * i / TeamT::size;
      positions[i] = Vec3<double>(1.2 * std::cos(angle), 1.2 * std::sin(angle), 2.0);
    }
    ReferenceWeights weights;
    weights.position = Vec3<double>(0, 0, 1);
    for (int i = 0; i < TeamT::size; ++i) {
      AgentReference ref;
      ref.position = positions[i];
      nmpc_.set_reference(i, ref);
      nmpc_.set_weights(i, weights);
    }
    Mat<double, 3, N + 1> target;
    for (int k = 0; k <= N; ++k) target.col(k) = Vec3<double>(0.01 * k, 0, 0);
    nmpc_.set_target_prediction(target);
    x_ = team_.hover_state(positions);
    for (int i = 0; i < 20; ++i) {
      nmpc_.step(x_, P0_);
      x_ = nmpc_.planned_states()[1];
    }
  }

  /// Moves the state along the plan (plus the disturbance); not part of a step.
  void advance() {
    x_ = nmpc_.planned_states()[1];
    x_(0) += 1e-3 * ((++disturbance_ % 7) - 3);
  }

  /// One RTI control step (prepare + feedback) from the current state.
  NmpcResult step() { return nmpc_.step(x_, P0_); }

  const Nmpc& nmpc() const { return nmpc_; }

 private:
  template <std::size_t... I>
  static TeamT quadrotors(std::index_sequence<I...>) {
    return TeamT(((void)I, presets::thesis_quadrotor())...);
  }
  static NmpcSettings settings() {
    NmpcSettings s;
    s.perception_weight = 10;
    s.avoidance.weight = TeamT::size > 1 ? 1.0 : 0.0;
    s.distance_constraints.enabled = HardDistances;  // two agents start 2.4 m apart, d_min 0.8 m
    return s;
  }

  TeamT team_;
  Nmpc nmpc_;
  Vec<double, TeamT::nx> x_;
  Mat<double, Target::dim, Target::dim> P0_ = Mat<double, Target::dim, Target::dim>::Identity() * 1e-2;
  int disturbance_ = 0;
};

}  // namespace cotrack::bench
