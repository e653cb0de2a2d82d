// Specification of integrate/rk4.hpp on models written here:
// - on a linear oscillator the step and its sensitivities equal the RK4
//   polynomial I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24 exactly, and the global
//   error against the analytic solution is fourth order (halving h cuts it ~16x);
// - on a torque-driven rigid body (quaternion + body rates, asymmetric full
//   inertia) the sensitivities match central finite differences of the RK4 map,
//   the analytic-Jacobian path equals the AD path, and both equal AD of the
//   whole map (step_generic on Duals);
// - the same on the thesis quadrotor: the analytic path (linearize() and the
//   sparse product) equals the dense AD path, with one substep and with three;
// - substeps chain correctly; an autonomous (nu = 0) model works;
// - the quaternion-norm drift over a 1 s horizon at 50 ms is measured and bounded
//   (RK4 does not renormalise, by design);
// - neither step allocates.
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/math/jacobian.hpp>
#include <cotrack/math/quaternion.hpp>
#include <cotrack/model/presets.hpp>

#include <Eigen/LU>

#include <cmath>
#include <cstdio>
#include <random>

#include "alloc_counter.hpp"
#include "check.hpp"
#include "derivative_check.hpp"

using namespace cotrack;

namespace {

// Damped oscillator ẍ = -w² x - c ẋ + u, state [x, ẋ].
struct Oscillator {
  static constexpr int nx = 2, nu = 1;
  double w = 2.0, c = 0.1;
  Mat<double, 2, 2> A() const { return (Mat<double, 2, 2>() << 0, 1, -w * w, -c).finished(); }
  Mat<double, 2, 1> B() const { return Mat<double, 2, 1>(0, 1); }
  template <class S>
  Vec<S, 2> dynamics(const Vec<S, 2>& x, const Vec<S, 1>& u) const {
    return Vec<S, 2>(x(1), -w * w * x(0) - c * x(1) + u(0));
  }
};

// Autonomous undamped oscillator (nu = 0).
struct FreeOscillator {
  static constexpr int nx = 2, nu = 0;
  double w = 3.0;
  template <class S>
  Vec<S, 2> dynamics(const Vec<S, 2>& x, const Vec<S, 0>&) const {
    return Vec<S, 2>(x(1), -w * w * x(0));
  }
};

// Rigid body: x = [q (w,x,y,z, body to world), ω (body, rad/s)], u = body torque.
// q̇ = ½ q ⊗ [0; ω], J ω̇ = τ - ω × J ω.
struct RigidBody {
  static constexpr int nx = 7, nu = 3;
  Mat3<double> J = (Mat3<double>() << 0.015, 0.001, -0.002, 0.001, 0.02, 0.0005, -0.002, 0.0005, 0.007).finished();
  template <class S>
  Vec<S, 7> dynamics(const Vec<S, 7>& x, const Vec<S, 3>& u) const {
    const Vec4<S> q = x.template head<4>();
    const Vec3<S> w = x.template tail<3>();
    const Mat3<S> Js = J.cast<S>();
    const Vec3<S> rhs = u - cross<S>(w, (Js * w).eval());
    Vec<S, 7> f;
    f.template head<4>() = quat_derivative<S>(q, w);
    f.template tail<3>() = J.inverse().cast<S>() * rhs;
    return f;
  }
};

// The same body with hand-derived Jacobians:
// ∂q̇/∂q = ½ R([0; ω]), ∂q̇/∂ω = ½ L(q)[:, 1:3],
// ∂ω̇/∂ω = J⁻¹ ([Jω]× - [ω]× J), ∂ω̇/∂τ = J⁻¹.
struct RigidBodyAnalytic : RigidBody {
  Linearization<7, 3> linearize(const Vec<double, 7>& x, const Vec<double, 3>& u) const {
    const Vec4<double> q = x.head<4>();
    const Vec3<double> w = x.tail<3>();
    const Mat3<double> Jinv = J.inverse();
    Linearization<7, 3> lin;
    lin.f = dynamics<double>(x, u);
    lin.A.setZero();
    lin.B.setZero();
    const Vec4<double> w4(0, w(0), w(1), w(2));
    lin.A.topLeftCorner<4, 4>() = 0.5 * quat_right_matrix<double>(w4);
    lin.A.topRightCorner<4, 3>() = 0.5 * quat_left_matrix<double>(q).rightCols<3>();
    lin.A.bottomRightCorner<3, 3>() = Jinv * (skew<double>(J * w) - skew<double>(w) * J);
    lin.B.bottomRows<3>() = Jinv;
    return lin;
  }
};

static_assert(DynamicModel<RigidBody> && !AnalyticallyLinearizable<RigidBody>);
static_assert(AnalyticallyLinearizable<RigidBodyAnalytic>);
static_assert(DynamicModel<FreeOscillator>);

// The thesis quadrotor without its analytic linearize(), to force the AD path.
struct QuadrotorAD {
  static constexpr int nx = Multirotor<4>::nx, nu = Multirotor<4>::nu;
  Multirotor<4> quad = presets::thesis_quadrotor();
  template <class S>
  Vec<S, nx> dynamics(const Vec<S, nx>& x, const Vec<S, nu>& u) const {
    return quad.dynamics<S>(x, u);
  }
};
static_assert(!AnalyticallyLinearizable<QuadrotorAD> && AnalyticallyLinearizable<Multirotor<4>>);
static_assert(StructuredJacobian<Multirotor<4>>);

}  // namespace

