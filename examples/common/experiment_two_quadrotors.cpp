// Two identical thesis quadrotors: the examples' only instantiation of the two-quadrotor NMPC.
#include <cotrack/model/presets.hpp>

#include "run_team.hpp"

namespace cotrack_examples::detail {
const char* run_two_quadrotors(const Experiment& e, const Observer& observer) {
  using cotrack::presets::thesis_quadrotor;
  return run_team(cotrack::HomogeneousTeam<cotrack::Multirotor<4>, 2>(thesis_quadrotor(), thesis_quadrotor()), e,
                  observer);
}
}  // namespace cotrack_examples::detail
