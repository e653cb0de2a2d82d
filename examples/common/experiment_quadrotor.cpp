// One thesis quadrotor: its closed loops (the NMPC is compiled in instances/).
#include <cotrack/model/presets.hpp>

#include "run_team.hpp"

namespace cotrack_examples::detail {
template <>
const char* run_kind<TeamKind::Quadrotor>(const Experiment& e, const Observer& observer) {
  return run_team(cotrack::Team<cotrack::Multirotor<4>>(cotrack::presets::thesis_quadrotor()), e, observer);
}
}  // namespace cotrack_examples::detail
