// One tilted hexarotor alone (the heterogeneous example's comparison run).
#include <cotrack/model/presets.hpp>

#include "run_team.hpp"

namespace cotrack_examples::detail {
template <>
const char* run_kind<TeamKind::Hexarotor>(const Experiment& e, const Observer& observer) {
  return run_team(cotrack::Team<cotrack::Multirotor<6>>(cotrack::presets::tilted_hexarotor()), e, observer);
}
}  // namespace cotrack_examples::detail
