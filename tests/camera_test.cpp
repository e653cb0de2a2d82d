// Specification of model/camera.hpp: the covariance R = f_xy I + (f_z - f_xy) r rᵀ
// (eigen-structure, closed-form inverse, distance law, thesis table 6.2
// calibration), the smooth visibility (≈1 on the axis, ½ on the FOV cone, ≈0
// beyond, monotone), the hard in-view test, fusion of orthogonal versus parallel
// rays, the planning visibility's out-of-view tail (a gradient towards a target
// far outside the view, none inside it), exact derivatives against central
// differences, and degenerate input (camera at the target, NaN pose, zero
// quaternion) that never yields NaN.
#include <cotrack/math/dual.hpp>
#include <cotrack/math/quaternion.hpp>
#include <cotrack/model/camera.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "alloc_counter.hpp"
#include "check.hpp"
#include "derivative_check.hpp"

using namespace cotrack;
using V3 = Vec3<double>;
using V4 = Vec4<double>;
using M3 = Mat3<double>;
using D10 = Dual<double, 10>;

template Mat3<double> Camera::information<double>(const V3&, const V4&, const V3&, CameraGeometry*) const;
template Mat3<D10> Camera::information<D10>(const Vec3<D10>&, const Vec4<D10>&, const Vec3<D10>&,
                                            CameraGeometry*) const;
template D10 Camera::planning_visibility<D10>(const Vec3<D10>&, const Vec4<D10>&, const Vec3<D10>&) const;
template D10 Camera::visibility<D10>(const Vec3<D10>&, const Vec4<D10>&, const Vec3<D10>&) const;
template Mat3<D10> Camera::covariance<D10>(const Vec3<D10>&, const Vec3<D10>&) const;
template Mat3<D10> Camera::inverse_covariance<D10>(const Vec3<D10>&, const Vec3<D10>&) const;
template Mat3<D10> Camera::covariance<D10>(const Vec3<D10>&, const Vec4<D10>&, const Vec3<D10>&) const;
template Vec3<float> Camera::center<float>(const Vec3<float>&, const Vec4<float>&) const;

namespace {
constexpr double kDeg = std::numbers::pi / 180;

V3 random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  V3 r(n(rng), n(rng), n(rng));
  return r / r.norm();
}

// Target at distance d, angle theta from the straight-down ray of a level body at p.
V3 target_at_angle(const V3& p, double theta, double d = 1.5) {
  return p + d * V3(std::sin(theta), 0, -std::cos(theta));
}

