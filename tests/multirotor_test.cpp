// Specification of model/multirotor.hpp and the presets: hover, actuation
// (lateral force at level attitude only for the tilted hexarotor), free fall,
// yaw torque, torque-free rotation conserving world angular momentum and kinetic
// energy (body-frame ω, docs/decisions.md, decision 2), analytic and AD Jacobians
// against central finite differences and each other, the transposed RK4 stage
// (StructuredJacobian) against the dense product, parameter validation, and no
// heap allocation in dynamics or linearize.
#include <cotrack/math/jacobian.hpp>
#include <cotrack/model/concepts.hpp>
#include <cotrack/model/multirotor.hpp>
#include <cotrack/model/presets.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <type_traits>

#include "alloc_counter.hpp"
#include "check.hpp"
#include "derivative_check.hpp"

using namespace cotrack;
using V4 = Vec<double, 4>;
using V6 = Vec<double, 6>;
using V17 = Vec<double, 17>;
using V19 = Vec<double, 19>;

template class cotrack::Multirotor<4>;
template class cotrack::Multirotor<6>;
template struct cotrack::MultirotorParams<4>;
template struct cotrack::HoverSolution<6>;
using D21 = Dual<double, 21>;
template cotrack::Vec<D21, 17> cotrack::Multirotor<4>::dynamics<D21>(const Vec<D21, 17>&, const Vec<D21, 4>&) const;
template cotrack::Vec<D21, 6> cotrack::Multirotor<4>::accelerations<D21>(const Vec<D21, 17>&) const;

static_assert(DynamicModel<Multirotor<4>> && AnalyticallyLinearizable<Multirotor<4>>);
static_assert(DynamicModel<Multirotor<6>> && AnalyticallyLinearizable<Multirotor<6>>);
static_assert(StructuredJacobian<Multirotor<4>> && StructuredJacobian<Multirotor<6>>);
static_assert(Multirotor<4>::nx == 17 && Multirotor<4>::nu == 4 && Multirotor<6>::nx == 19);

namespace {

// Classical fixed-step RK4 (the library integrator is written elsewhere).
template <class F, class X>
X rk4_step(const F& f, const X& x, double h) {
  const X k1 = f(x);
  const X k2 = f((x + 0.5 * h * k1).eval());
  const X k3 = f((x + 0.5 * h * k2).eval());
  const X k4 = f((x + h * k3).eval());
  return x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4);
}

template <int NR>
Vec<double, 13 + NR> random_state(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Vec<double, 13 + NR> x;
  for (int i = 0; i < 13 + NR; ++i) x(i) = u(rng);
  x.template segment<4>(3) = quat_normalized<double>(Vec4<double>(x.template segment<4>(3)));
  x.template segment<3>(10) *= 3.0;  // ω up to 3 rad/s per axis
  for (int i = 13; i < 13 + NR; ++i) x(i) = 3.0 + 2.5 * x(i);  // γ in [0.5, 5.5] N
  return x;
}

