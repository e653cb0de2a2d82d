// The examples' facade, the part that needs no team.
#include "experiment.hpp"

namespace cotrack_examples {

int team_size(TeamKind kind) {
  switch (kind) {
    case TeamKind::Quadrotor: return 1;
    case TeamKind::TwoQuadrotors: return 2;
    case TeamKind::QuadHex: return 2;
    case TeamKind::Hexarotor: return 1;
  }
  return 0;
}
}  // namespace cotrack_examples
