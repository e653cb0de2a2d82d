// A thesis quadrotor and a tilted hexarotor: the heterogeneous team's closed loops.
#include <cotrack/model/presets.hpp>

#include "run_team.hpp"

namespace cotrack_examples::detail {
template <>
const char* run_kind<TeamKind::QuadHex>(const Experiment& e, const Observer& observer) {
  return run_team(cotrack::Team<cotrack::Multirotor<4>, cotrack::Multirotor<6>>(cotrack::presets::thesis_quadrotor(),
                                                                              cotrack::presets::tilted_hexarotor()),
                  e, observer);
}
}  // namespace cotrack_examples::detail
