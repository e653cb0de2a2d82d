// One thesis quadrotor: the examples' only instantiation of TrackingNmpc<Team<Multirotor<4>>, ...>.
#include <cotrack/model/presets.hpp>

#include "run_team.hpp"

namespace cotrack_examples::detail {
const char* run_quadrotor(const Experiment& e, const Observer& observer) {
  return run_team(cotrack::Team<cotrack::Multirotor<4>>(cotrack::presets::thesis_quadrotor()), e, observer);
}
}  // namespace cotrack_examples::detail