template class cotrack::Rk4<Oscillator>;
template class cotrack::Rk4<FreeOscillator>;
template class cotrack::Rk4<RigidBody>;
template class cotrack::Rk4<RigidBodyAnalytic>;
template class cotrack::Rk4<QuadrotorAD>;
template class cotrack::Rk4<Multirotor<4>>;

namespace {

// Analytic solution of the undamped oscillator with constant u.
Vec<double, 2> oscillator_exact(double w, double x0, double v0, double u, double t) {
  const double xe = u / (w * w);  // equilibrium
  const double a = x0 - xe, b = v0 / w;
  return Vec<double, 2>(xe + a * std::cos(w * t) + b * std::sin(w * t), -a * w * std::sin(w * t) + b * w * std::cos(w * t));
}

void test_linear_oscillator() {
  const Oscillator m;
  const Mat<double, 2, 2> A = m.A();
  const Mat<double, 2, 1> B = m.B();
  for (int substeps : {1, 3}) {
    const Rk4<Oscillator> rk(m, substeps);
    const double dt = 0.07, h = dt / substeps;
    const Mat<double, 2, 2> hA = h * A;
    const Mat<double, 2, 2> Phi1 = Mat<double, 2, 2>::Identity() + hA + hA * hA / 2 + hA * hA * hA / 6 + hA * hA * hA * hA / 24;
    const Mat<double, 2, 1> Gam1 = h * (Mat<double, 2, 2>::Identity() + hA / 2 + hA * hA / 6 + hA * hA * hA / 24) * B;
    Mat<double, 2, 2> Phi = Mat<double, 2, 2>::Identity();
    Mat<double, 2, 1> Gam = Mat<double, 2, 1>::Zero();
    for (int s = 0; s < substeps; ++s) {
      Gam = Phi1 * Gam + Gam1;
      Phi = Phi1 * Phi;
    }
    const Vec<double, 2> x(0.3, -1.2);
    const Vec<double, 1> u(0.7);
    Mat<double, 2, 2> dx;
    Mat<double, 2, 1> du;
    const Vec<double, 2> xp = rk.step(x, u, dt, dx, du);
    const Vec<double, 2> expected = Phi * x + Gam * u;
    CHECK_MATRIX_NEAR(xp, expected, 1e-15);
    CHECK_MATRIX_NEAR(rk.step(x, u, dt), expected, 1e-15);
    CHECK_MATRIX_NEAR(dx, Phi, 1e-15);
    CHECK_MATRIX_NEAR(du, Gam, 1e-15);
  }

  // Fourth-order global error on the undamped oscillator over 2 s.
  const Oscillator undamped{.w = 2.0, .c = 0.0};
  const Rk4<Oscillator> rk(undamped);
  const double T = 2.0, u = 0.5;
  double errors[4];
  for (int level = 0; level < 4; ++level) {
    const int steps = 20 << level;
    const double h = T / steps;
    Vec<double, 2> x(1.0, 0.0);
    for (int k = 0; k < steps; ++k) x = rk.step(x, Vec<double, 1>(u), h);
    errors[level] = (x - oscillator_exact(2.0, 1.0, 0.0, u, T)).norm();
  }
  for (int level = 1; level < 4; ++level) {
    const double ratio = errors[level - 1] / errors[level];
    std::printf("  oscillator: error %.3e -> %.3e, ratio %.2f\n", errors[level - 1], errors[level], ratio);
    CHECK(ratio > 14.0 && ratio < 18.0);
  }
}

void test_autonomous() {
  const Rk4<FreeOscillator> rk(FreeOscillator{});
  Vec<double, 2> x(1.0, 0.0);
  Mat<double, 2, 2> dx;
  Mat<double, 2, 0> du;
  for (int k = 0; k < 100; ++k) x = rk.step(x, Vec<double, 0>(), 0.01, dx, du);
  CHECK_MATRIX_NEAR(x, oscillator_exact(3.0, 1.0, 0.0, 0.0, 1.0), 2e-7);
  CHECK(du.size() == 0);
}

Vec<double, 7> random_body_state(std::mt19937& rng, double rate) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vec<double, 7> x;
  x.head<4>() = quat_normalized<double>(Vec4<double>(n(rng), n(rng), n(rng), n(rng)));
  x.tail<3>() = rate * Vec3<double>(n(rng), n(rng), n(rng)).normalized();
  return x;
}

