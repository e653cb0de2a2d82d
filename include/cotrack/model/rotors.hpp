#pragma once
// Rotor geometry of a generically-tilted multirotor (GTM, Michieletto et al.)
// and the allocation matrices G_f, G_t of thesis eq. 4.5 built from it.
//
// Frames: body frame B (any right-handed frame fixed to the vehicle, origin at
// the centre of mass; for the presets x forward, z up). Units SI; rotor forces
// γ_i in N.
//
// Thrust-axis convention (the one of LAAS's GTM code and of Michieletto et al.):
// a rotor at body position r = (x, y, z) has azimuth ψ = atan2(y, x) (ψ = 0 for a
// rotor on the z axis) and unit thrust axis
//
//     z_i = R_z(ψ) R_x(α) R_y(β) e_z
//         = R_z(ψ) (sin β, -sin α cos β, cos α cos β)ᵀ,
//
// so α tilts the axis about the rotor's arm (the radial direction; α > 0 leans
// it towards -tangential, i.e. clockwise seen from above) and β tilts it
// about the tangential direction (β > 0 leans it outwards along the arm).
// α = β = 0 is a rotor thrusting along body +z.
//
// Rotor i contributes, per newton of rotor force γ_i,
//     force   G_f[:, i] = z_i                                 [N / N]
//     torque  G_t[:, i] = r_i × z_i + spin_i (c_τ / c_f) z_i   [N m / N]
// where spin_i = +1 means the reaction (drag) torque on the body points along
// +z_i, which is the case for a propeller turning CLOCKWISE seen from above
// (looking down -z_i); spin_i = -1 is a counter-clockwise propeller.

#include <array>
#include <cmath>
#include <cstddef>

#include "cotrack/math/small_svd.hpp"
#include "cotrack/math/types.hpp"

namespace cotrack {

/// One rotor of a GTM: where it sits, where it pushes, and how it twists.
struct Rotor {
  Vec3<double> position{Vec3<double>::Zero()};  ///< rotor centre r_i in the body frame [m]
  double alpha = 0;                             ///< tilt about the arm (radial axis) [rad]; see file comment
  double beta = 0;                              ///< tilt about the tangential axis [rad]; see file comment
  int spin = 1;                                 ///< +1: reaction torque along +z_i (propeller turns CW seen from above); -1: CCW
  double drag_to_thrust = 0;                    ///< c_τ / c_f: reaction torque per unit rotor force [m]

  /// Azimuth ψ = atan2(y, x) of the rotor position [rad] (0 on the body z axis).
  double azimuth() const {
    return (position(0) == 0 && position(1) == 0) ? 0.0 : std::atan2(position(1), position(0));
  }

  /// Unit thrust axis z_i = R_z(ψ) R_x(α) R_y(β) e_z in the body frame.
  Vec3<double> axis() const {
    const double psi = azimuth();
    const double cp = std::cos(psi), sp = std::sin(psi);
    const double ca = std::cos(alpha), sa = std::sin(alpha);
    const double cb = std::cos(beta), sb = std::sin(beta);
    const Vec3<double> local(sb, -sa * cb, ca * cb);  // R_x(α) R_y(β) e_z
    return Vec3<double>(cp * local(0) - sp * local(1), sp * local(0) + cp * local(1), local(2));
  }
};

/// A rotor at the end of a horizontal arm: position ℓ (cos ψ, sin ψ, 0) + height e_z.
inline Rotor rotor_on_arm(double azimuth, double arm_length, double alpha, double beta, int spin,
                          double drag_to_thrust, double height = 0) {
  Rotor r;
  r.position = Vec3<double>(arm_length * std::cos(azimuth), arm_length * std::sin(azimuth), height);
  r.alpha = alpha;
  r.beta = beta;
  r.spin = spin;
  r.drag_to_thrust = drag_to_thrust;
  return r;
}

/// Body-frame force and torque per unit rotor force: F_B = G_f γ [N], τ_B = G_t γ [N m].
template <int NR>
struct Allocation {
  Mat<double, 3, NR> G_f{Mat<double, 3, NR>::Zero()};
  Mat<double, 3, NR> G_t{Mat<double, 3, NR>::Zero()};

