// Specification of model/rotors.hpp and the preset geometries: the tilt-angle
// convention, allocation against the hand-written LAAS quadrotor matrix,
// rotational equivariance, actuation rank (quadrotor 4, tilted hexarotor 6),
// least-norm force allocation, the propeller bounds and input validation.
#include <cotrack/model/presets.hpp>
#include <cotrack/model/rotors.hpp>

#include <Eigen/SVD>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "check.hpp"

using namespace cotrack;

template struct cotrack::Allocation<4>;
template struct cotrack::Allocation<6>;
template cotrack::Allocation<3> cotrack::make_allocation<3>(const std::array<Rotor, 3>&);
template int cotrack::actuation_rank<6>(const Allocation<6>&, double);
template cotrack::Vec<double, 6> cotrack::least_norm_forces<6>(const Allocation<6>&, const Vec<double, 6>&);

namespace {
constexpr double kDeg = std::numbers::pi / 180;

Mat3<double> rot_z(double a) {
  Mat3<double> R;
  R << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return R;
}
}  // namespace

int main() {
  // Tilt convention: rotor on +x. α tilts about the arm (x): axis (0, -sin α, cos α);
  // β tilts about the tangential axis (y), outwards: (sin β, 0, cos β).
  {
    const double a = 20 * kDeg;
    const Vec3<double> ax_alpha = rotor_on_arm(0, 0.3, a, 0, 1, 0).axis();
    CHECK_MATRIX_NEAR(ax_alpha, Vec3<double>(0, -std::sin(a), std::cos(a)), 1e-15);
    const Vec3<double> ax_beta = rotor_on_arm(0, 0.3, 0, a, 1, 0).axis();
    CHECK_MATRIX_NEAR(ax_beta, Vec3<double>(std::sin(a), 0, std::cos(a)), 1e-15);
    // Same tilts on the +y arm: β still leans outwards (+y), α towards -tangential (+x).
    const Vec3<double> ay_beta = rotor_on_arm(std::numbers::pi / 2, 0.3, 0, a, 1, 0).axis();
    CHECK_MATRIX_NEAR(ay_beta, Vec3<double>(0, std::sin(a), std::cos(a)), 1e-15);
    const Vec3<double> ay_alpha = rotor_on_arm(std::numbers::pi / 2, 0.3, a, 0, 1, 0).axis();
    CHECK_MATRIX_NEAR(ay_alpha, Vec3<double>(std::sin(a), 0, std::cos(a)), 1e-15);
    // A rotor on the body z axis has azimuth 0 and an untilted axis e_z.
    Rotor centre;
    centre.position = Vec3<double>(0, 0, 0.1);
    CHECK_NEAR(centre.azimuth(), 0.0, 0.0);
    CHECK_MATRIX_NEAR(centre.axis(), Vec3<double>(0, 0, 1), 0.0);
  }

  // Axes are unit vectors for any angles.
  {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ang(-3, 3);
    for (int k = 0; k < 50; ++k) {
      const Rotor r = rotor_on_arm(ang(rng), 0.25, ang(rng), ang(rng), 1, 0.01, 0.05);
      CHECK_NEAR(r.axis().norm(), 1.0, 1e-14);
    }
  }

  // Preset quadrotor against the matrix telekyb3 writes by hand for this vehicle
  // ("+" layout, rotors at +x, +y, -x, -y; yaw row [+k, -k, +k, -k]), per unit γ.
  {
    const Allocation<4> a = make_allocation(presets::thesis_quadrotor_rotors());
    const double d = 0.23, k = 1e-5 / 5.9e-4;
    Mat<double, 3, 4> Gf, Gt;
    Gf << 0, 0, 0, 0,
          0, 0, 0, 0,
          1, 1, 1, 1;
    Gt << 0, d, 0, -d,
          -d, 0, d, 0,
          k, -k, k, -k;
    CHECK_MATRIX_NEAR(a.G_f, Gf, 1e-15);
    CHECK_MATRIX_NEAR(a.G_t, Gt, 1e-15);
    CHECK(actuation_rank(a) == 4);
    // Both call forms give the same matrices.
    const Allocation<4> b = make_allocation<4>(presets::thesis_quadrotor_rotors());
    CHECK_MATRIX_NEAR(b.wrench_matrix(), a.wrench_matrix(), 0.0);
  }

  // Equivariance: turning every rotor about body z by φ turns G_f and G_t by R_z(φ).
  {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    std::array<Rotor, 5> rotors, turned;
    const double phi = 0.7;
    for (std::size_t i = 0; i < rotors.size(); ++i) {
      rotors[i] = rotor_on_arm(2.0 * u(rng), 0.2 + 0.1 * u(rng), 0.5 * u(rng), 0.5 * u(rng),
                               i % 2 ? 1 : -1, 0.02, 0.05 * u(rng));
      turned[i] = rotors[i];
      turned[i].position = rot_z(phi) * rotors[i].position;
    }
    const Allocation<5> a = make_allocation(rotors), b = make_allocation(turned);
    const Mat<double, 3, 5> Gf_rot = rot_z(phi) * a.G_f, Gt_rot = rot_z(phi) * a.G_t;
    CHECK_MATRIX_NEAR(b.G_f, Gf_rot, 1e-14);
    CHECK_MATRIX_NEAR(b.G_t, Gt_rot, 1e-14);
  }

  // Reaction torque: a lone rotor at the origin gives τ = spin (c_τ/c_f) γ z_i only.
  {
    std::array<Rotor, 1> one{};
    one[0].alpha = 0.3;
    one[0].spin = -1;
    one[0].drag_to_thrust = 0.02;
    const Allocation<1> a = make_allocation(one);
    const Vec3<double> expected = -0.02 * one[0].axis();
    CHECK_MATRIX_NEAR(a.G_t.col(0), expected, 1e-16);
  }

  // Tilted hexarotor: fully actuated; equal forces give pure vertical thrust
  // 6 cos 20° per newton and no torque; the same hexarotor untilted has rank 4.
  {
    const Allocation<6> a = make_allocation(presets::tilted_hexarotor_rotors());
    CHECK(actuation_rank(a) == 6);
    const Vec<double, 6> ones = Vec<double, 6>::Ones();
    CHECK_MATRIX_NEAR(a.G_f * ones, Vec3<double>(0, 0, 6 * std::cos(20 * kDeg)), 1e-14);
    CHECK_MATRIX_NEAR(a.G_t * ones, Vec3<double>::Zero(), 1e-14);
    std::array<Rotor, 6> flat = presets::tilted_hexarotor_rotors();
    for (Rotor& r : flat) r.alpha = 0;
    CHECK(actuation_rank(make_allocation(flat)) == 4);
  }

  // Least-norm allocation: attainable wrenches are met exactly (hexarotor, any
  // wrench; quadrotor, thrust and torques); a lateral force is not attainable
  // for the quadrotor, so its least-squares answer leaves a residual.
  {
    const Allocation<6> hex = make_allocation(presets::tilted_hexarotor_rotors());
    Vec<double, 6> w;
    w << 2.0, -1.0, 20.0, 0.1, -0.2, 0.05;
    CHECK_MATRIX_NEAR(hex.wrench_matrix() * least_norm_forces(hex, w), w, 1e-12);

    const Allocation<4> quad = make_allocation(presets::thesis_quadrotor_rotors());
    Vec<double, 6> wq;
    wq << 0, 0, 13.0, 0.1, -0.2, 0.01;
    const Vec<double, 4> g = least_norm_forces(quad, wq);
    CHECK_MATRIX_NEAR(quad.wrench_matrix() * g, wq, 1e-12);
    // W has full column rank 4, so this γ is the unique exact solution.
    const Eigen::JacobiSVD<Mat<double, 6, 4>> svd(quad.wrench_matrix());
    CHECK(svd.singularValues()(3) > 1e-3);
    Vec<double, 6> lateral = wq;
    lateral(0) = 3.0;
    const Vec<double, 4> gl = least_norm_forces(quad, lateral);
    CHECK_NEAR((quad.wrench_matrix() * gl - lateral).norm(), 3.0, 1e-12);
  }

  // Propeller bounds of the presets (presets.hpp table).
  {
    const PropellerModel q = presets::thesis_quadrotor_propeller();
    CHECK_NEAR(q.force_min(), 5.9e-4 * 256, 1e-15);
    CHECK_NEAR(q.force_max(), 5.9, 1e-12);
    CHECK_NEAR(q.force_rate_max(), 47.2, 1e-12);
    CHECK_NEAR(q.drag_to_thrust(), 1e-5 / 5.9e-4, 1e-15);
    const PropellerModel h = presets::tilted_hexarotor_propeller();
    CHECK_NEAR(h.force_max(), 13.0, 1e-12);
    CHECK_NEAR(h.force_rate_max(), 104.0, 1e-12);
  }

  // Validation.
  {
    std::array<Rotor, 4> r = presets::thesis_quadrotor_rotors();
    CHECK(validate(r) == RotorStatus::ok);
    r[2].spin = 0;
    CHECK(validate(r) == RotorStatus::invalid_spin);
    r = presets::thesis_quadrotor_rotors();
    r[1].alpha = std::numeric_limits<double>::quiet_NaN();
    CHECK(validate(r) == RotorStatus::non_finite);
    r = presets::thesis_quadrotor_rotors();
    r[3].drag_to_thrust = -0.01;
    CHECK(validate(r) == RotorStatus::negative_drag_to_thrust);
    CHECK(std::string(to_string(RotorStatus::invalid_spin)).find("spin") != std::string::npos);
    Allocation<2> zero;
    CHECK(actuation_rank(zero) == 0);
  }

  return cotrack_test::report("rotors");
}
