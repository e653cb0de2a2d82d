#pragma once
// Umbrella header: everything cotrack offers that needs only Eigen.
// integrate/cvode.hpp needs SUNDIALS and the cotrack::sundials target; include it
// yourself. Include the individual headers instead to keep compile times short.

#include "cotrack/estimate/disturbance_observer.hpp"
#include "cotrack/estimate/intermittent_kf.hpp"
#include "cotrack/estimate/kalman_bucy.hpp"
#include "cotrack/integrate/rk4.hpp"
#include "cotrack/math/dual.hpp"
#include "cotrack/math/jacobian.hpp"
#include "cotrack/math/quaternion.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/model/camera.hpp"
#include "cotrack/model/concepts.hpp"
#include "cotrack/model/multirotor.hpp"
#include "cotrack/model/presets.hpp"
#include "cotrack/model/rotors.hpp"
#include "cotrack/model/target.hpp"
#include "cotrack/nmpc/tracking_nmpc.hpp"
#include "cotrack/ocp/costs.hpp"
#include "cotrack/ocp/team.hpp"
#include "cotrack/solve/active_set_qp.hpp"
#include "cotrack/solve/qp_io.hpp"
