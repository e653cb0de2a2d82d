// A thesis quadrotor and a tilted hexarotor: the campaign's mission loop for this team, on its NMPC from
// instances/ (one file per team so that the loops compile in parallel).
#include "mission_loop.hpp"

namespace cotrack_campaign::detail {
MissionResult fly_quad_hex(const MissionSpec& spec) {
  const auto q = cotrack::presets::thesis_quadrotor();
  return fly(cotrack::instances::QuadHex(q, cotrack::presets::tilted_hexarotor()), spec);
}
}  // namespace cotrack_campaign::detail
