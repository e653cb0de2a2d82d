// TrackingNmpc<TwoQuadrotors, ConstantPosition, 40>, compiled once (shared_instances.hpp).
#include "shared_instances.hpp"

template class cotrack::TrackingNmpc<cotrack::instances::TwoQuadrotors, cotrack::ConstantPosition, 40>;
