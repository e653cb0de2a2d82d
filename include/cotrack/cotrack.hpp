#pragma once
// Umbrella header: everything cotrack offers that needs only Eigen.
// (integrate/cvode.hpp needs SUNDIALS and the cotrack::sundials target; include it yourself.)

#include "cotrack/math/dual.hpp"
#include "cotrack/math/jacobian.hpp"
#include "cotrack/math/quaternion.hpp"
#include "cotrack/math/types.hpp"
