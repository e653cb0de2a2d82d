// TrackingNmpc<FourQuadrotors, ConstantPosition, 20>, compiled once (shared_instances.hpp).
#include "shared_instances.hpp"

template class cotrack::TrackingNmpc<cotrack::instances::FourQuadrotors, cotrack::ConstantPosition, 20>;
