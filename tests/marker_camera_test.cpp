// Specification of model/marker_camera.hpp: the defaults reproduce thesis
// table 6.2 (static tests a-d of figure 6.10) within 2 %; R is symmetric
// positive definite with eigenvalues (ℓ, ℓ, δ) and R⁻¹ its closed-form inverse;
// the variances are smallest on the axis with the tag head-on and grow with the
// off-centre angle, the obliqueness and the distance; Dual derivatives of the
// information, planning information, visibilities and covariance match central
// differences; the planning tail gives a gradient towards the target from every
// attitude (θ up to 179°) without moving the in-view optimum; degenerate input
// gives exactly zero information, named by check().
#include <cotrack/math/dual.hpp>
#include <cotrack/math/quaternion.hpp>
#include <cotrack/model/marker_camera.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include "alloc_counter.hpp"
#include "check.hpp"
#include "derivative_check.hpp"

using namespace cotrack;
using V3 = Vec3<double>;
using V4 = Vec4<double>;
using M3 = Mat3<double>;
using D10 = Dual<double, 10>;
using D1 = Dual<double, 1>;

namespace {
constexpr double kDeg = std::numbers::pi / 180;

// Thesis table 6.2, "Static test - IKF" columns A-D (means over 60 s).
constexpr double kTableTrR_A = 2.80e-3, kTableTrR_B = 5.62e-3, kTableTrR_C0 = 5.62e-3, kTableTrR_C1 = 5.59e-3,
                 kTableTrR_D = 1.55e-2;
constexpr double kTableTrP_A = 1.32e-3, kTableTrP_B = 2.00e-3, kTableTrP_C = 7.67e-5, kTableTrP_D = 2.43e-3;

// One camera pose: body position and attitude (the camera is at the body origin).
struct Pose {
  V3 p;
  V4 q;
};

// Attitude whose downward camera axis points along the unit vector `axis`
// (rotation about body y only, as figure 6.10's tilted set-up d).
V4 looking_along(const V3& axis) {
  const double angle = std::atan2(-axis(0), -axis(2));  // rotation about +y taking (0,0,-1) to axis
  return quat_exp<double>(V3(0, angle, 0));
}

// Figure 6.10 (quad height 1 m, tag at the origin facing up): a) one level
// camera over the tag, b) one shifted 1 m along x, c) two level at x = ±1 m,
// d) the same two tilted 45° so the tag is on their optical axes.
std::vector<Pose> setup(char which) {
  const V4 level = quat_identity<double>();
  switch (which) {
    case 'a': return {{V3(0, 0, 1), level}};
    case 'b': return {{V3(1, 0, 1), level}};
    case 'c': return {{V3(1, 0, 1), level}, {V3(-1, 0, 1), level}};
    default:
      return {{V3(1, 0, 1), looking_along(V3(-1, 0, -1).normalized())},
              {V3(-1, 0, 1), looking_along(V3(1, 0, -1).normalized())}};
  }
}

// Static fused covariance as an information sum: P = (P0⁻¹ + Σ_i R_i⁻¹)⁻¹ with a
// weak prior P0 = 1 m² I (the tag is known to within a metre), every image
// detected (v = 1, as in the thesis's static runs where the tag was always seen).
M3 static_information(const MarkerCamera& cam, const std::vector<Pose>& poses, const V3& target) {
  M3 L = M3::Identity();  // P0⁻¹ [1/m²]
  for (const Pose& s : poses) L += cam.inverse_covariance<double>(s.p, s.q, target);
  return L;
}
double static_trace(const MarkerCamera& cam, const std::vector<Pose>& poses) {
  return static_information(cam, poses, V3::Zero()).inverse().trace();
}

// Steady state of the embedded Kalman-Bucy filter for a random-walk target with
// Q_c = q I: Q = P Λ P gives P = √q Λ^{-1/2}; the trace without the √q.
double random_walk_trace(const M3& L) {
  const Eigen::SelfAdjointEigenSolver<M3> eig(L);
  return eig.eigenvalues().cwiseSqrt().cwiseInverse().sum();
}

double rel(double a, double b) { return std::abs(a / b - 1); }

// Two level cameras at (±x, 0, h) over a tag at the origin: the fused trace
// tr P = tr (Λ1 + Λ2)⁻¹ (information law) with information() or
// planning_information(), and the x that minimises it (golden section).
double pair_trace(const MarkerCamera& cam, double x, double h, bool planning, bool random_walk) {
  const V4 level = quat_identity<double>();
  M3 L = M3::Zero();
  for (double sx : {x, -x}) {
    const V3 p(sx, 0, h);
    L += planning ? cam.planning_information<double>(p, level, V3::Zero())
                  : cam.information<double>(p, level, V3::Zero());
  }
  return random_walk ? random_walk_trace(L) : L.inverse().trace();
}
double best_pair_x(const MarkerCamera& cam, double h, bool planning, bool random_walk) {
  double lo = 0.05, hi = 4.0;
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int i = 0; i < 200; ++i) {
    const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
    if (pair_trace(cam, a, h, planning, random_walk) < pair_trace(cam, b, h, planning, random_walk))
      hi = b;
    else
      lo = a;
  }
  return 0.5 * (lo + hi);
}

