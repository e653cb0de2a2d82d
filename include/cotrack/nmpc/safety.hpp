#pragma once
// The tracking NMPC's safety layer: what input is refused (validation), how
// every command is held within the rotor limits (clipping), and what is flown
// when no new plan is (the fallback). The NMPC decides when; this decides what.

#include <algorithm>
#include <cmath>

#include "cotrack/math/fixed_cholesky.hpp"
#include "cotrack/nmpc/status.hpp"
#include "cotrack/ocp/tracking/force_rows.hpp"

namespace cotrack {

/// Checks a control step's input and normalises its quaternions in place:
/// InvalidTarget if the stored target prediction was refused, InvalidState for
/// a non-finite team state or a quaternion whose norm is off 1 by more than
/// `quaternion_tolerance`, InvalidCovariance for a P0 that is non-finite,
/// asymmetric or not positive definite; else Ok.
template <class TeamT, int dim>
NmpcStatus validate_input(bool target_valid, Vec<double, TeamT::nx>& x0, const Mat<double, dim, dim>& P0,
                          double quaternion_tolerance) {
  if (!target_valid) return NmpcStatus::InvalidTarget;
  if (!x0.allFinite()) return NmpcStatus::InvalidState;
  bool quaternions_ok = true;
  TeamT::for_each_agent([&](auto I) {
    using A = typename TeamT::template Agent<decltype(I)::value>;
    auto q = x0.template segment<4>(TeamT::template x_offset<I> + A::iq);
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) <= quaternion_tolerance)) quaternions_ok = false;
    else q /= norm;
  });
  if (!quaternions_ok) return NmpcStatus::InvalidState;
  if (!P0.allFinite()) return NmpcStatus::InvalidCovariance;
  const double scale = P0.cwiseAbs().maxCoeff();
  if (!((P0 - P0.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * std::max(scale, 1e-300)))
    return NmpcStatus::InvalidCovariance;
  if (!is_positive_definite(P0)) return NmpcStatus::InvalidCovariance;
  return NmpcStatus::Ok;
}

/// The commands sent to the rotors: rates u_0 = γ̇ [N/s] and the forces to apply
/// over the next control period τ, γ_0 + τ u_0 [N], both always within bounds.
template <class TeamT>
class RotorCommand {
 public:
  using State = Vec<double, TeamT::nx>;
  using Input = Vec<double, TeamT::nu>;

  /// Commands for `team`, updated every control period τ [s].
  RotorCommand(const TeamT& team, double tau) : limits_(team), tau_(tau) {
    rate_.setZero();
    force_.setZero();
  }

  /// Sets the commands from the rates u0 at the measured state x0, clipped: the
  /// force first, then the rate that reaches it, so that force = γ0 + τ·rate
  /// whenever γ0 is within its bounds; only a γ0 outside them by more than
  /// τ·rate_max leaves the (bounded) force unreachable. A non-finite γ0 is
  /// taken as hover.
  void set(const State& x0, const Input& u0) {
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<decltype(I)::value>;
      constexpr int au = A::nu;
      constexpr int off = TeamT::template u_offset<I>;
      const auto lim = [&](const Input& v) { return v.template segment<au>(off); };
      Vec<double, au> gamma = x0.template segment<au>(TeamT::template x_offset<I> + A::ig);
      if (!gamma.allFinite()) gamma = lim(limits_.hover);
      const Vec<double, au> rate = u0.template segment<au>(off).cwiseMax(lim(limits_.rate_min)).cwiseMin(lim(limits_.rate_max));
      const Vec<double, au> force =
          (gamma + tau_ * rate).cwiseMax(lim(limits_.gamma_min)).cwiseMin(lim(limits_.gamma_max));
      rate_.template segment<au>(off) =
          ((force - gamma) / tau_).cwiseMax(lim(limits_.rate_min)).cwiseMin(lim(limits_.rate_max));
      force_.template segment<au>(off) = force;
    });
  }

  /// The fallback when no new plan is to be flown: the stored plan's first
  /// input (the plan shifted by the periods since it was made) if there is a
  /// finite one, else the rates that move the rotor forces towards hover; both
  /// clipped by set(). Returns which one it took.
  InputSource fall_back(const State& x0, bool plan_exists, const Input& plan_u0) {
    if (plan_exists && plan_u0.allFinite()) {
      set(x0, plan_u0);
      return InputSource::ShiftedPlan;
    }
    Input u = Input::Zero();
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<decltype(I)::value>;
      constexpr int off = TeamT::template u_offset<I>;
      const Vec<double, A::nu> gamma = x0.template segment<A::nu>(TeamT::template x_offset<I> + A::ig);
      if (gamma.allFinite())
        u.template segment<A::nu>(off) = (limits_.hover.template segment<A::nu>(off) - gamma) / tau_;
    });
    set(x0, u);
    return InputSource::Hover;
  }

  /// u_0 = γ̇ for every agent (stacked like TeamT) [N/s].
  const Input& rate() const { return rate_; }
  /// γ_0 + τ u_0 clipped to [γ_min, γ_max] [N].
  const Input& force() const { return force_; }

 private:
  tracking::RotorLimits<TeamT> limits_;
  double tau_;
  Input rate_, force_;
};

}  // namespace cotrack