// Jacobians of one model at random points: analytic vs central differences and
// vs forward-mode AD; f of linearize vs dynamics; accelerations vs dynamics.
template <int NR>
void check_jacobians(const Multirotor<NR>& model, unsigned seed) {
  constexpr int nx = Multirotor<NR>::nx, nu = Multirotor<NR>::nu;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uu(-20, 20);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec<double, nx> x = random_state<NR>(rng);
    Vec<double, nu> u;
    for (int i = 0; i < nu; ++i) u(i) = uu(rng);
    const Linearization<nx, nu> lin = model.linearize(x, u);
    const Vec<double, nx> f = model.template dynamics<double>(x, u);
    CHECK_MATRIX_NEAR(lin.f, f, 1e-12);
    const Vec<double, 6> acc = model.template accelerations<double>(x);
    const Vec<double, 6> acc_from_f = f.template segment<6>(Multirotor<NR>::iv);
    CHECK_MATRIX_NEAR(acc, acc_from_f, 0.0);

    auto fx = [&](const Vec<double, nx>& xx) { return model.template dynamics<double>(xx, u); };
    auto fu = [&](const Vec<double, nu>& uu2) { return model.template dynamics<double>(x, uu2); };
    CHECK(cotrack_test::max_fd_error(fx, x, lin.A) < 1e-6);
    CHECK(cotrack_test::max_fd_error(fu, u, lin.B) < 1e-6);

    auto fxu = [&](const auto& z) {
      using S = typename std::decay_t<decltype(z)>::Scalar;
      const Vec<S, nx> xs = z.template head<nx>();
      const Vec<S, nu> us = z.template tail<nu>();
      return model.template dynamics<S>(xs, us);
    };
    Vec<double, nx + nu> z;
    z << x, u;
    Vec<double, nx> f_ad;
    const Mat<double, nx, nx + nu> J = ad_jacobian<nx, nx + nu>(fxu, z, &f_ad);
    const Mat<double, nx, nx> A_ad = J.template leftCols<nx>();
    const Mat<double, nx, nu> B_ad = J.template rightCols<nu>();
    CHECK_MATRIX_NEAR(f_ad, f, 1e-13);
    CHECK_MATRIX_NEAR(lin.A, A_ad, 1e-12);
    CHECK_MATRIX_NEAR(lin.B, B_ad, 0.0);

    // The structured RK4 stage (StructuredJacobian) equals the dense
    // ([A B] + c·A·D)ᵀ, with zero padding rows, and [A B]ᵀ without a previous stage.
    constexpr int P = kStageRows<nx, nu>;
    Mat<double, nx, nx + nu> D = Mat<double, nx, nx + nu>::NullaryExpr([&](Eigen::Index, Eigen::Index) { return uu(rng); });
    Mat<double, P, nx> D_prev_t = Mat<double, P, nx>::Zero();
    D_prev_t.template topRows<nx + nu>() = D.transpose();
    Mat<double, nx, nx + nu> AB;
    AB << lin.A, lin.B;
    Mat<double, P, nx> expected = Mat<double, P, nx>::Zero();
    expected.template topRows<nx + nu>() = (AB + 0.3 * lin.A * D).transpose();
    Mat<double, P, nx> out = Mat<double, P, nx>::Constant(std::numeric_limits<double>::quiet_NaN());
    CHECK_MATRIX_NEAR(model.transposed_stage_sensitivity(x, u, 0.3, &D_prev_t, out), lin.f, 0.0);
    CHECK_MATRIX_NEAR(out, expected, 1e-12 * expected.cwiseAbs().maxCoeff());
    expected.template topRows<nx + nu>() = AB.transpose();
    out.setConstant(std::numeric_limits<double>::quiet_NaN());
    CHECK_MATRIX_NEAR(model.transposed_stage_sensitivity(x, u, 0.3, nullptr, out), lin.f, 0.0);
    CHECK_MATRIX_NEAR(out, expected, 0.0);
  }
}

}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());  // the zero-allocation checks below are not blind
  const Multirotor<4> quad = presets::thesis_quadrotor();
  const Multirotor<6> hex = presets::tilted_hexarotor();
  CHECK(quad.status() == MultirotorStatus::ok);
  CHECK(hex.status() == MultirotorStatus::ok);
  using Q = Multirotor<4>;
  using H = Multirotor<6>;

  // Hover: each quadrotor rotor at m g / 4 = 3.409 N, zero accelerations at level
  // attitude; the hexarotor hovers too, all forces inside the bounds.
  {
    const Vec<double, 4> g = quad.hover_forces();
    CHECK_MATRIX_NEAR(g, V4::Constant(1.39 * 9.81 / 4), 1e-12);
    CHECK_NEAR(g(0), 3.409, 1e-3);
    const HoverSolution<4> hs = quad.hover_solution();
    CHECK(hs.within_bounds);
    CHECK_NEAR(hs.residual, 0.0, 1e-12);
    const Vec<double, 17> x = quad.hover_state(Vec3<double>(1, 2, 3));
    CHECK_MATRIX_NEAR(x.segment<3>(Q::ip), Vec3<double>(1, 2, 3), 0.0);
    CHECK_MATRIX_NEAR(x.segment<4>(Q::iq), quat_identity<double>(), 0.0);
    const Vec<double, 17> xdot = quad.dynamics<double>(x, V4::Zero());
    CHECK_MATRIX_NEAR(xdot, V17::Zero(), 1e-13);

    const HoverSolution<6> hh = hex.hover_solution();
    CHECK(hh.within_bounds);
    CHECK_NEAR(hh.residual, 0.0, 1e-12);
    // Symmetric geometry: equal forces m g / (6 cos 20°).
    const double each = 2.3 * 9.81 / (6 * std::cos(20 * std::numbers::pi / 180));
    CHECK_MATRIX_NEAR(hh.gamma, V6::Constant(each), 1e-12);
    const Vec<double, 19> xh = hex.hover_state(Vec3<double>(0, 0, 2));
    CHECK_MATRIX_NEAR(hex.accelerations<double>(xh), V6::Zero(), 1e-13);
  }

  // Actuation: rank of [G_f; G_t] is 6 for the hexarotor, 4 for the quadrotor;
  // at level attitude the hexarotor produces a lateral force of 0.1 m g with zero
  // torque within its force bounds; the quadrotor cannot (least-squares residual).
  {
    CHECK(actuation_rank(hex.params.allocation) == 6);
    CHECK(actuation_rank(quad.params.allocation) == 4);
    Vec<double, 6> w = V6::Zero();
    w(0) = 0.1 * 2.3 * 9.81;
    w(2) = 2.3 * 9.81;
    Vec<double, 19> x = hex.hover_state(Vec3<double>::Zero());
    x.segment<6>(H::ig) = least_norm_forces(hex.params.allocation, w);
    CHECK((x.segment<6>(H::ig).array() >= hex.params.gamma_min.array()).all());
    CHECK((x.segment<6>(H::ig).array() <= hex.params.gamma_max.array()).all());
    Vec<double, 6> expected = V6::Zero();
    expected(0) = 0.1 * 9.81;
    CHECK_MATRIX_NEAR(hex.accelerations<double>(x), expected, 1e-12);

    Vec<double, 6> wq = V6::Zero();
    wq(0) = 0.1 * 1.39 * 9.81;
    wq(2) = 1.39 * 9.81;
    const Vec<double, 4> gq = least_norm_forces(quad.params.allocation, wq);
    CHECK_NEAR((quad.params.allocation.wrench_matrix() * gq - wq).norm(), wq(0), 1e-12);
  }

  // Free fall: zero thrust gives v̇ = -g e_z at any attitude, and ω̇ = 0 at rest.
  {
    std::mt19937 rng(3);
    for (int k = 0; k < 10; ++k) {
      Vec<double, 17> x = random_state<4>(rng);
      x.segment<4>(Q::ig).setZero();
      x.segment<3>(Q::iw).setZero();
      const Vec<double, 6> a = quad.accelerations<double>(x);
      Vec<double, 6> expected = V6::Zero();
      expected(2) = -9.81;
      CHECK_MATRIX_NEAR(a, expected, 1e-14);
    }
  }

  // Yaw: +δ on the clockwise rotors (spin +1), -δ on the others keeps the thrust
  // and gives pure yaw torque 4 δ c_τ/c_f, so ω̇_z = 4 δ (c_τ/c_f) / J_z.
  {
    const double delta = 0.5, k = 1e-5 / 5.9e-4;
    Vec<double, 17> x = quad.hover_state(Vec3<double>::Zero());
    x.segment<4>(Q::ig) += Vec<double, 4>(delta, -delta, delta, -delta);
    const Vec<double, 6> a = quad.accelerations<double>(x);
    Vec<double, 6> expected = V6::Zero();
    expected(5) = 4 * delta * k / 0.007;
    CHECK_MATRIX_NEAR(a, expected, 1e-12);
    CHECK_NEAR(a(5), 4.843, 1e-3);
    CHECK_MATRIX_NEAR(quad.params.allocation.G_t * x.segment<4>(Q::ig), Vec3<double>(0, 0, 4 * delta * k), 1e-14);
  }

  // Torque-free rotation about a tumbling (intermediate-axis) state with a full,
  // asymmetric J: world-frame angular momentum R(q) J ω and kinetic energy
  // ½ ωᵀ J ω are conserved. RK4, h = 1 ms, 5 s; tolerance 1e-8 relative (the
  // observed drift is ~1e-13). The same test with the thesis's world-frame kinematics
  // q̇ = ½ [0; ω] ⊗ q must fail it, which shows the test tells the two apart.
  {
    MultirotorParams<4> p = quad.params;
    p.inertia << 0.012, 0.001, -0.0005,
                 0.001, 0.018, 0.0008,
                 -0.0005, 0.0008, 0.025;
    const Multirotor<4> body(p);
    CHECK(body.status() == MultirotorStatus::ok);
    Vec<double, 17> x0 = V17::Zero();
    x0.segment<4>(Q::iq) = quat_normalized<double>(Vec4<double>(0.9, 0.1, -0.3, 0.2));
    x0.segment<3>(Q::iw) = Vec3<double>(0.2, 3.0, 0.3);
    auto momentum = [&](const Vec<double, 17>& x) {
      const Vec4<double> q = x.segment<4>(Q::iq);
      const Vec3<double> w = x.segment<3>(Q::iw);
      return Vec3<double>(quat_to_rotation<double>(q) * (p.inertia * w));
    };
    auto energy = [&](const Vec<double, 17>& x) {
      const Vec3<double> w = x.segment<3>(Q::iw);
      return 0.5 * w.dot(p.inertia * w);
    };
    const Vec<double, 4> u0 = V4::Zero();
    auto f_body = [&](const Vec<double, 17>& x) { return body.dynamics<double>(x, u0); };
    auto f_world = [&](const Vec<double, 17>& x) {
      Vec<double, 17> dx = body.dynamics<double>(x, u0);
      Vec4<double> w0;
      w0 << 0, x.segment<3>(Q::iw);
      dx.segment<4>(Q::iq) = 0.5 * quat_multiply<double>(w0, Vec4<double>(x.segment<4>(Q::iq)));
      return dx;
    };
    Vec<double, 17> xb = x0, xw = x0;
    double worst_b = 0, worst_e = 0, worst_w = 0;
    const Vec3<double> L0 = momentum(x0);
    const double E0 = energy(x0);
    for (int i = 0; i < 5000; ++i) {
      xb = rk4_step(f_body, xb, 1e-3);
      xw = rk4_step(f_world, xw, 1e-3);
      worst_b = std::max(worst_b, (momentum(xb) - L0).norm() / L0.norm());
      worst_e = std::max(worst_e, std::abs(energy(xb) - E0) / E0);
      worst_w = std::max(worst_w, (momentum(xw) - L0).norm() / L0.norm());
    }
    CHECK(worst_b < 1e-8);
    CHECK(worst_e < 1e-8);
    CHECK(worst_w > 1e-2);
    // The intermediate axis really tumbled: ω_y changed sign at some point.
    CHECK(std::abs(xb(Q::iw + 1) - x0(Q::iw + 1)) > 0.1);
    std::printf("torque-free: max rel. momentum error %.2e, energy %.2e; world-frame kinematics %.2e\n",
                worst_b, worst_e, worst_w);
  }

  // Jacobians: analytic == AD == central differences (derivative_check.hpp).
  check_jacobians(quad, 21);
  check_jacobians(hex, 22);

  // Parameters are per instance: a heavier copy accelerates less.
  {
    MultirotorParams<4> p = quad.params;
    p.mass = 2.0;
    const Multirotor<4> heavy(p);
    const Vec<double, 17> x = quad.hover_state(Vec3<double>::Zero());
    CHECK_NEAR(heavy.accelerations<double>(x)(2), 1.39 * 9.81 / 2.0 - 9.81, 1e-12);
    CHECK_NEAR(quad.accelerations<double>(x)(2), 0.0, 1e-13);
  }

  // Acceleration offsets (offset-free MPC) add to v̇ (world) and ω̇ (body) at
  // every state, and leave the Jacobians as they are.
  {
    MultirotorParams<4> p = quad.params;
    p.acceleration_offset = Vec3<double>(0.3, -0.2, 0.5);
    p.angular_acceleration_offset = Vec3<double>(-1.0, 0.4, 2.0);
    const Multirotor<4> offset(p);
    CHECK(offset.status() == MultirotorStatus::ok);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> d(-1.0, 1.0);
    for (int trial = 0; trial < 5; ++trial) {
      const Vec<double, 17> x = random_state<4>(rng);
      const Vec<double, 6> difference = offset.accelerations<double>(x) - quad.accelerations<double>(x);
      CHECK((difference.head<3>() - p.acceleration_offset).norm() < 1e-12);
      CHECK((difference.tail<3>() - p.angular_acceleration_offset).norm() < 1e-12);
      const Vec<double, 4> u(d(rng), d(rng), d(rng), d(rng));
      const auto lin = offset.linearize(x, u), lin0 = quad.linearize(x, u);
      CHECK((lin.f - offset.dynamics<double>(x, u)).norm() < 1e-12);
      CHECK((lin.A - lin0.A).norm() == 0.0);
    }
    check_jacobians(offset, 11);
  }

  // Validation of bad parameters.
  {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    MultirotorParams<4> p = quad.params;
    p.mass = 0;
    CHECK(validate(p) == MultirotorStatus::invalid_mass);
    p = quad.params;
    p.inertia(1, 1) = nan;
    CHECK(validate(p) == MultirotorStatus::invalid_inertia);
    p = quad.params;
    p.inertia(0, 1) = 0.1;  // not symmetric
    CHECK(validate(p) == MultirotorStatus::invalid_inertia);
    p.inertia(1, 0) = 0.1;  // symmetric, not positive definite
    CHECK(validate(p) == MultirotorStatus::invalid_inertia);
    p = quad.params;
    p.allocation.G_t(2, 1) = nan;
    CHECK(validate(p) == MultirotorStatus::non_finite_allocation);
    p = quad.params;
    p.gamma_min(2) = 10;
    CHECK(validate(p) == MultirotorStatus::invalid_force_bounds);
    p = quad.params;
    p.rate_min(0) = 1;
    CHECK(validate(p) == MultirotorStatus::invalid_rate_bounds);
    p = quad.params;
    p.gravity = -1;
    CHECK(validate(p) == MultirotorStatus::invalid_gravity);
    p = quad.params;
    p.angular_acceleration_offset(1) = nan;
    CHECK(validate(p) == MultirotorStatus::non_finite_offset);
    CHECK(std::string(to_string(MultirotorStatus::invalid_inertia)).find("inertia") != std::string::npos);
    // A geometry that cannot hover level reports it instead of pretending.
    p = quad.params;
    p.allocation.G_f.row(2).setZero();
    const HoverSolution<4> h = Multirotor<4>(p).hover_solution();
    CHECK(h.residual > 10.0);
  }

  // No heap allocation in the per-step functions.
  {
    std::mt19937 rng(5);
    const Vec<double, 17> x = random_state<4>(rng);
    const Vec<double, 4> u(1, -2, 3, -4);
    Vec<D21, 17> xd;
    Vec<D21, 4> ud;
    for (int i = 0; i < 17; ++i) xd(i) = D21::variable(x(i), i);
    for (int i = 0; i < 4; ++i) ud(i) = D21::variable(u(i), 17 + i);
    cotrack_test::AllocationCounter count;
    const Linearization<17, 4> lin = quad.linearize(x, u);
    const Vec<double, 17> f = quad.dynamics<double>(x, u);
    const Vec<D21, 17> fd = quad.dynamics<D21>(xd, ud);
    CHECK(count.allocations() == 0);
    CHECK_NEAR(fd(9).a, f(9), 1e-14);
    CHECK_NEAR(lin.f(9), f(9), 1e-14);
  }

  return cotrack_test::report("multirotor");
}