void test_rigid_body_sensitivities() {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int substeps : {1, 2}) {
    const Rk4<RigidBody> ad(RigidBody{}, substeps);
    const Rk4<RigidBodyAnalytic> an(RigidBodyAnalytic{}, substeps);
    for (int trial = 0; trial < 10; ++trial) {
      const Vec<double, 7> x = random_body_state(rng, 3.0);
      const Vec<double, 3> u = 0.02 * Vec3<double>(n(rng), n(rng), n(rng));
      const double dt = 0.05;

      // Analytic linearisation of the model agrees with AD.
      const Linearization<7, 3> la = an.linearize(x, u), ld = ad.linearize(x, u);
      CHECK_MATRIX_NEAR(la.A, ld.A, 1e-12);
      CHECK_MATRIX_NEAR(la.B, ld.B, 1e-12);
      CHECK_MATRIX_NEAR(la.f, ld.f, 1e-14);

      Mat<double, 7, 7> dx_ad, dx_an;
      Mat<double, 7, 3> du_ad, du_an;
      const Vec<double, 7> x_ad = ad.step(x, u, dt, dx_ad, du_ad);
      const Vec<double, 7> x_an = an.step(x, u, dt, dx_an, du_an);
      CHECK_MATRIX_NEAR(x_ad, ad.step(x, u, dt), 1e-15);
      CHECK_MATRIX_NEAR(x_ad, x_an, 1e-15);
      CHECK_MATRIX_NEAR(dx_ad, dx_an, 1e-12);
      CHECK_MATRIX_NEAR(du_ad, du_an, 1e-12);

      // Property check: against central differences of the discrete map.
      const auto map_x = [&](const Vec<double, 7>& xx) { return ad.step(xx, u, dt); };
      const auto map_u = [&](const Vec<double, 3>& uu) { return ad.step(x, uu, dt); };
      const double ex = cotrack_test::max_fd_error(map_x, x, dx_ad, 1e-6);
      const double eu = cotrack_test::max_fd_error(map_u, u, du_ad, 1e-6);
      CHECK(ex < 1e-7);
      CHECK(eu < 1e-7);

      // And against forward-mode AD through the whole map (step_generic on Duals).
      Vec<double, 10> xu;
      xu << x, u;
      const auto whole = [&](const auto& z) {
        using S = typename std::decay_t<decltype(z)>::Scalar;
        return ad.template step_generic<S>(z.template head<7>().eval(), z.template tail<3>().eval(), dt);
      };
      const Mat<double, 7, 10> Jw = ad_jacobian<7, 10>(whole, xu);
      CHECK_MATRIX_NEAR(Jw.leftCols<7>(), dx_ad, 1e-12);
      CHECK_MATRIX_NEAR(Jw.rightCols<3>(), du_ad, 1e-12);
    }
  }
}

