// Dispatch of the examples' facade to the per-team translation units.
#include "experiment.hpp"

namespace cotrack_examples {
namespace detail {
const char* run_quadrotor(const Experiment& e, const Observer& observer);
const char* run_two_quadrotors(const Experiment& e, const Observer& observer);
const char* run_quad_hex(const Experiment& e, const Observer& observer);
const char* run_hexarotor(const Experiment& e, const Observer& observer);
}  // namespace detail

int team_size(TeamKind kind) {
  switch (kind) {
    case TeamKind::Quadrotor: return 1;
    case TeamKind::TwoQuadrotors: return 2;
    case TeamKind::QuadHex: return 2;
    case TeamKind::Hexarotor: return 1;
  }
  return 0;
}

const char* run(const Experiment& e, const Observer& observer) {
  switch (e.team) {
    case TeamKind::Quadrotor: return detail::run_quadrotor(e, observer);
    case TeamKind::TwoQuadrotors: return detail::run_two_quadrotors(e, observer);
    case TeamKind::QuadHex: return detail::run_quad_hex(e, observer);
    case TeamKind::Hexarotor: return detail::run_hexarotor(e, observer);
  }
  return "none";
}

}  // namespace cotrack_examples
