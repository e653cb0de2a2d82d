// Two identical thesis quadrotors: their closed loops.
#include <cotrack/model/presets.hpp>

#include "run_team.hpp"

namespace cotrack_examples::detail {
template <>
const char* run_kind<TeamKind::TwoQuadrotors>(const Experiment& e, const Observer& observer) {
  using cotrack::presets::thesis_quadrotor;
  return run_team(cotrack::HomogeneousTeam<cotrack::Multirotor<4>, 2>(thesis_quadrotor(), thesis_quadrotor()), e,
                  observer);
}
}  // namespace cotrack_examples::detail