template <class F>
Mat<double, 9, 10> dual_jacobian(F&& f, const Vec<double, 10>& z) {
  Vec<D10, 10> zd;
  for (int i = 0; i < 10; ++i) zd(i) = D10::variable(z(i), i);
  const Vec<D10, 9> y = f(zd);
  Mat<double, 9, 10> J;
  for (int r = 0; r < 9; ++r) J.row(r) = y(r).d.transpose();
  return J;
}
}  // namespace

int main() {
  const MarkerCamera cam;
  CHECK(cam.validate() == MarkerCameraStatus::ok);
  CHECK_NEAR(cam.f_z / cam.f_xy, 1000.0, 1e-9);  // ρ = f_z/f_xy ≈ 10³ (issue 21)

  // Table 6.2 with the defaults. The fit (scripts/fit_marker_camera.py) uses
  // tr R of a, b, d and the tr P ratios A/C, D/C; c's tr R and B/A are not fitted.
  {
    const V3 t = V3::Zero();
    auto trR = [&](const Pose& s) { return cam.covariance<double>(s.p, s.q, t).trace(); };
    const double ra = trR(setup('a')[0]), rb = trR(setup('b')[0]), rc0 = trR(setup('c')[0]),
                 rc1 = trR(setup('c')[1]), rd = trR(setup('d')[0]);
    const double pa = static_trace(cam, setup('a')), pb = static_trace(cam, setup('b')),
                 pc = static_trace(cam, setup('c')), pd = static_trace(cam, setup('d'));
    const double table_ac = kTableTrP_A / kTableTrP_C, table_dc = kTableTrP_D / kTableTrP_C,
                 table_ba = kTableTrP_B / kTableTrP_A;
    std::printf("table 6.2, static tests (model defaults vs thesis):\n");
    std::printf("  mean tr R  a %.3e (%.2e)  b %.3e (%.2e)  c %.3e, %.3e (%.2e, %.2e)  d %.3e (%.2e) m^2\n", ra,
                kTableTrR_A, rb, kTableTrR_B, rc0, rc1, kTableTrR_C0, kTableTrR_C1, rd, kTableTrR_D);
    std::printf("  tr P (information sum, P0 = 1 m^2 I)  a %.3e  b %.3e  c %.3e  d %.3e m^2\n", pa, pb, pc, pd);
    std::printf("  A/C %.2f (%.2f)  D/C %.2f (%.2f)  B/A %.3f (%.3f, not fitted)\n", pa / pc, table_ac, pd / pc,
                table_dc, pb / pa, table_ba);
    constexpr double tol = 0.02;  // the rounded defaults reproduce the fit to < 0.1 %
    CHECK(rel(ra, kTableTrR_A) < tol);
    CHECK(rel(rb, kTableTrR_B) < tol);
    CHECK(rel(rc0, kTableTrR_C0) < tol && rel(rc1, kTableTrR_C1) < tol);
    CHECK(rel(rd, kTableTrR_D) < tol);
    CHECK(rel(pa / pc, table_ac) < tol);
    CHECK(rel(pd / pc, table_dc) < tol);
    // One-camera information sums are R itself (the prior moves the depth
    // variance by 0.3 %), so B/A is the tr R ratio 2.0; the thesis's
    // constant-acceleration filter gave 1.52.
    CHECK(rel(pb / pa, rb / ra) < 1e-2);

    // For the lead: the same set-ups through the random-walk Kalman-Bucy steady
    // state P = √q Λ^{-1/2} (one_vs_two's filters) compress every ratio.
    auto rw = [&](char s) { return random_walk_trace(static_information(cam, setup(s), t)); };
    std::printf("  random-walk steady state (P = sqrt(q) L^-1/2): A/C %.2f  D/C %.2f  B/A %.3f\n", rw('a') / rw('c'),
                rw('d') / rw('c'), rw('b') / rw('a'));
  }

  // The pair's best spacing at the closed-loop height 2 m (level cameras), the
  // ray dot product there and the one-versus-two ratio, for both fusion laws;
  // and how far the planning tail moves that in-view optimum.
  {
    const double h = 2;
    const V4 level = quat_identity<double>();
    for (bool rw : {false, true}) {
      const double x = best_pair_x(cam, h, false, rw), xp = best_pair_x(cam, h, true, rw);
      const V3 r1 = V3(-x, 0, -h).normalized(), r2 = V3(x, 0, -h).normalized();
      const M3 L1 = cam.information<double>(V3(0, 0, h), level, V3::Zero());
      const double single = rw ? random_walk_trace(L1) : L1.inverse().trace();
      const double ratio = single / pair_trace(cam, x, h, false, rw);
      const double trace_change = pair_trace(cam, xp, h, true, rw) / pair_trace(cam, x, h, false, rw) - 1;
      std::printf("pair at h = 2 m (%s): best x = +-%.3f m, ray dot %.3f, one/two %.2f; planning tail moves x by "
                  "%.2e m, tr P by %.1e\n",
                  rw ? "random-walk steady state" : "information law", x, r1.dot(r2), ratio, xp - x, trace_change);
      CHECK(std::abs(xp - x) < 1e-3);          // the in-view optimum does not move (< 1 mm)
      CHECK(std::abs(trace_change) < 1e-3);    // nor its value (< 0.1 %)
    }
  }

  // The alternative fit for the lead (`fit_marker_camera.py --law random-walk`):
  // the same table under the random-walk steady state, which needs ρ ≈ 4100 and
  // no off-centre growth; its pair figures at h = 2 m.
  {
    MarkerCamera alt;
    alt.f_xy = 6.839e-7;
    alt.f_z = 2.799e-3;
    alt.variance_growth = 1e4;
    alt.offcentre_lateral = 0;
    alt.oblique_lateral = 12710;
    alt.oblique_depth = 14.41;
    CHECK(alt.validate() == MarkerCameraStatus::ok);
    auto rw = [&](char s) { return random_walk_trace(static_information(alt, setup(s), V3::Zero())); };
    const double ac = rw('a') / rw('c'), dc = rw('d') / rw('c');
    const double trb = alt.covariance<double>(setup('b')[0].p, setup('b')[0].q, V3::Zero()).trace();
    const double trd = alt.covariance<double>(setup('d')[0].p, setup('d')[0].q, V3::Zero()).trace();
    const double x = best_pair_x(alt, 2, false, true);
    const V4 level = quat_identity<double>();
    const double single = random_walk_trace(alt.information<double>(V3(0, 0, 2), level, V3::Zero()));
    std::printf("alternative (random-walk fit): tr R b %.3e, d %.3e; random-walk A/C %.2f, D/C %.2f; pair at h = 2 m: "
                "best x = +-%.3f m, ray dot %.3f, one/two %.2f\n",
                trb, trd, ac, dc, x, V3(-x, 0, -2).normalized().dot(V3(x, 0, -2).normalized()),
                single / pair_trace(alt, x, 2, false, true));
    CHECK(rel(ac, kTableTrP_A / kTableTrP_C) < 0.02);
    CHECK(rel(dc, kTableTrP_D / kTableTrP_C) < 0.02);
    CHECK(rel(trb, kTableTrR_B) < 0.02 && rel(trd, kTableTrR_D) < 0.02);
  }

  // R symmetric positive definite, eigenvalues (ℓ, ℓ, δ) with r the δ
  // eigenvector, R R⁻¹ = I, closed-form R⁻¹ equal to Eigen's inverse.
  {
    MarkerCamera c;
    c.offcentre_depth = 3;
    c.marker_normal = V3(0.2, -0.1, 1).normalized();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int k = 0; k < 40; ++k) {
      const V3 p(u(rng), u(rng), 1 + 0.5 * u(rng));
      const V4 q = quat_exp<double>(V3(0.6 * u(rng), 0.6 * u(rng), 2 * u(rng)));
      const V3 t(0.5 * u(rng), 0.5 * u(rng), 0.1 * u(rng));
      const M3 R = c.covariance<double>(p, q, t), Ri = c.inverse_covariance<double>(p, q, t);
      const MarkerVariances<double> var = c.variances<double>(p, q, t);
      const V3 r = (t - p).normalized();
      CHECK_MATRIX_NEAR(R, R.transpose(), 0.0);
      const Eigen::SelfAdjointEigenSolver<M3> eig(R);
      CHECK(eig.eigenvalues().minCoeff() > 0);
      CHECK_NEAR(eig.eigenvalues().sum(), 2 * var.lateral + var.depth, 1e-12 * R.trace());
      CHECK_MATRIX_NEAR(R * r, var.depth * r, 1e-12 * var.depth);
      const V3 across = r.cross(V3(0.3, 1, -0.2)).normalized();
      CHECK_MATRIX_NEAR(R * across, var.lateral * across, 1e-12 * var.depth);
      CHECK_MATRIX_NEAR(R * Ri, M3::Identity(), 1e-10);
      CHECK_MATRIX_NEAR(Ri, R.inverse(), 1e-9 * Ri.norm());
    }
  }

  // Limits: on the axis with the tag head-on the variances are their reference
  // values and the smallest; they grow with the off-centre angle (level camera,
  // fixed distance), with the obliqueness (tilted tag, on the axis) and with
  // the distance (on the axis, head-on).
  {
    const V4 level = quat_identity<double>();
    const V3 p(0.4, -0.3, 1.0);
    const MarkerVariances<double> centre = cam.variances<double>(p, level, p - V3(0, 0, 1));
    CHECK_NEAR(centre.lateral, cam.f_xy, 1e-18);
    CHECK_NEAR(centre.depth, cam.f_z, 1e-15);
    bool offcentre_up = true, oblique_up = true, distance_up = true, never_below = true;
    MarkerVariances<double> prev_a = centre, prev_o = centre, prev_d = centre;
    for (int deg = 1; deg <= 180; ++deg) {
      const double a = deg * kDeg;
      // target at angle a off the downward axis, distance 1: α = a, φ = 0.
      const MarkerVariances<double> va = cam.variances<double>(p, level, p + V3(std::sin(a), 0, -std::cos(a)));
      // (c_d = 0: the depth stays at f_z s(d), equal up to the rounding of d²)
      offcentre_up = offcentre_up && va.lateral > prev_a.lateral && va.depth >= prev_a.depth * (1 - 1e-14);
      prev_a = va;
      if (deg < 90) {
        // tag normal tilted by a towards +x, target on the axis: φ = a.
        MarkerCamera tilted = cam;
        tilted.marker_normal = V3(std::sin(a), 0, std::cos(a));
        const MarkerVariances<double> vo = tilted.variances<double>(p, level, p - V3(0, 0, 1));
        oblique_up = oblique_up && vo.lateral > prev_o.lateral && vo.depth > prev_o.depth;
        prev_o = vo;
      }
      const MarkerVariances<double> vd = cam.variances<double>(p, level, p - V3(0, 0, 0.05 * deg));
      if (deg > 1) distance_up = distance_up && vd.lateral > prev_d.lateral && vd.depth > prev_d.depth;
      prev_d = vd;
      never_below = never_below && va.lateral >= centre.lateral && va.depth >= centre.depth * (1 - 1e-14);
    }
    CHECK(offcentre_up);
    CHECK(oblique_up);
    CHECK(distance_up);
    CHECK(never_below);
    // Off-centre at 45° (set-up b's angle, distance 1): lateral ×(1 + c_l u²), depth unchanged (c_d = 0).
    const double u45 = 1 - std::cos(45 * kDeg);
    const MarkerVariances<double> v45 = cam.variances<double>(p, level, p + V3(std::sin(45 * kDeg), 0, -std::cos(45 * kDeg)));
    CHECK_NEAR(v45.lateral / cam.f_xy, 1 + cam.offcentre_lateral * u45 * u45, 1e-9);
    CHECK_NEAR(v45.depth / cam.f_z, 1.0, 1e-12);
    // Distance law: s(d_ref) = 1, s(2 d_ref) = (1 + 4k)/(1 + k).
    const double k = cam.variance_growth;
    CHECK_NEAR(cam.variances<double>(p, level, p - V3(0, 0, 2)).depth / cam.f_z, (1 + 4 * k) / (1 + k), 1e-12);
  }

  // Visibility of a tag 1.2 m straight below a camera turned by a about body y
  // (α = a, the tag seen face-on): ≈1 on the axis, ½ on the FOV cone, ≈0
  // beyond; the planning visibility is ≥ v, ≤ 1, within ε·1e-4 of v on the
  // axis, ε (1 + cos α)/2 out of view and decreasing over [0°, 180°]; in_view
  // agrees with v > ½. A tag seen from behind is not visible.
  {
    const V4 level = quat_identity<double>();
    const V3 p(0.3, -0.2, 1.5), t = p - V3(0, 0, 1.2);
    auto turned = [](double a) { return quat_exp<double>(V3(0, a, 0)); };
    CHECK(cam.visibility<double>(p, level, t) > 0.99999);
    CHECK(std::abs(cam.planning_visibility<double>(p, level, t) - cam.visibility<double>(p, level, t)) <
          1e-4 * cam.tail_weight);
    CHECK_NEAR(cam.visibility<double>(p, turned(cam.fov_half_angle), t), 0.5, 1e-9);
    CHECK(cam.visibility<double>(p, turned(90 * kDeg), t) < 1e-10);
    bool ordered = true, bounded = true, monotone = true, consistent = true;
    double prev_plan = 2;
    for (int deg = 0; deg <= 180; ++deg) {
      const double a = deg * kDeg;
      const double v = cam.visibility<double>(p, turned(a), t), vp = cam.planning_visibility<double>(p, turned(a), t);
      ordered = ordered && vp >= v;
      bounded = bounded && v >= 0 && vp <= 1;
      monotone = monotone && vp <= prev_plan && (deg < 30 || vp < prev_plan);  // saturated at 1 near the axis
      prev_plan = vp;
      if (std::abs(a - cam.fov_half_angle) > 1e-9) consistent = consistent && (cam.in_view(p, turned(a), t) == (v > 0.5));
    }
    CHECK(ordered);
    CHECK(bounded);
    CHECK(monotone);
    CHECK(consistent);
    CHECK_NEAR(cam.planning_visibility<double>(p, turned(120 * kDeg), t),
               cam.tail_weight * (1 + std::cos(120 * kDeg)) / 2, 1e-9);
    // Tag seen from behind (camera below the ground, looking up at it): not detected.
    const V4 up = quat_exp<double>(V3(std::numbers::pi, 0, 0));
    const V3 below(0, 0, -1);
    CHECK(cam.visibility<double>(below, up, V3::Zero()) < 1e-10);
    CHECK(cam.planning_visibility<double>(below, up, V3::Zero()) < 1e-10);
    CHECK(!cam.in_view(below, up, V3::Zero()));
    CHECK(cam.in_view(V3(0, 0, 1), level, V3::Zero()));
  }

  // Recovery: a camera 2 m above the target turned θ away from it (rotation
  // about body y). d tr P/dθ > 0 for every θ in [2°, 179°] with the planning
  // information, where P = (P_lost⁻¹ + T Λ_plan)⁻¹ is the covariance after
  // T = 1 s of planned images from a lost estimate P_lost = (0.3 m)² I; without
  // the tail the gradient vanishes beyond ~70°. (At θ = 180° it is zero for any
  // smooth weight: the antipode is a critical point on the sphere.)
  {
    const V3 p(0, 0, 2), t = V3::Zero();
    auto trace_P = [&](double theta, bool planning) {
      Vec3<D1> pd = p.cast<D1>(), td = t.cast<D1>();
      const Vec4<D1> qd = quat_exp<D1>(Vec3<D1>(D1(0), D1::variable(theta, 0), D1(0)));
      const Mat3<D1> L = planning ? cam.planning_information<D1>(pd, qd, td) : cam.information<D1>(pd, qd, td);
      Mat3<D1> Linv_total = L;
      Linv_total.diagonal().array() += D1(1 / 0.09);
      return D1(Linv_total.inverse().trace());
    };
    bool increasing = true;
    double min_rel_plan = INFINITY, max_rel_plain_beyond_90 = 0;
    const double reference = trace_P(30 * kDeg, false).d(0);  // an in-view gradient, for scale
    std::printf("recovery: tr P after 1 s from P_lost = 0.09 m^2 I, d trP/dtheta at 30 deg %.3e m^2/rad\n", reference);
    for (int deg = 2; deg <= 179; ++deg) {
      const D1 plan = trace_P(deg * kDeg, true), plain = trace_P(deg * kDeg, false);
      increasing = increasing && plan.d(0) > 0;
      if (deg >= 90 && deg <= 170) {
        min_rel_plan = std::min(min_rel_plan, plan.d(0) / reference);
        max_rel_plain_beyond_90 = std::max(max_rel_plain_beyond_90, std::abs(plain.d(0)) / reference);
      }
    }
    std::printf("recovery: d trP/dtheta relative to its value at 30 deg, over 90..170 deg: planning >= %.2e, "
                "without tail <= %.2e\n",
                min_rel_plan, max_rel_plain_beyond_90);
    for (int deg : {90, 120, 150, 170, 179})
      std::printf("  theta %3d deg: d trP/dtheta %.3e m^2/rad (planning), %.3e (without tail)\n", deg,
                  trace_P(deg * kDeg, true).d(0), trace_P(deg * kDeg, false).d(0));
    CHECK(increasing);
    CHECK(min_rel_plan > 1e-4);
    CHECK(max_rel_plain_beyond_90 < 1e-8);
  }

  // Exact derivatives: Dual information, planning information, covariance,
  // inverse covariance, visibility and planning visibility against central
  // differences at random poses (in and out of view), with non-default settings
  // so every term is exercised; information_derivatives() against the same.
  {
    MarkerCamera c;
    c.offset = V3(0.05, -0.02, -0.1);
    c.mounting = quat_to_rotation<double>(quat_exp<double>(V3(0.2, -0.1, 0.3))) * Camera::downward();
    c.offcentre_depth = 4;
    c.angle_order = 3;
    c.marker_normal = V3(0.3, 0.1, 1).normalized();
    c.tail_weight = 0.2;
    CHECK(c.validate() == MarkerCameraStatus::ok);
    for (const MarkerCamera* m : {&cam, static_cast<const MarkerCamera*>(&c)}) {
      std::mt19937 rng(11);
      std::uniform_real_distribution<double> u(-1, 1);
      double worst[6] = {0, 0, 0, 0, 0, 0}, worst_closed = 0;
      for (int k = 0; k < 40; ++k) {
        Vec<double, 10> z;
        const double spin = k < 20 ? 0.5 : 2.5;  // the second half looks away from the target
        z << 0.8 * u(rng), 0.8 * u(rng), 1.2 + 0.3 * u(rng),
            quat_exp<double>(V3(spin * u(rng), spin * u(rng), u(rng))), 0.2 * u(rng), 0.2 * u(rng), 0.1 * u(rng);
        const double fx = m->f_xy;
        auto as9 = [](const auto& M) {
          using S = typename std::decay_t<decltype(M)>::Scalar;
          return Vec<S, 9>(Eigen::Map<const Vec<S, 9>>(M.data()));
        };
        auto info = [&](const auto& zz) {
          using S = typename std::decay_t<decltype(zz)>::Scalar;
          return Vec<S, 9>(as9(m->information<S>(zz.template head<3>(), zz.template segment<4>(3), zz.template tail<3>())) * S(fx));
        };
        auto plan = [&](const auto& zz) {
          using S = typename std::decay_t<decltype(zz)>::Scalar;
          return Vec<S, 9>(as9(m->planning_information<S>(zz.template head<3>(), zz.template segment<4>(3),
                                                          zz.template tail<3>())) * S(fx));
        };
        auto cov = [&](const auto& zz) {
          using S = typename std::decay_t<decltype(zz)>::Scalar;
          return Vec<S, 9>(as9(m->covariance<S>(zz.template head<3>(), zz.template segment<4>(3), zz.template tail<3>())) *
                           S(1 / m->f_z));
        };
        auto icov = [&](const auto& zz) {
          using S = typename std::decay_t<decltype(zz)>::Scalar;
          return Vec<S, 9>(as9(m->inverse_covariance<S>(zz.template head<3>(), zz.template segment<4>(3),
                                                        zz.template tail<3>())) * S(fx));
        };
        auto vis = [&](const auto& zz) {
          using S = typename std::decay_t<decltype(zz)>::Scalar;
          Vec<S, 9> y = Vec<S, 9>::Zero();
          y(0) = m->visibility<S>(zz.template head<3>(), zz.template segment<4>(3), zz.template tail<3>());
          y(1) = m->planning_visibility<S>(zz.template head<3>(), zz.template segment<4>(3), zz.template tail<3>());
          return y;
        };
        auto check_map = [&](auto f, double& w) {
          const Mat<double, 9, 10> J = dual_jacobian(f, z);
          auto fd = [&](const Vec<double, 10>& zz) { return f(zz); };
          w = std::max(w, cotrack_test::max_fd_error(fd, z, J));
          return J;
        };
        const Mat<double, 9, 10> Ji = check_map(info, worst[0]);
        const Mat<double, 9, 10> Jp = check_map(plan, worst[1]);
        check_map(cov, worst[2]);
        check_map(icov, worst[3]);
        check_map(vis, worst[4]);
        // information_derivatives() value and Jacobian against the Dual ones.
        for (int which = 0; which < 2; ++which) {
          const InformationDerivatives id = which == 0
                                                ? m->information_derivatives(z.head<3>(), z.segment<4>(3), z.tail<3>())
                                                : m->planning_information_derivatives(z.head<3>(), z.segment<4>(3), z.tail<3>());
          const Mat<double, 9, 10>& J = which == 0 ? Ji : Jp;
          CHECK(id.status == CameraGeometry::ok);
          CHECK_MATRIX_NEAR(as9(M3(id.value * fx)), which == 0 ? info(z) : plan(z), 1e-12);
          for (int j = 0; j < 10; ++j)
            worst_closed = std::max(worst_closed, (as9(M3(id.d[static_cast<std::size_t>(j)] * fx)) - J.col(j)).cwiseAbs().maxCoeff());
          // and against central differences of the double information.
          Mat<double, 9, 10> Jid;
          for (int j = 0; j < 10; ++j) Jid.col(j) = as9(M3(id.d[static_cast<std::size_t>(j)] * fx));
          auto fd = [&](const Vec<double, 10>& zz) { return which == 0 ? info(zz) : plan(zz); };
          worst[5] = std::max(worst[5], cotrack_test::max_fd_error(fd, z, Jid));
        }
      }
      std::printf("%s settings: worst FD error info %.1e, planning info %.1e, R %.1e, R^-1 %.1e, visibilities %.1e, "
                  "information_derivatives %.1e\n",
                  m == &cam ? "default" : "varied", worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]);
      for (double w : worst) CHECK(w < 1e-5);
      CHECK(worst_closed < 1e-12);
    }
  }

  // Degenerate input: exactly zero information (and derivatives), never NaN,
  // named by check() and the status out-parameter.
  {
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    const V4 level = quat_identity<double>();
    const V3 p(0, 0, 1);
    CameraGeometry g = CameraGeometry::ok;
    CHECK(cam.check(p, level, V3::Zero()) == CameraGeometry::ok);

    CHECK(cam.check(p, level, p) == CameraGeometry::camera_at_target);
    CHECK(cam.information<double>(p, level, p, &g).isZero(0.0));
    CHECK(g == CameraGeometry::camera_at_target);
    g = CameraGeometry::ok;
    CHECK(cam.planning_information<double>(p, level, p + V3(1e-4, 0, 0), &g).isZero(0.0));
    CHECK(g == CameraGeometry::camera_at_target);
    CHECK_MATRIX_NEAR(cam.covariance<double>(p, level, p), cam.fallback_variance() * M3::Identity(), 0.0);
    CHECK_MATRIX_NEAR(cam.inverse_covariance<double>(p, level, p), M3::Identity() / cam.fallback_variance(), 0.0);
    CHECK(cam.fallback_variance() >= cam.covariance<double>(V3(0, 0, 1), quat_exp<double>(V3(2.5, 0, 0)), V3::Zero())
                                         .diagonal()
                                         .maxCoeff() /
                                     cam.variance_scale(1.0));
    CHECK(cam.visibility<double>(p, level, p) == 0.0 && cam.planning_visibility<double>(p, level, p) == 0.0);
    CHECK(!cam.in_view(p, level, p));

    CHECK(cam.check(V3(nan, 0, 1), level, V3::Zero()) == CameraGeometry::non_finite_input);
    CHECK(cam.check(p, V4(nan, 0, 0, 0), V3::Zero()) == CameraGeometry::non_finite_input);
    CHECK(cam.check(p, level, V3(0, inf, 0)) == CameraGeometry::non_finite_input);
    const M3 In = cam.planning_information<double>(p, V4(nan, 0, 0, 0), V3::Zero(), &g);
    CHECK(g == CameraGeometry::non_finite_input);
    CHECK(In.allFinite() && In.isZero(0.0));
    CHECK(cam.covariance<double>(V3(nan, 0, 1), level, V3::Zero()).allFinite());
    CHECK(cam.visibility<double>(V3(nan, 0, 1), level, V3::Zero()) == 0.0);
    CHECK(!cam.in_view(V3(nan, 0, 1), level, V3::Zero()));

    CHECK(cam.check(p, V4::Zero(), V3::Zero()) == CameraGeometry::degenerate_attitude);
    CHECK(cam.information<double>(p, V4::Zero(), V3::Zero(), &g).isZero(0.0));
    CHECK(g == CameraGeometry::degenerate_attitude);

    for (const InformationDerivatives& id :
         {cam.information_derivatives(p, level, p), cam.planning_information_derivatives(p, V4::Zero(), V3::Zero()),
          cam.information_derivatives(V3(inf, 0, 0), level, V3::Zero())}) {
      CHECK(id.status != CameraGeometry::ok);
      bool zero = id.value.isZero(0.0);
      for (const M3& d : id.d) zero = zero && d.isZero(0.0);
      CHECK(zero);
    }

    // Dual evaluation at the target: zero value and zero derivatives.
    Vec3<D10> pd, td;
    Vec4<D10> qd;
    for (int i = 0; i < 3; ++i) pd(i) = D10::variable(p(i), i);
    for (int i = 0; i < 4; ++i) qd(i) = D10::variable(level(i), 3 + i);
    for (int i = 0; i < 3; ++i) td(i) = D10::variable(p(i), 7 + i);
    const Mat3<D10> Id = cam.planning_information<D10>(pd, qd, td);
    bool all_zero = true;
    for (int i = 0; i < 9; ++i) all_zero = all_zero && Id(i).a == 0 && Id(i).d.isZero(0.0);
    CHECK(all_zero);
    CHECK(std::string(to_string(CameraGeometry::camera_at_target)).find("target") != std::string::npos);
    CHECK(std::string(to_string(CameraGeometry::degenerate_attitude)).find("quaternion") != std::string::npos);
  }

  // Settings validation names each bad setting.
  {
    auto status = [](auto edit) {
      MarkerCamera c;
      edit(c);
      return c.validate();
    };
    CHECK(status([](MarkerCamera& c) { c.f_z = 0; }) == MarkerCameraStatus::invalid_variance);
    CHECK(status([](MarkerCamera& c) { c.variance_growth = -1; }) == MarkerCameraStatus::invalid_variance_growth);
    CHECK(status([](MarkerCamera& c) { c.reference_distance = 0; }) == MarkerCameraStatus::invalid_reference_distance);
    CHECK(status([](MarkerCamera& c) { c.oblique_lateral = -1; }) == MarkerCameraStatus::invalid_angle_terms);
    CHECK(status([](MarkerCamera& c) { c.offcentre_depth = NAN; }) == MarkerCameraStatus::invalid_angle_terms);
    CHECK(status([](MarkerCamera& c) { c.angle_order = 0; }) == MarkerCameraStatus::invalid_angle_order);
    CHECK(status([](MarkerCamera& c) { c.marker_normal = V3(0, 0, 2); }) == MarkerCameraStatus::invalid_marker_normal);
    CHECK(status([](MarkerCamera& c) { c.mounting(2, 2) = 1; }) == MarkerCameraStatus::invalid_mounting);
    CHECK(status([](MarkerCamera& c) { c.offset(0) = INFINITY; }) == MarkerCameraStatus::invalid_offset);
    CHECK(status([](MarkerCamera& c) { c.fov_half_angle = 4; }) == MarkerCameraStatus::invalid_fov);
    CHECK(status([](MarkerCamera& c) { c.facing_sharpness = 0; }) == MarkerCameraStatus::invalid_facing);
    CHECK(status([](MarkerCamera& c) { c.tail_weight = 1; }) == MarkerCameraStatus::invalid_tail);
    CHECK(status([](MarkerCamera& c) { c.min_distance = 0; }) == MarkerCameraStatus::invalid_min_distance);
    CHECK(std::string(to_string(MarkerCameraStatus::invalid_marker_normal)).find("unit") != std::string::npos);
  }

  // No heap allocation when the NMPC evaluates the information (double, Dual,
  // and the Jacobian through information_derivatives).
  {
    CHECK(cotrack_test::allocation_counter_works());  // the check below is not blind
    const V4 q = quat_exp<double>(V3(0.1, -0.2, 0.3));
    const V3 p(0.2, 0.1, 1.8), t(-0.1, 0.3, 0);
    Vec3<D10> pd, td;
    Vec4<D10> qd;
    for (int i = 0; i < 3; ++i) pd(i) = D10::variable(p(i), i);
    for (int i = 0; i < 4; ++i) qd(i) = D10::variable(q(i), 3 + i);
    for (int i = 0; i < 3; ++i) td(i) = D10::variable(t(i), 7 + i);
    cotrack_test::AllocationCounter count;
    const Mat3<D10> Ld = cam.planning_information<D10>(pd, qd, td);
    const M3 L = cam.information<double>(p, q, t);
    const InformationDerivatives id = cam.planning_information_derivatives(p, q, t);
    CHECK(count.allocations() == 0);
    CHECK(std::isfinite(Ld(0, 0).a) && L.allFinite() && id.value.allFinite());
  }

  return cotrack_test::report("marker_camera");
}
