// A downstream program that sees cotrack only through its installed package.
#include <cotrack/cotrack.hpp>

#include <cmath>
#include <cstdio>

int main() {
  const cotrack::Vec<double, 3> axis(0.0, 0.0, 0.3);
  const auto q = cotrack::quat_exp(axis);
  const double angle = cotrack::quat_log(q).norm();
  std::printf("installed cotrack %s: exp/log round trip angle %.6f\n", COTRACK_VERSION_STRING, angle);
  return std::abs(angle - 0.3) < 1e-12 ? 0 : 1;
}
