// TrackingNmpc<TwoQuadrotors, ConstantPosition, 20>, compiled once (shared_instances.hpp).
#include "shared_instances.hpp"

template class cotrack::TrackingNmpc<cotrack::instances::TwoQuadrotors, cotrack::ConstantPosition, 20>;
