// A smoke program that needs no SUNDIALS and compiles in seconds: a quaternion
// round trip and an automatic-differentiation derivative check, printed. The
// main demo is scripts/demo.sh (track_moving --agents 2 and plot.py).
#include <cotrack/cotrack.hpp>

#include <cmath>
#include <cstdio>

int main() {
  using namespace cotrack;
  const Vec3<double> phi(0.3, -0.2, 0.9);
  const Vec4<double> q = quat_exp(phi);
  const Vec3<double> back = quat_log(q);
  std::printf("quaternion exp/log round trip: |phi - log(exp(phi))| = %.2e\n", (phi - back).norm());
  std::printf("geodesic distance of q to -q: %.2e rad, to identity: %.6f rad (|phi| = %.6f)\n",
              quat_distance<double>(q, -q), quat_distance<double>(q, quat_identity()), phi.norm());

  // d/dx of rotate(exp(x), v) by AD against central differences.
  const Vec3<double> v(1.0, 2.0, 3.0);
  auto rotated = [&](const auto& x) {
    using S = typename std::decay_t<decltype(x)>::Scalar;
    return quat_rotate<S>(quat_exp<S>(x), v.cast<S>());
  };
  const Mat<double, 3, 3> J_ad = ad_jacobian<3, 3>(rotated, phi);
  const Mat<double, 3, 3> J_fd = numeric_jacobian<3, 3>(rotated, phi);
  std::printf("Jacobian of R(exp(phi)) v: |AD - central differences| = %.2e\n", (J_ad - J_fd).norm());
  std::printf("summary: roundtrip_error=%.3e jacobian_fd_error=%.3e\n", (phi - back).norm(),
              (J_ad - J_fd).norm());
  return 0;
}
