#pragma once
// The simulated "real" team: every agent's full state integrated over one
// period with its rotor-force rates u = γ̇ held (zero-order hold, as the NMPC
// assumes), the attitude quaternion renormalised afterwards (the models do not
// keep it unit), and scheduled disturbances applied to the state.
//
// The integrator is a template parameter taking one agent model:
//   Rk4AgentIntegrator   fixed-step RK4 with `rk4_substeps` sub-steps per call
//   CvodeAgentIntegrator adaptive CVODE BDF (sim/cvode_agent_integrator.hpp,
//                        needs SUNDIALS and the cotrack::sundials target)
// Both expose  bool integrate(Vec<nx>& x, const Vec<nu>& u, double dt)  which
// leaves x unchanged and returns false on failure.

#include <cmath>
#include <tuple>
#include <utility>

#include "cotrack/integrate/rk4.hpp"
#include "cotrack/ocp/team.hpp"
#include "cotrack/sim/disturbance.hpp"

namespace cotrack::sim {

/// Settings of a team plant's integrators (each integrator reads what it needs).
struct PlantSettings {
  int rk4_substeps = 10;     ///< RK4 steps per integrate() call (Rk4AgentIntegrator), ≥ 1
  double cvode_rtol = 1e-8;  ///< CVODE relative tolerance (CvodeAgentIntegrator)
  double cvode_atol = 1e-10; ///< CVODE absolute tolerance (CvodeAgentIntegrator)
};

/// Fixed-step RK4 plant integrator for one agent model.
template <DynamicModel M>
class Rk4AgentIntegrator {
 public:
  /// Throws std::invalid_argument if settings.rk4_substeps < 1.
  Rk4AgentIntegrator(M model, const PlantSettings& settings) : rk4_(std::move(model), settings.rk4_substeps) {}

  /// x ← x(dt) with u held; false (x unchanged) if the result is not finite.
  bool integrate(Vec<double, M::nx>& x, const Vec<double, M::nu>& u, double dt) {
    const Vec<double, M::nx> next = rk4_.step(x, u, dt);
    if (!next.allFinite()) return false;
    x = next;
    return true;
  }

  /// Human-readable name for logs.
  static const char* name() { return "rk4"; }

 private:
  Rk4<M> rk4_;
};

/// Outcome of TeamPlant::advance.
enum class PlantStatus {
  Ok,
  IntegrationFailed,  ///< an agent's integrator failed; that agent's state is unchanged
  InvalidInput        ///< non-finite input or dt ≤ 0: nothing changed
};

/// Name of a PlantStatus for logs.
inline const char* to_string(PlantStatus s) {
  switch (s) {
    case PlantStatus::Ok: return "ok";
    case PlantStatus::IntegrationFailed: return "integration_failed";
    case PlantStatus::InvalidInput: return "invalid_input";
  }
  return "unknown";
}

/// Every agent of a TeamT (ocp/team.hpp) integrated by Integrator<Agent<i>>.
template <class TeamT, template <class> class Integrator = Rk4AgentIntegrator>
class TeamPlant {
 public:
  static constexpr int nx = TeamT::nx;
  static constexpr int nu = TeamT::nu;
  using State = Vec<double, nx>;
  using Input = Vec<double, nu>;

  /// One integrator per agent, built from the team's agent models.
  TeamPlant(const TeamT& team, const PlantSettings& settings = {})
      : team_(team), integrators_(make_integrators(team, settings, std::make_integer_sequence<int, TeamT::size>{})) {}

  /// x ← x(t + dt) for the stacked team state with the stacked input u held,
  /// then every attitude renormalised.
  PlantStatus advance(State& x, const Input& u, double dt) {
    if (!u.allFinite() || !(dt > 0) || !std::isfinite(dt)) return PlantStatus::InvalidInput;
    PlantStatus status = PlantStatus::Ok;
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      Vec<double, A::nx> xa = x.template segment<A::nx>(TeamT::template x_offset<I>);
      const Vec<double, A::nu> ua = u.template segment<A::nu>(TeamT::template u_offset<I>);
      if (!std::get<I>(integrators_).integrate(xa, ua, dt)) {
        status = PlantStatus::IntegrationFailed;
        return;
      }
      const double n = xa.template segment<4>(A::iq).norm();
      if (n > 0) xa.template segment<4>(A::iq) /= n;
      x.template segment<A::nx>(TeamT::template x_offset<I>) = xa;
    });
    return status;
  }

  /// Applies a disturbance to agent d.agent of the stacked state x; false if
  /// the agent index is out of range.
  bool apply(const Disturbance& d, State& x) const {
    if (d.agent < 0 || d.agent >= TeamT::size) return false;
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      if (I != d.agent) return;
      constexpr int off = TeamT::template x_offset<I>;
      switch (d.kind) {
        case DisturbanceKind::PositionStep: x.template segment<3>(off + A::ip) += d.vector; break;
        case DisturbanceKind::ForceImpulse:
          x.template segment<3>(off + A::iv) += d.vector / team_.template agent<I>().params.mass;
          break;
      }
    });
    return true;
  }

  /// The simulated team (agent parameters and cameras).
  const TeamT& team() const { return team_; }

 private:
  template <int... I>
  static auto make_integrators(const TeamT& team, const PlantSettings& s, std::integer_sequence<int, I...>) {
    return std::tuple<Integrator<typename TeamT::template Agent<I>>...>(
        Integrator<typename TeamT::template Agent<I>>(team.template agent<I>(), s)...);
  }

  template <int... I>
  static auto integrator_tuple(std::integer_sequence<int, I...>)
      -> std::tuple<Integrator<typename TeamT::template Agent<I>>...>;

  TeamT team_;
  decltype(integrator_tuple(std::make_integer_sequence<int, TeamT::size>{})) integrators_;
};

}  // namespace cotrack::sim