bool finite(const M3& m) { return m.allFinite(); }
}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());  // the zero-allocation checks below are not blind
  const Camera cam;
  CHECK(cam.validate() == CameraStatus::ok);
  CHECK_NEAR(cam.f_z / cam.f_xy, 100.0, 1e-12);
  const V4 level = quat_identity<double>();

  // Table 6.2, static test A: level camera 1 m above the target, tr R ≈ 2.80e-3 m².
  {
    const M3 R = cam.covariance<double>(V3(0, 0, 1), V3::Zero());
    CHECK_NEAR(R.trace(), 2.80e-3, 1e-5);
    CHECK_NEAR(R(2, 2), cam.f_z, 1e-18);
    CHECK_NEAR(R(0, 0), cam.f_xy, 1e-18);
  }

  // R symmetric positive definite, eigenvalues (f_xy, f_xy, f_z) s(d), r the f_z
  // eigenvector, R R⁻¹ = I, with and without distance growth.
  {
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> dist(0.3, 4);
    for (double growth : {0.0, 0.7}) {
      Camera c;
      c.variance_growth = growth;
      for (int k = 0; k < 20; ++k) {
        const V3 r = random_unit(rng);
        const double d = dist(rng);
        const V3 cc(0.1 * k, -0.2, 1.0);
        const V3 t = cc + d * r;
        const M3 R = c.covariance<double>(cc, t);
        const M3 Ri = c.inverse_covariance<double>(cc, t);
        const double s = (1 + growth * d * d) / (1 + growth);
        CHECK_MATRIX_NEAR(R, R.transpose(), 0.0);
        const Eigen::SelfAdjointEigenSolver<M3> eig(R);
        CHECK_NEAR(eig.eigenvalues()(0), s * c.f_xy, 1e-15);
        CHECK_NEAR(eig.eigenvalues()(1), s * c.f_xy, 1e-15);
        CHECK_NEAR(eig.eigenvalues()(2), s * c.f_z, 1e-15);
        CHECK_MATRIX_NEAR(R * r, s * c.f_z * r, 1e-15);
        CHECK_MATRIX_NEAR(R * Ri, M3::Identity(), 1e-11);
        CHECK_MATRIX_NEAR(Ri, R.inverse(), 1e-9 * Ri.norm());
      }
    }
  }

  // Distance law: s(d_ref) = 1; s(2 d_ref) = (1 + 4k)/(1 + k); large k → d².
  // (Table 6.2 B/A, 5.62e-3 / 2.80e-3 = 2.007 at d² = 2, matches the d² limit.)
  {
    Camera c;
    c.variance_growth = 2;
    const M3 R1 = c.covariance<double>(V3(0, 0, 1), V3::Zero());
    CHECK_MATRIX_NEAR(R1, cam.covariance<double>(V3(0, 0, 1), V3::Zero()), 1e-18);
    const M3 R2 = c.covariance<double>(V3(0, 0, 2), V3::Zero());
    CHECK_NEAR(R2.trace() / R1.trace(), 3.0, 1e-12);
    c.variance_growth = 1e9;
    const double ratio = c.covariance<double>(V3(1, 0, 1), V3::Zero()).trace() / R1.trace();
    CHECK_NEAR(ratio, 2.0, 1e-8);
  }

  // Image-angle terms (the marker camera's): the pose covariance's eigenvalues are
  // s f_xy L (twice) and s f_z D along the ray, with L = (1 + c_l u_α^m)(1 + o_l u_φ^m)
  // and D likewise, at thesis figure 6.10's set-ups c (level at x = 1 m, 1 m up:
  // α = 45°, φ = 0) and d (tilted 45° onto the target: α = 0, φ = 45°); without
  // terms it equals the distance-only covariance; the information is v_plan R⁻¹ with
  // R⁻¹ from Eigen's inverse and R the levelled body's; a flat tag seen obliquely
  // costs, whatever the ray.
  {
    Camera c;
    c.variance_growth = 2;
    c.offcentre_lateral = 3;
    c.offcentre_depth = 20;
    c.oblique_lateral = 500;
    c.oblique_depth = 10;
    CHECK(c.has_angle_terms());
    CHECK(c.validate() == CameraStatus::ok);
    const V3 target = V3::Zero(), p(1, 0, 1);
    const double u45 = 1 - std::cos(std::numbers::pi / 4), s = c.variance_scale(2.0);
    const V4 tilted = quat_exp<double>(V3(0, std::numbers::pi / 4, 0));  // axis towards -x, onto the target
    struct Expected {
      V4 q;
      double lateral, depth;
    };
    for (const Expected& e : {Expected{quat_identity<double>(), (1 + 3 * u45 * u45), (1 + 20 * u45 * u45)},
                              Expected{tilted, (1 + 500 * u45 * u45), (1 + 10 * u45 * u45)}}) {
      const M3 R = c.covariance<double>(p, e.q, target);
      CHECK((R - R.transpose()).norm() < 1e-18);
      Eigen::SelfAdjointEigenSolver<M3> eig(R);
      CHECK_NEAR(eig.eigenvalues()(0) / (s * c.f_xy), e.lateral, 1e-9);
      CHECK_NEAR(eig.eigenvalues()(1) / (s * c.f_xy), e.lateral, 1e-9);
      CHECK_NEAR(eig.eigenvalues()(2) / (s * c.f_z), e.depth, 1e-9);
      const V3 r = (target - p).normalized();
      CHECK_MATRIX_NEAR(R * r, r * (s * c.f_z * e.depth), 1e-15);
      // The planning information takes the angles of the levelled body (for a tilt
      // about y: the level body), so it does not reward tilting the camera.
      const M3 R_level = c.covariance<double>(p, quat_identity<double>(), target);
      const M3 info = c.information<double>(p, e.q, target);
      CHECK_MATRIX_NEAR(info * c.f_xy, R_level.inverse() * (c.planning_visibility<double>(p, e.q, target) * c.f_xy),
                        1e-9);
    }
    // Same places, so the ray against the tag normal is 45° in both: d's lateral
    // variance (the smallest eigenvalue) is worse all the same.
    auto lateral = [&](const V4& q) { return Eigen::SelfAdjointEigenSolver<M3>(c.covariance<double>(p, q, target)).eigenvalues()(0); };
    CHECK(lateral(tilted) > 10 * lateral(quat_identity<double>()));
    Camera plain = c;
    plain.offcentre_lateral = plain.offcentre_depth = plain.oblique_lateral = plain.oblique_depth = 0;
    CHECK(!plain.has_angle_terms());
    CHECK_MATRIX_NEAR(plain.covariance<double>(p, tilted, target), plain.covariance<double>(p, target), 1e-15);
    CHECK_NEAR(plain.fallback_variance(), plain.f_z, 0);
    CHECK_MATRIX_NEAR(c.covariance<double>(p, tilted, p), M3::Identity() * c.fallback_variance(), 0);
    Camera bad = c;
    bad.oblique_depth = -1;
    CHECK(bad.validate() == CameraStatus::invalid_angle_terms);
    bad = c;
    bad.angle_order = 0;
    CHECK(bad.validate() == CameraStatus::invalid_angle_terms);
    bad = c;
    bad.marker_normal = V3(0, 0, 2);
    CHECK(bad.validate() == CameraStatus::invalid_marker_normal);
  }

  // Visibility of a level, downward camera: ≈1 on the axis, ½ on the cone,
  // ≈0 beyond, monotone in between, within [0, 1]; in_view agrees with v ≥ ½.
  {
    const V3 p(0.3, -0.2, 1.5);
    CHECK(cam.visibility<double>(p, level, target_at_angle(p, 0)) > 0.99999);
    CHECK_NEAR(cam.visibility<double>(p, level, target_at_angle(p, cam.fov_half_angle)), 0.5, 1e-12);
    CHECK(cam.visibility<double>(p, level, target_at_angle(p, cam.fov_half_angle + 10 * kDeg)) < 0.005);
    CHECK(cam.visibility<double>(p, level, target_at_angle(p, 90 * kDeg)) < 1e-10);
    double previous = 1.0;
    bool monotone = true, bounded = true, consistent = true;
    for (int deg = 0; deg <= 180; ++deg) {
      const double theta = deg * kDeg;
      const V3 t = target_at_angle(p, theta, 0.5 + deg * 0.01);
      const double v = cam.visibility<double>(p, level, t);
      monotone = monotone && v <= previous;
      bounded = bounded && v >= 0 && v <= 1;
      if (std::abs(theta - cam.fov_half_angle) > 1e-9) consistent = consistent && (cam.in_view(p, level, t) == (v > 0.5));
      previous = v;
    }
    CHECK(monotone);
    CHECK(bounded);
    CHECK(consistent);
  }

  // Planning visibility v_plan = v + ε (1 - v)(1 + cos θ)/2: at least v, at most
  // 1, decreasing over 0-180°, within 1e-5 of v up to 30° off the axis (the
  // tail is off where v ≈ 1), ε/2 at 90°; ε = 0 gives v. The information is v_plan R⁻¹.
  {
    const V3 p(0.3, -0.2, 1.5);
    const double eps = cam.out_of_view_tail;
    CHECK(eps > 0);
    double previous = 1.0;
    bool monotone = true, bounded = true, inside_equal = true;
    for (int deg = 0; deg <= 180; ++deg) {
      const V3 t = target_at_angle(p, deg * kDeg, 0.5 + deg * 0.01);
      const double v = cam.visibility<double>(p, level, t), vp = cam.planning_visibility<double>(p, level, t);
      monotone = monotone && vp <= previous;
      bounded = bounded && vp >= v && vp <= 1;
      if (deg <= 30) inside_equal = inside_equal && std::abs(vp - v) < 1e-5;
      previous = vp;
    }
    CHECK(monotone);
    CHECK(bounded);
    CHECK(inside_equal);
    CHECK_NEAR(cam.planning_visibility<double>(p, level, target_at_angle(p, 90 * kDeg)), eps / 2, 1e-9);
    const V3 behind = target_at_angle(p, 150 * kDeg);
    CHECK_MATRIX_NEAR(cam.information<double>(p, level, behind),
                      cam.planning_visibility<double>(p, level, behind) * cam.inverse_covariance<double>(p, behind),
                      1e-9);
    Camera no_tail;
    no_tail.out_of_view_tail = 0;
    CHECK(no_tail.planning_visibility<double>(p, level, behind) == no_tail.visibility<double>(p, level, behind));
  }

  // The tail's purpose: a level camera 2 m up, the target 6 m to the side (72°
  // off the axis, outside the 50° cone). Moving the body towards the target
  // raises the information: with the tail d tr(Λ)/dx is above 1 % of its value
  // with the target near the cone (1.6 m to the side); without it, it is below
  // 1e-3 of that (the logistic's e^{-κ Δcos}). Tilting the camera towards the
  // target gains far less than moving: the tail uses the level axis.
  {
    const V3 target(6, 0, 0);
    auto rate = [&](const Camera& c, const V3& p, const V3& dp, const V3& dphi) {
      const double h = 1e-6;
      auto tr = [&](double e) { return c.information<double>(p + e * dp, quat_exp<double>(e * dphi), target).trace(); };
      return (tr(h) - tr(-h)) / (2 * h);
    };
    Camera no_tail = cam;
    no_tail.out_of_view_tail = 0;
    const V3 x(1, 0, 0), none = V3::Zero(), tilt(0, -1, 0);  // a rotation about -y turns the axis towards +x
    const double near_cone = rate(cam, V3(4.4, 0, 2), x, none);
    const double far = rate(cam, V3(0, 0, 2), x, none);
    CHECK(near_cone > 0);
    CHECK(far > 0.01 * near_cone);
    CHECK(std::abs(rate(no_tail, V3(0, 0, 2), x, none)) < 1e-3 * near_cone);
    CHECK(std::abs(rate(cam, V3(0, 0, 2), none, tilt)) < 0.1 * far);  // per rad of tilt against per m
    std::printf("camera tail: d tr(info)/dx far %.2e, near the cone %.2e, without tail %.2e; per rad of tilt %.2e\n",
                far, near_cone, rate(no_tail, V3(0, 0, 2), x, none), rate(cam, V3(0, 0, 2), none, tilt));
  }

  // Level visibility (the lost-target pull's gate): the visibility of the same
  // camera on the body turned level about the vertical, its heading kept, with
  // the given half angle. Checked against visibility() on a body built level by
  // hand (a yaw-only quaternion), at tilted attitudes and a tilted, offset
  // mounting whose level axis depends on the heading.
  {
    Camera c;
    c.mounting = quat_to_rotation<double>(quat_exp<double>(V3(0.4, -0.2, 0.1))) * Camera::downward();
    c.offset = V3(0.1, -0.05, 0.02);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    double worst = 0;
    int seen = 0, missed = 0;
    for (int k = 0; k < 50; ++k) {
      const double yaw = 3 * u(rng);
      const V4 q = quat_multiply<double>(quat_exp<double>(V3(0, 0, yaw)), quat_exp<double>(V3(0.5 * u(rng), 0.5 * u(rng), 0)));
      const V4 q_level = quat_exp<double>(V3(0, 0, yaw));
      const V3 p(u(rng), u(rng), 2);
      const V3 t(3 * u(rng), 3 * u(rng), 0);
      Camera narrow = c;
      narrow.fov_half_angle = 30 * kDeg;
      // level_visibility's ray starts at the real camera centre: the target is
      // shifted so that it is the levelled body's ray.
      const V3 shifted = t + c.center<double>(p, q) - c.center<double>(p, q_level);
      const double v = c.level_visibility(p, q, shifted, 30 * kDeg);
      const double expected = narrow.visibility<double>(p, q_level, t);
      worst = std::max(worst, std::abs(v - expected));
      seen += expected > 0.9;
      missed += expected < 0.1;
    }
    CHECK(worst < 1e-12);
    CHECK(seen > 3 && missed > 3);  // both sides of the cone occur
    std::printf("level visibility: worst difference from the levelled body's visibility %.1e (%d seen, %d missed)\n",
                worst, seen, missed);
  }

  // Hard FOV: straight below a level downward camera is in view; behind (above) is not.
  {
    const V3 p(1, 2, 3);
    CHECK(cam.in_view(p, level, V3(1, 2, 0)));
    CHECK(!cam.in_view(p, level, V3(1, 2, 5)));
    CHECK(cam.check(p, level, V3(1, 2, 0)) == CameraGeometry::ok);
    // Rolling by 45° about body x moves the cone: a target 45° to the +y side
    // comes to the centre; rolling the other way puts it 90° off the axis.
    const V4 rolled = quat_exp<double>(V3(45 * kDeg, 0, 0));
    const V3 side = p + V3(0, 3, -3);
    CHECK(cam.in_view(p, level, side));
    CHECK(!cam.in_view(p, quat_exp<double>(V3(-45 * kDeg, 0, 0)), side));
    CHECK(cam.visibility<double>(p, rolled, side) > 0.99999);
  }

  // Fusion: Σ v_i R_i⁻¹ of two orthogonal rays (agents at ±45°) has a much smaller
  // covariance trace than two parallel rays at the same angle.
  {
    const V3 t = V3::Zero();
    const M3 L_orth = cam.information<double>(V3(1, 0, 1), level, t) + cam.information<double>(V3(-1, 0, 1), level, t);
    const M3 L_par = cam.information<double>(V3(1, 0, 1), level, t) + cam.information<double>(V3(2, 0, 2), level, t);
    const double tr_orth = L_orth.inverse().trace(), tr_par = L_par.inverse().trace();
    CHECK(tr_orth < tr_par / 10);
    // Closed-form cross-check with v = 1: orthogonal gives f_xy f_z / (f_xy + f_z) twice plus f_xy / 2.
    const M3 G_orth = cam.inverse_covariance<double>(V3(1, 0, 1), t) + cam.inverse_covariance<double>(V3(-1, 0, 1), t);
    const double fx = cam.f_xy, fz = cam.f_z;
    CHECK_NEAR(G_orth.inverse().trace(), 2 * fx * fz / (fx + fz) + fx / 2, 1e-15);
  }

  // Camera centre with an offset, and a forward-looking mounting.
  {
    Camera fwd;
    fwd.offset = V3(0.1, 0, -0.05);
    fwd.mounting << 0, 0, 1,
                   -1, 0, 0,
                    0, -1, 0;  // camera z = body x
    CHECK(fwd.validate() == CameraStatus::ok);
    const V4 q = quat_exp<double>(V3(0.1, -0.2, 0.8));
    const V3 p(1, 2, 3);
    CHECK_MATRIX_NEAR(fwd.center<double>(p, q), p + quat_to_rotation<double>(q) * fwd.offset, 1e-15);
    const V3 ahead = fwd.center<double>(p, q) + 2.0 * (quat_to_rotation<double>(q) * V3(1, 0, 0));
    CHECK(fwd.visibility<double>(p, q, ahead) > 0.99999);
    CHECK(fwd.in_view(p, q, ahead));
    const V3 below = fwd.center<double>(p, q) - 2.0 * (quat_to_rotation<double>(q) * V3(0, 0, 1));
    CHECK(!fwd.in_view(p, q, below));
  }

  // Exact derivatives: Dual information, visibility and covariance against central
  // differences at random poses (scaled by f_xy so entries are O(1)), without and
  // with the image-angle terms (order 2, and order 3 with a tilted tag).
  for (int variant = 0; variant < 3; ++variant) {
    Camera c;
    c.variance_growth = 0.5;
    c.offset = V3(0.05, -0.02, -0.1);
    c.mounting = quat_to_rotation<double>(quat_exp<double>(V3(0.2, -0.1, 0.3))) * Camera::downward();
    if (variant > 0) {
      c.offcentre_lateral = 3;
      c.offcentre_depth = 20;
      c.oblique_lateral = 500;
      c.oblique_depth = 10;
    }
    if (variant == 2) {
      c.angle_order = 3;
      c.marker_normal = V3(0.3, -0.2, 1).normalized();
    }
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-1, 1);
    double worst_info = 0, worst_vis = 0, worst_cov = 0;
    for (int k = 0; k < 30; ++k) {
      Vec<double, 10> z;
      z << 0.8 * u(rng), 0.8 * u(rng), 1.2 + 0.3 * u(rng), quat_exp<double>(V3(0.4 * u(rng), 0.4 * u(rng), u(rng))),
          0.2 * u(rng), 0.2 * u(rng), 0.1 * u(rng);
      auto info = [&](const auto& zz) {
        using S = typename std::decay_t<decltype(zz)>::Scalar;
        const Mat3<S> I = c.information<S>(zz.template head<3>(), zz.template segment<4>(3), zz.template tail<3>());
        return Vec<S, 9>(Eigen::Map<const Vec<S, 9>>(I.data()) * S(c.f_xy));
      };
      auto vis = [&](const auto& zz) {
        using S = typename std::decay_t<decltype(zz)>::Scalar;
        return Vec<S, 1>(c.visibility<S>(zz.template head<3>(), zz.template segment<4>(3), zz.template tail<3>()));
      };
      auto cov = [&](const auto& zz) {
        using S = typename std::decay_t<decltype(zz)>::Scalar;
        const Mat3<S> R = c.covariance<S>(zz.template head<3>(), zz.template segment<4>(3), zz.template tail<3>());
        return Vec<S, 9>(Eigen::Map<const Vec<S, 9>>(R.data()) * S(1 / c.f_xy));
      };
      Vec<D10, 10> zd;
      for (int i = 0; i < 10; ++i) zd(i) = D10::variable(z(i), i);
      const Vec<D10, 9> yi = info(zd);
      const Vec<D10, 1> yv = vis(zd);
      const Vec<D10, 9> yc = cov(zd);
      Mat<double, 9, 10> Ji, Jc;
      Mat<double, 1, 10> Jv;
      for (int r = 0; r < 9; ++r) {
        Ji.row(r) = yi(r).d.transpose();
        Jc.row(r) = yc(r).d.transpose();
      }
      Jv.row(0) = yv(0).d.transpose();
      auto info_d = [&](const Vec<double, 10>& zz) { return info(zz); };
      auto vis_d = [&](const Vec<double, 10>& zz) { return vis(zz); };
      auto cov_d = [&](const Vec<double, 10>& zz) { return cov(zz); };
      worst_info = std::max(worst_info, cotrack_test::max_fd_error(info_d, z, Ji));
      worst_vis = std::max(worst_vis, cotrack_test::max_fd_error(vis_d, z, Jv));
      worst_cov = std::max(worst_cov, cotrack_test::max_fd_error(cov_d, z, Jc));
      Vec<double, 9> values;
      for (int r = 0; r < 9; ++r) values(r) = yi(r).a;
      CHECK_MATRIX_NEAR(values, info_d(z), 1e-12);

      // Closed-form derivatives agree with the Dual ones (both scaled by f_xy).
      const InformationDerivatives id = c.information_derivatives(z.head<3>(), z.segment<4>(3), z.tail<3>());
      CHECK(id.status == CameraGeometry::ok);
      const Mat3<double> value_scaled = id.value * c.f_xy;
      const Vec<double, 9> value_vec = Eigen::Map<const Vec<double, 9>>(value_scaled.data());
      CHECK_MATRIX_NEAR(value_vec, values, 1e-12);
      double worst_closed = 0;
      for (int k = 0; k < 10; ++k) {
        const Mat3<double> dk = id.d[static_cast<std::size_t>(k)] * c.f_xy;
        const Vec<double, 9> col = Eigen::Map<const Vec<double, 9>>(dk.data());
        worst_closed = std::max(worst_closed, (col - Ji.col(k)).cwiseAbs().maxCoeff() / std::max(1.0, Ji.col(k).cwiseAbs().maxCoeff()));
      }
      CHECK(worst_closed < 1e-12);
    }
    CHECK(worst_info < 1e-6);
    CHECK(worst_vis < 1e-6);
    CHECK(worst_cov < 1e-6);
    std::printf("camera derivatives (variant %d): worst FD error info %.1e, visibility %.1e, covariance %.1e\n", variant, worst_info,
                worst_vis, worst_cov);
  }

  // Closed-form derivatives out of view, where only the tail carries them:
  // against central differences of information() at targets 70-170° off the
  // axis, with a tilted mounting so that the level axis depends on the heading.
  {
    Camera c;
    c.variance_growth = 3;
    c.mounting = quat_to_rotation<double>(quat_exp<double>(V3(0.5, -0.3, 0.2))) * Camera::downward();  // heading matters
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(-1, 1);
    double worst = 0, smallest_gradient = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 20; ++k) {
      const V3 p(u(rng), u(rng), 2 + 0.2 * u(rng));
      const V4 q = quat_exp<double>(V3(0.3 * u(rng), 0.3 * u(rng), u(rng)));
      const double theta = (120 + 50 * u(rng)) * kDeg;
      const V3 t = c.center<double>(p, q) + quat_to_rotation<double>(q) * V3(std::sin(theta), 0, -std::cos(theta)) * 2.0;
      Vec<double, 10> z;
      z << p, q, t;
      auto info_d = [&](const Vec<double, 10>& zz) {
        const M3 I = c.information<double>(zz.head<3>(), zz.segment<4>(3), zz.tail<3>()) * c.f_xy;
        return Vec<double, 9>(Eigen::Map<const Vec<double, 9>>(I.data()));
      };
      const InformationDerivatives id = c.information_derivatives(p, q, t);
      Mat<double, 9, 10> J;
      for (int j = 0; j < 10; ++j) {
        const M3 dj = id.d[static_cast<std::size_t>(j)] * c.f_xy;
        J.col(j) = Eigen::Map<const Vec<double, 9>>(dj.data());
      }
      worst = std::max(worst, cotrack_test::max_fd_error(info_d, z, J));
      smallest_gradient = std::min(smallest_gradient, J.leftCols<3>().cwiseAbs().maxCoeff());
    }
    CHECK(worst < 1e-6);
    CHECK(smallest_gradient > 1e-4);  // the position gradient is there, not vanishing
    std::printf("camera out-of-view derivatives: worst FD error %.1e, smallest position gradient %.1e\n", worst,
                smallest_gradient);
  }

  // Bad input: reported by check() and the status out-parameter; no NaN escapes.
  {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const V3 p(0, 0, 1);
    CameraGeometry g = CameraGeometry::ok;

    // Camera centre at the target.
    CHECK(cam.check(p, level, p) == CameraGeometry::camera_at_target);
    const M3 I0 = cam.information<double>(p, level, p, &g);
    CHECK(g == CameraGeometry::camera_at_target);
    CHECK_MATRIX_NEAR(I0, M3::Zero(), 0.0);
    CHECK_MATRIX_NEAR(cam.covariance<double>(p, p), cam.f_z * M3::Identity(), 0.0);
    CHECK_MATRIX_NEAR(cam.inverse_covariance<double>(p, p), M3::Identity() / cam.f_z, 0.0);
    CHECK(cam.visibility<double>(p, level, p) == 0.0);
    CHECK(!cam.in_view(p, level, p));

    // NaN position, NaN attitude, infinite target.
    CHECK(cam.check(V3(nan, 0, 1), level, V3::Zero()) == CameraGeometry::non_finite_input);
    CHECK(cam.check(p, V4(nan, 0, 0, 0), V3::Zero()) == CameraGeometry::non_finite_input);
    CHECK(cam.check(p, level, V3(0, std::numeric_limits<double>::infinity(), 0)) == CameraGeometry::non_finite_input);
    const M3 In = cam.information<double>(p, V4(nan, 0, 0, 0), V3::Zero(), &g);
    CHECK(g == CameraGeometry::non_finite_input);
    CHECK(finite(In) && In.isZero(0.0));
    CHECK(cam.visibility<double>(V3(nan, 0, 1), level, V3::Zero()) == 0.0);
    CHECK(finite(cam.covariance<double>(V3(nan, 0, 1), V3::Zero())));
    CHECK(!cam.in_view(V3(nan, 0, 1), level, V3::Zero()));

    const InformationDerivatives id = cam.information_derivatives(p, level, p);
    CHECK(id.status == CameraGeometry::camera_at_target);
    CHECK(id.value.isZero(0.0) && id.d[4].isZero(0.0));
    CHECK(cam.information_derivatives(p, V4(nan, 0, 0, 0), V3::Zero()).status == CameraGeometry::non_finite_input);

    // Zero quaternion.
    CHECK(cam.check(p, V4::Zero(), V3::Zero()) == CameraGeometry::degenerate_attitude);
    CHECK(cam.information<double>(p, V4::Zero(), V3::Zero()).isZero(0.0));

    // Dual evaluation at the target: zero value and zero derivatives.
    Vec3<D10> pd, td;
    Vec4<D10> qd;
    for (int i = 0; i < 3; ++i) pd(i) = D10::variable(p(i), i);
    for (int i = 0; i < 4; ++i) qd(i) = D10::variable(level(i), 3 + i);
    for (int i = 0; i < 3; ++i) td(i) = D10::variable(p(i), 7 + i);
    const Mat3<D10> Id = cam.information<D10>(pd, qd, td);
    bool all_zero = true;
    for (int i = 0; i < 9; ++i) all_zero = all_zero && Id(i).a == 0 && Id(i).d.isZero(0.0);
    CHECK(all_zero);
    CHECK(std::string(to_string(CameraGeometry::camera_at_target)).find("target") != std::string::npos);
  }

  // Settings validation.
  {
    Camera c;
    c.f_xy = 0;
    CHECK(c.validate() == CameraStatus::invalid_variance);
    c = Camera();
    c.variance_growth = -1;
    CHECK(c.validate() == CameraStatus::invalid_variance_growth);
    c = Camera();
    c.mounting = M3::Identity();
    c.mounting(2, 2) = -1;  // a reflection
    CHECK(c.validate() == CameraStatus::invalid_mounting);
    c = Camera();
    c.fov_half_angle = 0;
    CHECK(c.validate() == CameraStatus::invalid_fov);
    c = Camera();
    c.fov_sharpness = std::numeric_limits<double>::quiet_NaN();
    CHECK(c.validate() == CameraStatus::invalid_fov);
    c = Camera();
    c.min_distance = 0;
    CHECK(c.validate() == CameraStatus::invalid_min_distance);
    c = Camera();
    c.reference_distance = -1;
    CHECK(c.validate() == CameraStatus::invalid_reference_distance);
    c = Camera();
    c.out_of_view_tail = 1;
    CHECK(c.validate() == CameraStatus::invalid_out_of_view_tail);
    c.out_of_view_tail = -0.1;
    CHECK(c.validate() == CameraStatus::invalid_out_of_view_tail);
  }

  // No heap allocation when the NMPC evaluates information on Duals.
  {
    Vec3<D10> pd, td;
    Vec4<D10> qd;
    for (int i = 0; i < 3; ++i) pd(i) = D10::variable(0.3 * i, i);
    for (int i = 0; i < 4; ++i) qd(i) = D10::variable(level(i), 3 + i);
    for (int i = 0; i < 3; ++i) td(i) = D10::variable(-0.1 * i - 1.0, 7 + i);
    cotrack_test::AllocationCounter count;
    const Mat3<D10> Id = cam.information<D10>(pd, qd, td);
    const M3 I = cam.information<double>(V3(0, 0.3, 0.6), level, V3(-1, -1.1, -1.2));
    CHECK(count.allocations() == 0);
    CHECK(std::isfinite(Id(0, 0).a) && I.allFinite());
  }

  return cotrack_test::report("camera");
}
