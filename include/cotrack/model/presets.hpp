#pragma once
// Ready-made vehicles: the quadrotor of the thesis (table 5.2) and a fully
// actuated tilted hexarotor, plus make_multirotor_params() to build your own
// from rotor geometry and a propeller model.
//
// Both presets follow the LAAS/telekyb3 GTM conventions the thesis ran on
// (rotor i at azimuth 2πi/n from body +x, counter-clockwise; rotor 0 turns
// clockwise seen from above, then alternating; propeller speeds in Hz).
//
// | quantity                  | thesis_quadrotor            | tilted_hexarotor             |
// |---------------------------|-----------------------------|------------------------------|
// | mass m                    | 1.39 kg (table 5.2)         | 2.3 kg (LAAS Tilt-Hex base)  |
// | inertia J                 | diag(.015,.015,.007) (5.2)  | diag(.04375,.04375,.08672) * |
// | arm length                | 0.23 m (table 5.2)          | 0.39 m                       |
// | tilt α (about the arm)    | 0                           | -20°, +20°, ... alternating  |
// | c_f (γ = c_f ω², ω in Hz) | 5.9e-4 N/Hz² (table 5.2)    | 1.3e-3 N/Hz²                 |
// | c_τ                       | 1e-5 N m/Hz² (table 5.2)    | 1.996e-5 N m/Hz²             |
// | c_τ / c_f                 | 0.016949 m                  | 0.015354 m                   |
// | speed ω                   | 16 .. 100 Hz (assumed †)    | 16 .. 100 Hz (assumed †)     |
// | |dω/dt|                   | 400 Hz/s (assumed ‡)        | 400 Hz/s (assumed ‡)         |
// | γ bounds                  | 0.151 .. 5.9 N              | 0.333 .. 13.0 N              |
// | u = dγ/dt bounds          | ±47.2 N/s                   | ±104 N/s                     |
// | level hover γ             | 3.409 N each (58 % of max)  | 4.002 N each (31 % of max)   |
//
// * J of the hexarotor from the cuboid-plus-ring estimate of LAAS's nhfc
//   (body 0.27 m wide, 0.05 m high; six 70 g motors on the 0.39 m arms).
//   Hexarotor geometry and coefficients are those of the LAAS Tilt-Hex as set up
//   in public telekyb3/genom3 scripts (6 rotors, 0.39 m arms, ±20° cant about
//   the arm); they are representative, not an identified vehicle.
// † The speed range is the `wlimit {wmin 16 wmax 100}` (Hz) that telekyb3's
//   quadrotor scripts use in simulation; the thesis gives no limits.
// ‡ Not in the thesis: a typical BLDC/propeller response (about 60 ms from hover
//   speed to full speed). The rate bound is 2 c_f ω_max |dω/dt|_max, the bound
//   at top speed (PropellerModel::force_rate_max).
// Rotor inertias of table 5.2 are not modelled (gyroscopic terms are neglected,
// as in the thesis model).

#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>

#include "cotrack/model/multirotor.hpp"
#include "cotrack/model/rotors.hpp"

namespace cotrack {

/// Parameters from rotor geometry, one propeller model for all rotors, mass and
/// inertia: allocation from make_allocation, γ bounds [c_f ω_min², c_f ω_max²],
/// symmetric rate bounds ±force_rate_max(). The rotors' drag_to_thrust is used
/// as given (set it to propeller.drag_to_thrust()).
template <std::size_t N>
MultirotorParams<static_cast<int>(N)> make_multirotor_params(double mass, const Mat3<double>& inertia,
                                                             const std::array<Rotor, N>& rotors,
                                                             const PropellerModel& propeller) {
  constexpr int NR = static_cast<int>(N);
  MultirotorParams<NR> p;
  p.mass = mass;
  p.inertia = inertia;
  p.allocation = make_allocation(rotors);
  p.gamma_min = Vec<double, NR>::Constant(propeller.force_min());
  p.gamma_max = Vec<double, NR>::Constant(propeller.force_max());
  p.rate_max = Vec<double, NR>::Constant(propeller.force_rate_max());
  p.rate_min = -p.rate_max;
  return p;
}

namespace presets {

/// Propeller of the thesis quadrotor (table 5.2 coefficients; limits assumed, see file comment).
inline PropellerModel thesis_quadrotor_propeller() {
  PropellerModel m;
  m.c_f = 5.9e-4;
  m.c_tau = 1e-5;
  m.speed_min = 16;
  m.speed_max = 100;
  m.acceleration_max = 400;
  return m;
}

/// "+" layout, 0.23 m arms, untilted; rotor 0 on body +x turning clockwise, then alternating.
inline std::array<Rotor, 4> thesis_quadrotor_rotors() {
  const double k = thesis_quadrotor_propeller().drag_to_thrust();
  std::array<Rotor, 4> r;
  for (int i = 0; i < 4; ++i)
    r[static_cast<std::size_t>(i)] = rotor_on_arm(i * std::numbers::pi / 2, 0.23, 0, 0, i % 2 == 0 ? 1 : -1, k);
  return r;
}

/// The quadrotor of thesis table 5.2 (mass 1.39 kg, J = diag(0.015, 0.015, 0.007) kg m²).
inline Multirotor<4> thesis_quadrotor() {
  Mat3<double> J = Mat3<double>::Zero();
  J.diagonal() << 0.015, 0.015, 0.007;
  return Multirotor<4>(make_multirotor_params(1.39, J, thesis_quadrotor_rotors(), thesis_quadrotor_propeller()));
}

/// Propeller of the tilted hexarotor (see file comment for sources and assumptions).
inline PropellerModel tilted_hexarotor_propeller() {
  PropellerModel m;
  m.c_f = 1.3e-3;
  m.c_tau = 1.996e-5;
  m.speed_min = 16;
  m.speed_max = 100;
  m.acceleration_max = 400;
  return m;
}

/// Six rotors on 0.39 m arms, cant α = -20°, +20°, ... about each arm, β = 0;
/// rotor 0 on body +x turning clockwise, then alternating.
inline std::array<Rotor, 6> tilted_hexarotor_rotors() {
  const double k = tilted_hexarotor_propeller().drag_to_thrust();
  const double tilt = 20 * std::numbers::pi / 180;
  std::array<Rotor, 6> r;
  for (int i = 0; i < 6; ++i) {
    const int sign = i % 2 == 0 ? 1 : -1;
    r[static_cast<std::size_t>(i)] = rotor_on_arm(i * std::numbers::pi / 3, 0.39, -sign * tilt, 0, sign, k);
  }
  return r;
}

/// A fully actuated (rank [G_f; G_t] = 6) tilted hexarotor modelled on the LAAS Tilt-Hex.
inline Multirotor<6> tilted_hexarotor() {
  Mat3<double> J = Mat3<double>::Zero();
  J.diagonal() << 0.04375, 0.04375, 0.08672;
  return Multirotor<6>(make_multirotor_params(2.3, J, tilted_hexarotor_rotors(), tilted_hexarotor_propeller()));
}

}  // namespace presets
}  // namespace cotrack