  /// The stacked wrench map W = [G_f; G_t] (6 x NR).
  Mat<double, 6, NR> wrench_matrix() const {
    Mat<double, 6, NR> W;
    W.template topRows<3>() = G_f;
    W.template bottomRows<3>() = G_t;
    return W;
  }
};

/// G_f, G_t of eq. 4.5 from rotor geometry (see the file comment for the formula).
/// Works with deduction (`make_allocation(rotors)`) and with `make_allocation<4>(rotors)`.
template <std::size_t N>
Allocation<static_cast<int>(N)> make_allocation(const std::array<Rotor, N>& rotors) {
  Allocation<static_cast<int>(N)> a;
  for (int i = 0; i < static_cast<int>(N); ++i) {
    const Rotor& r = rotors[static_cast<std::size_t>(i)];
    const Vec3<double> z = r.axis();
    a.G_f.col(i) = z;
    a.G_t.col(i) = cross<double>(r.position, z) + (r.spin * r.drag_to_thrust) * z;
  }
  return a;
}

/// What is wrong with a rotor set, if anything.
enum class RotorStatus { ok, non_finite, invalid_spin, negative_drag_to_thrust };

/// Human-readable name of a RotorStatus.
inline const char* to_string(RotorStatus s) {
  switch (s) {
    case RotorStatus::ok: return "ok";
    case RotorStatus::non_finite: return "non-finite rotor position, angle or drag ratio";
    case RotorStatus::invalid_spin: return "rotor spin must be +1 or -1";
    case RotorStatus::negative_drag_to_thrust: return "rotor drag_to_thrust must be >= 0";
  }
  return "unknown";
}

/// Checks every rotor once, at setup.
template <std::size_t N>
RotorStatus validate(const std::array<Rotor, N>& rotors) {
  for (const Rotor& r : rotors) {
    if (!r.position.allFinite() || !std::isfinite(r.alpha) || !std::isfinite(r.beta) ||
        !std::isfinite(r.drag_to_thrust))
      return RotorStatus::non_finite;
    if (r.spin != 1 && r.spin != -1) return RotorStatus::invalid_spin;
    if (r.drag_to_thrust < 0) return RotorStatus::negative_drag_to_thrust;
  }
  return RotorStatus::ok;
}

/// Rank of W = [G_f; G_t]: 6 means fully actuated (force and torque independent),
/// 4 is a collinear-rotor quadrotor/hexarotor. Singular values below
/// tol · σ_max count as zero. Setup-time helper (SVD, math/small_svd.hpp).
template <int NR>
int actuation_rank(const Allocation<NR>& a, double tol = 1e-9) {
  const Mat<double, 6, NR> W = a.wrench_matrix();
  return small_svd(W.data(), 6, NR, 6).rank(tol);
}

/// Singular values of W at or below this fraction of the largest are taken as
/// zero by least_norm_forces (a planar hexarotor's two zero ones come out of the
/// SVD at about 1e-16 of the largest).
inline constexpr double kLeastNormTolerance = 1e-12;

/// Least-norm rotor forces γ = W⁺ w for a body wrench w = [F_B; τ_B] [N; N m]
/// (the least-squares solution if w is not attainable). No bounds applied.
/// Setup-time helper (SVD), e.g. for hover forces or a feasibility check.
template <int NR>
Vec<double, NR> least_norm_forces(const Allocation<NR>& a, const Vec<double, 6>& wrench) {
  const Mat<double, 6, NR> W = a.wrench_matrix();
  Vec<double, NR> gamma;
  small_svd(W.data(), 6, NR, 6).solve(wrench.data(), gamma.data(), kLeastNormTolerance);
  return gamma;
}

/// Quadratic propeller model γ = c_f ω², reaction torque c_τ ω², with speed and
/// acceleration limits; turns motor data into the force and force-rate bounds
/// of MultirotorParams. ω is in the unit c_f was identified with (LAAS/telekyb3
/// uses Hz, i.e. revolutions per second).
struct PropellerModel {
  double c_f = 0;               ///< thrust coefficient [N / unit²]
  double c_tau = 0;             ///< drag-torque coefficient [N m / unit²]
  double speed_min = 0;         ///< lowest commanded speed ω_min [unit]
  double speed_max = 0;         ///< highest speed ω_max [unit]
  double acceleration_max = 0;  ///< |dω/dt| limit [unit / s]

  /// c_τ / c_f [m]: Rotor::drag_to_thrust.
  double drag_to_thrust() const { return c_tau / c_f; }
  /// γ_min = c_f ω_min² [N].
  double force_min() const { return c_f * speed_min * speed_min; }
  /// γ_max = c_f ω_max² [N].
  double force_max() const { return c_f * speed_max * speed_max; }
  /// |dγ/dt| = 2 c_f ω |dω/dt| ≤ 2 c_f ω_max ω̇_max [N/s]: the bound at top speed,
  /// optimistic at lower speeds (a constant bound keeps it a simple QP bound).
  double force_rate_max() const { return 2 * c_f * speed_max * acceleration_max; }
};

}  // namespace cotrack
