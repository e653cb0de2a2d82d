// TrackingNmpc<OneQuadrotor, ConstantPosition, 20>, compiled once (shared_instances.hpp).
#include "shared_instances.hpp"

template class cotrack::TrackingNmpc<cotrack::instances::OneQuadrotor, cotrack::ConstantPosition, 20>;
