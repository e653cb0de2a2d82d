#pragma once
// CVODE (SUNDIALS) plant integrator for TeamPlant: adaptive BDF with the model's
// exact Jacobian (integrate/cvode.hpp), re-initialised at every call because the
// held input jumps between control periods. Needs the cotrack::sundials target.
//
//   TeamPlant<MyTeam, CvodeAgentIntegrator> plant(team);

#include <utility>

#include "cotrack/integrate/cvode.hpp"
#include "cotrack/sim/team_plant.hpp"

namespace cotrack::sim {

/// CVODE plant integrator for one agent model (tolerances from PlantSettings).
template <DynamicModel M>
class CvodeAgentIntegrator {
 public:
  /// Throws like CvodePlant's constructor (bad tolerances, SUNDIALS set-up failure).
  CvodeAgentIntegrator(M model, const PlantSettings& settings)
      : plant_(std::move(model), settings.cvode_rtol, settings.cvode_atol) {}

  /// x ← x(dt) with u held; false (x unchanged) on any CVODE failure.
  bool integrate(Vec<double, M::nx>& x, const Vec<double, M::nu>& u, double dt) {
    last_status_ = plant_.integrate(x, u, dt);
    return last_status_ == CvodeStatus::kOk;
  }

  /// Status of the last integrate() call.
  CvodeStatus last_status() const { return last_status_; }

  /// Human-readable name for logs.
  static const char* name() { return "cvode"; }

 private:
  CvodePlant<M> plant_;
  CvodeStatus last_status_ = CvodeStatus::kOk;
};

}  // namespace cotrack::sim