// The thesis quadrotor: the analytic-Jacobian path and the AD path give the
// same discrete-map sensitivities, and both match central differences.
void test_quadrotor_sensitivities() {
  constexpr int nx = Multirotor<4>::nx;
  const Multirotor<4> quad = presets::thesis_quadrotor();
  const Rk4<Multirotor<4>> an(quad), an3(quad, 3);
  const Rk4<QuadrotorAD> ad(QuadrotorAD{quad}), ad3(QuadrotorAD{quad}, 3);
  std::mt19937 rng(17);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    Vec<double, nx> x = quad.hover_state(Vec3<double>(n(rng), n(rng), 1.0 + n(rng)));
    x.segment<4>(Multirotor<4>::iq) = quat_normalized<double>(Vec4<double>(3.0 + n(rng), n(rng), n(rng), n(rng)));
    x.segment<3>(Multirotor<4>::iv) = Vec3<double>(n(rng), n(rng), n(rng));
    x.segment<3>(Multirotor<4>::iw) = Vec3<double>(n(rng), n(rng), n(rng));
    x.segment<4>(Multirotor<4>::ig).array() += 0.3 * Vec<double, 4>(n(rng), n(rng), n(rng), n(rng)).array();
    const Vec<double, 4> u(2 * n(rng), 2 * n(rng), 2 * n(rng), 2 * n(rng));
    const double dt = 0.05;
    Mat<double, nx, nx> dx_an, dx_ad;
    Mat<double, nx, 4> du_an, du_ad;
    const Vec<double, nx> xa = an.step(x, u, dt, dx_an, du_an);
    const Vec<double, nx> xd = ad.step(x, u, dt, dx_ad, du_ad);
    CHECK_MATRIX_NEAR(xa, xd, 1e-13);
    CHECK_MATRIX_NEAR(dx_an, dx_ad, 1e-11);
    CHECK_MATRIX_NEAR(du_an, du_ad, 1e-11);
    const auto map_x = [&](const Vec<double, nx>& xx) { return an.step(xx, u, dt); };
    const auto map_u = [&](const Vec<double, 4>& uu) { return an.step(x, uu, dt); };
    CHECK(cotrack_test::max_fd_error(map_x, x, dx_an, 1e-6) < 1e-7);
    CHECK(cotrack_test::max_fd_error(map_u, u, du_an, 1e-6) < 1e-7);
    CHECK_MATRIX_NEAR(an3.step(x, u, dt, dx_an, du_an), ad3.step(x, u, dt, dx_ad, du_ad), 1e-13);
    CHECK_MATRIX_NEAR(dx_an, dx_ad, 1e-11);
    CHECK_MATRIX_NEAR(du_an, du_ad, 1e-11);
  }
}

