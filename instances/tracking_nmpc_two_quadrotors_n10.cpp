// TrackingNmpc<TwoQuadrotors, ConstantPosition, 10>, compiled once (shared_instances.hpp).
#include "shared_instances.hpp"

template class cotrack::TrackingNmpc<cotrack::instances::TwoQuadrotors, cotrack::ConstantPosition, 10>;
