// Specification of math/quaternion.hpp: Hamilton algebra, rotation, exp/log,
// geodesic distance and body-rate kinematics, checked against independent
// constructions (Eigen's AngleAxis, matrix algebra, finite differences).
#include <cotrack/math/quaternion.hpp>

#include <Eigen/Geometry>

#include <random>

#include "check.hpp"

using namespace cotrack;

// Every function instantiated for float and double (STYLE.md item 10).
template Vec4<float> cotrack::quat_multiply(const Vec4<float>&, const Vec4<float>&);
template Vec4<double> cotrack::quat_multiply(const Vec4<double>&, const Vec4<double>&);
template Mat3<float> cotrack::quat_to_rotation(const Vec4<float>&);
template Vec3<float> cotrack::quat_log(const Vec4<float>&);
template Vec4<float> cotrack::quat_exp(const Vec3<float>&);
template float cotrack::quat_distance(const Vec4<float>&, const Vec4<float>&);
template Vec4<float> cotrack::quat_derivative(const Vec4<float>&, const Vec3<float>&);

namespace {
std::mt19937 rng(7);
Vec4<double> random_quat() {
  std::normal_distribution<double> n;
  return quat_normalized<double>(Vec4<double>(n(rng), n(rng), n(rng), n(rng)));
}
Vec3<double> random_vec() {
  std::normal_distribution<double> n;
  return Vec3<double>(n(rng), n(rng), n(rng));
}
}  // namespace

int main() {
  for (int trial = 0; trial < 200; ++trial) {
    const Vec4<double> a = random_quat(), b = random_quat(), c = random_quat();
    const Vec3<double> v = random_vec();

    // Associativity and the two matrix forms of the product.
    CHECK_MATRIX_NEAR(quat_multiply<double>(quat_multiply<double>(a, b), c),
                      quat_multiply<double>(a, quat_multiply<double>(b, c)), 1e-14);
    CHECK_MATRIX_NEAR(quat_left_matrix(a) * b, quat_multiply<double>(a, b), 1e-14);
    CHECK_MATRIX_NEAR(quat_right_matrix(b) * a, quat_multiply<double>(a, b), 1e-14);

    // Rotation matrices are orthonormal with det 1, agree with Eigen's own.
    const Mat3<double> R = quat_to_rotation(a);
    CHECK_MATRIX_NEAR(R * R.transpose(), Mat3<double>::Identity(), 1e-14);
    CHECK_NEAR(R.determinant(), 1.0, 1e-14);
    const Eigen::Quaterniond eig(a(0), a(1), a(2), a(3));
    CHECK_MATRIX_NEAR(R, eig.toRotationMatrix(), 1e-14);

    // Rotating by q equals multiplying by R(q) and equals q ⊗ [0; v] ⊗ q*.
    CHECK_MATRIX_NEAR(quat_rotate(a, v), R * v, 1e-13);
    const Vec4<double> pure(0, v(0), v(1), v(2));
    const Vec4<double> sandwich = quat_multiply<double>(quat_multiply<double>(a, pure), quat_conjugate(a));
    CHECK_MATRIX_NEAR(sandwich.tail<3>(), R * v, 1e-13);
    CHECK_NEAR(sandwich(0), 0.0, 1e-14);

    // exp(log(q)) = q up to the sign that represents the same attitude.
    const Vec4<double> back = quat_exp<double>(quat_log(a));
    CHECK(std::min((back - a).norm(), (back + a).norm()) < 1e-13);

    // log(exp(φ)) = φ for |φ| < π, and exp agrees with Eigen's AngleAxis.
    Vec3<double> phi = random_vec();
    if (phi.norm() > 3.0) phi *= 3.0 / phi.norm();
    CHECK_MATRIX_NEAR(quat_log<double>(quat_exp(phi)), phi, 1e-12);
    const Eigen::Quaterniond aa(Eigen::AngleAxisd(phi.norm(), phi.normalized()));
    CHECK_MATRIX_NEAR(quat_to_rotation<double>(quat_exp(phi)), aa.toRotationMatrix(), 1e-13);

    // Geodesic distance: d(q, -q) = 0, d(q, q ⊗ exp(a n)) = a for a in (0, π).
    CHECK_NEAR(quat_distance<double>(a, -a), 0.0, 1e-7);
    const double angle = 0.01 + 3.1 * std::uniform_real_distribution<double>(0, 1)(rng);
    const Vec3<double> axis = random_vec().normalized();
    const Vec4<double> rotated = quat_multiply<double>(a, quat_exp<double>(angle * axis));
    CHECK_NEAR(quat_distance<double>(rotated, a), angle, 1e-12);
    CHECK_NEAR(quat_distance<double>(a, rotated), angle, 1e-12);
    CHECK_NEAR(quat_distance<double>(-rotated, a), angle, 1e-12);

    // Kinematics: q̇ = ½ q ⊗ [0; ω_B] equals d/dt of q ⊗ exp(ω_B t) at t = 0 (body rate).
    const Vec3<double> w = random_vec();
    const double h = 1e-6;
    const Vec4<double> fd = (quat_multiply<double>(a, quat_exp<double>(h * w)) -
                             quat_multiply<double>(a, quat_exp<double>(-h * w))) / (2 * h);
    CHECK_MATRIX_NEAR(quat_derivative(a, w), fd, 1e-8);
    const Vec4<double> w_pure(0, w(0), w(1), w(2));
    CHECK_MATRIX_NEAR(quat_derivative(a, w), 0.5 * quat_multiply<double>(a, w_pure), 1e-15);
  }

  // Small angles: exp and log stay accurate below the Taylor switch.
  const Vec3<double> tiny(1e-9, -2e-9, 3e-9);
  CHECK_MATRIX_NEAR(quat_log<double>(quat_exp(tiny)), tiny, 1e-22);
  CHECK_NEAR(quat_distance<double>(quat_exp(tiny), quat_identity()), tiny.norm(), 1e-20);

  // Float instantiation works to float precision.
  const Vec4<float> qf = quat_exp<float>(Vec3<float>(0.1f, 0.2f, 0.3f));
  CHECK_NEAR(quat_log(qf).norm(), Vec3<double>(0.1, 0.2, 0.3).norm(), 1e-6);
  return cotrack_test::report("quaternion");
}
