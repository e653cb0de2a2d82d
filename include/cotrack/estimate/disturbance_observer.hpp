#pragma once
// Disturbance observer for offset-free MPC. The NMPC's model of each agent
// leaves out what the plant adds: wind, a mass or thrust error, unequal
// rotors. Under a constant error of that kind the closed loop settles where the
// model's plan and the plant's drift balance, off its reference and, beside an
// obstacle, closer than the plan says. Modelling the error as constant
// accelerations d (linear, world frame) and α (angular, body frame) that the
// model adds to v̇ and ω̇ (MultirotorParams::acceleration_offset,
// angular_acceleration_offset), this observer estimates them from what the model
// mispredicts over each control period:
//
//   x̂⁺ = RK4 of the model with (d̂, α̂) from the state fed back a period ago, under
//        the rate command applied since;
//   d̂ ← d̂ + (τ / T_d) (v - v̂⁺) / τ,   α̂ ← α̂ + (τ / T_d) (ω - ω̂⁺) / τ,
//
// τ the period and T_d the observer's time constant, each estimate capped in
// norm. A constant disturbance is then estimated without bias; measurement noise
// on v enters at about σ_v / τ · √(τ / 2T_d). The NMPC plans with the estimate
// (TrackingNmpc::set_disturbance), which removes the steady-state offset.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cmath>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "cotrack/integrate/rk4.hpp"
#include "cotrack/math/types.hpp"

namespace cotrack {

namespace detail {
/// std::tuple of an Rk4 per agent of TeamT.
template <class TeamT, class Indices>
struct AgentIntegrators;
template <class TeamT, int... I>
struct AgentIntegrators<TeamT, std::integer_sequence<int, I...>> {
  using type = std::tuple<Rk4<typename TeamT::template Agent<I>>...>;
};
}  // namespace detail

/// Settings of a DisturbanceObserver.
struct DisturbanceObserverSettings {
  /// T_d [s]: a constant disturbance is taken in with this time constant.
  /// Longer filters the state noise more and follows changes more slowly.
  double time_constant = 1.0;
  double max_linear = 3.0;    ///< cap on ‖d̂‖ [m/s²]
  double max_angular = 20.0;  ///< cap on ‖α̂‖ [rad/s²]

  /// nullptr when valid, else what is wrong.
  const char* validate() const {
    if (!(time_constant > 0) || !std::isfinite(time_constant)) return "disturbance observer time_constant must be > 0";
    if (!(max_linear >= 0) || !std::isfinite(max_linear)) return "disturbance observer max_linear must be >= 0";
    if (!(max_angular >= 0) || !std::isfinite(max_angular)) return "disturbance observer max_angular must be >= 0";
    return nullptr;
  }
};

/// Per agent of a team, the constant accelerations by which the plant departs
/// from the model (file comment). Allocation-free and noexcept after
/// construction.
template <class TeamT>
class DisturbanceObserver {
 public:
  static constexpr int K = TeamT::size;
  using State = Vec<double, TeamT::nx>;
  using Input = Vec<double, TeamT::nu>;

  /// Observes the agents of `team` (the NMPC's model: TrackingNmpc::team()),
  /// estimates zero. Throws std::invalid_argument for invalid settings.
  explicit DisturbanceObserver(const TeamT& team, const DisturbanceObserverSettings& settings = {})
      : settings_(settings),
        integrators_(make_integrators(team, std::make_integer_sequence<int, K>{})) {
    if (const char* error = settings.validate()) throw std::invalid_argument(error);
    reset();
  }

  /// One update: x_prev is the team state fed back a period ago, u the rate
  /// command applied since (dγ/dt, stacked like TeamT [N/s]), x the state fed
  /// back now, period the time between them [s]. False, and nothing changed, if
  /// an input is not finite or the period not positive (a rejected state, say).
  bool update(const State& x_prev, const Input& u, const State& x, double period) noexcept {
    if (!(period > 0) || !std::isfinite(period) || !x_prev.allFinite() || !u.allFinite() || !x.allFinite())
      return false;
    const double gain = std::min(1.0, period / settings_.time_constant);
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      constexpr int xo = TeamT::template x_offset<I>, uo = TeamT::template u_offset<I>;
      auto& rk4 = std::get<I>(integrators_);
      Vec3<double>& d = linear_[I];
      Vec3<double>& alpha = angular_[I];
      rk4.model.params.acceleration_offset = d;
      rk4.model.params.angular_acceleration_offset = alpha;
      const Vec<double, A::nx> predicted =
          rk4.step(x_prev.template segment<A::nx>(xo), u.template segment<A::nu>(uo), period);
      const Vec3<double> dv = x.template segment<3>(xo + A::iv) - predicted.template segment<3>(A::iv);
      const Vec3<double> dw = x.template segment<3>(xo + A::iw) - predicted.template segment<3>(A::iw);
      d = capped(d + (gain / period) * dv, settings_.max_linear);
      alpha = capped(alpha + (gain / period) * dw, settings_.max_angular);
    });
    return true;
  }

  /// Estimated linear disturbance of agent `agent`, d̂ (world frame [m/s²]).
  const Vec3<double>& linear(int agent) const { return linear_[static_cast<std::size_t>(agent)]; }
  /// Estimated angular disturbance of agent `agent`, α̂ (body frame [rad/s²]).
  const Vec3<double>& angular(int agent) const { return angular_[static_cast<std::size_t>(agent)]; }

  /// Hands every agent's estimate to `nmpc` (TrackingNmpc::set_disturbance).
  /// False if the NMPC refused one.
  template <class Nmpc>
  bool apply_to(Nmpc& nmpc) const noexcept {
    bool ok = true;
    for (int i = 0; i < K; ++i) ok = nmpc.set_disturbance(i, linear(i), angular(i)) && ok;
    return ok;
  }

  /// Estimates back to zero.
  void reset() noexcept {
    linear_.fill(Vec3<double>::Zero());
    angular_.fill(Vec3<double>::Zero());
  }

  /// Settings in force.
  const DisturbanceObserverSettings& settings() const { return settings_; }

 private:
  using Integrators = typename detail::AgentIntegrators<TeamT, std::make_integer_sequence<int, K>>::type;

  template <int... I>
  static Integrators make_integrators(const TeamT& team, std::integer_sequence<int, I...>) {
    return Integrators(Rk4<typename TeamT::template Agent<I>>(team.template agent<I>())...);
  }
  static Vec3<double> capped(const Vec3<double>& v, double limit) {
    const double n = v.norm();
    return n > limit ? Vec3<double>(v * (limit / n)) : v;
  }

  DisturbanceObserverSettings settings_;
  Integrators integrators_;
  std::array<Vec3<double>, K> linear_{};
  std::array<Vec3<double>, K> angular_{};
};

}  // namespace cotrack