void test_substeps_chain() {
  const Rk4<RigidBody> one(RigidBody{}, 1), four(RigidBody{}, 4);
  CHECK(four.substeps() == 4);
  std::mt19937 rng(11);
  const Vec<double, 7> x0 = random_body_state(rng, 2.0);
  const Vec<double, 3> u(0.01, -0.02, 0.005);
  const double dt = 0.1;
  Mat<double, 7, 7> Sx = Mat<double, 7, 7>::Identity(), dx, dx4;
  Mat<double, 7, 3> Su = Mat<double, 7, 3>::Zero(), du, du4;
  Vec<double, 7> x = x0;
  for (int k = 0; k < 4; ++k) {
    x = one.step(x, u, dt / 4, dx, du);
    Su = (dx * Su + du).eval();
    Sx = (dx * Sx).eval();
  }
  const Vec<double, 7> x4 = four.step(x0, u, dt, dx4, du4);
  CHECK_MATRIX_NEAR(x4, x, 1e-15);
  CHECK_MATRIX_NEAR(dx4, Sx, 1e-13);
  CHECK_MATRIX_NEAR(du4, Su, 1e-13);
  bool threw = false;
  try {
    const Rk4<RigidBody> bad(RigidBody{}, 0);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  CHECK(threw);
}

// Measured quaternion-norm drift of the non-renormalising integrator: 1 s at
// 50 ms steps. With ω constant (spherical inertia) q̇ = ½ Ω q is a rotation in
// R⁴ and RK4's amplification factor gives a norm loss of (h|ω|/2)⁶/144 per
// step, ≈ 2.5e-8 over 20 steps at |ω| = 3 rad/s. A tumbling asymmetric body
// (ω̇ ≈ 20 rad/s² here) has O(h⁵) local errors along q as well: about 1e-6.
void test_quaternion_drift() {
  std::mt19937 rng(3);
  const double h = 0.05, rate = 3.0;
  {
    RigidBody sphere;
    sphere.J = 0.01 * Mat3<double>::Identity();
    const Rk4<RigidBody> rk(sphere);
    Vec<double, 7> x = random_body_state(rng, rate);
    for (int k = 0; k < 20; ++k) x = rk.step(x, Vec3<double>::Zero(), h);
    const double z = h * rate / 2;
    const double predicted = 1.0 - std::pow(1.0 - z * z * z * z * z * z / 72 + z * z * z * z * z * z * z * z / 576, 10.0);
    const double drift = 1.0 - x.head<4>().norm();
    std::printf("  quaternion norm drift, constant |w| = 3 rad/s, 1 s at 50 ms: %.3e (predicted %.3e)\n", drift, predicted);
    CHECK_NEAR(drift, predicted, 1e-3 * predicted);
  }
  const Rk4<RigidBody> rk(RigidBody{});
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    Vec<double, 7> x = random_body_state(rng, rate);
    for (int k = 0; k < 20; ++k) x = rk.step(x, Vec3<double>(0.01, 0.0, -0.01), h);
    worst = std::max(worst, std::abs(x.head<4>().norm() - 1.0));
  }
  std::printf("  quaternion norm drift, tumbling asymmetric body, |w| = 3 rad/s, 1 s at 50 ms: %.3e\n", worst);
  CHECK(worst < 5e-6);
  CHECK(worst > 0.0);  // no hidden renormalisation
}

void test_no_allocation() {
  const Rk4<RigidBody> ad(RigidBody{}, 2);
  const Rk4<RigidBodyAnalytic> an(RigidBodyAnalytic{});
  Vec<double, 7> x;
  x << 1, 0, 0, 0, 0.1, 0.2, 0.3;
  const Vec<double, 3> u(0.01, 0.0, 0.0);
  Mat<double, 7, 7> dx;
  Mat<double, 7, 3> du;
  const Rk4<Multirotor<4>> quad(presets::thesis_quadrotor());
  const Vec<double, 17> xq = quad.model.hover_state(Vec3<double>(0, 0, 1));
  Mat<double, 17, 17> dxq;
  Mat<double, 17, 4> duq;
  cotrack_test::AllocationCounter counter;
  Vec<double, 7> y = ad.step(x, u, 0.05);
  y += ad.step(x, u, 0.05, dx, du);
  y += an.step(x, u, 0.05, dx, du);
  const Vec<double, 17> yq = quad.step(xq, Vec<double, 4>::Constant(0.1), 0.05, dxq, duq);
  CHECK(counter.allocations() == 0);
  CHECK(yq.allFinite());
  CHECK(y.allFinite());
}

}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());  // the zero-allocation checks below are not blind
  test_linear_oscillator();
  test_autonomous();
  test_rigid_body_sensitivities();
  test_quadrotor_sensitivities();
  test_substeps_chain();
  test_quaternion_drift();
  test_no_allocation();
  return cotrack_test::report("rk4");
}
