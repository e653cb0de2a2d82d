// Forward-mode AD Jacobian of a small quaternion function against central
// finite differences: the harness check of issue 2, and a yardstick for what a
// Dual evaluation costs relative to plain double evaluations.
#include <benchmark/benchmark.h>

#include <cotrack/math/jacobian.hpp>
#include <cotrack/math/quaternion.hpp>

namespace {
using namespace cotrack;

// f(q, v) = R(q/|q|) v : 7 inputs, 3 outputs.
struct RotateNormalized {
  template <class X>
  auto operator()(const X& x) const {
    using S = typename X::Scalar;
    const Vec4<S> q = quat_normalized<S>(x.template head<4>());
    const Vec3<S> v = x.template tail<3>();
    return Vec3<S>(quat_rotate<S>(q, v));
  }
};

Vec<double, 7> point() {
  Vec<double, 7> x;
  x << 0.9, 0.1, -0.3, 0.2, 1.0, -2.0, 0.5;
  return x;
}

void BM_AdJacobian(benchmark::State& state) {
  const Vec<double, 7> x = point();
  for (auto _ : state) {
    auto J = ad_jacobian<3, 7>(RotateNormalized{}, x);
    benchmark::DoNotOptimize(J);
  }
}
BENCHMARK(BM_AdJacobian);

void BM_CentralDifferenceJacobian(benchmark::State& state) {
  const Vec<double, 7> x = point();
  for (auto _ : state) {
    auto J = numeric_jacobian<3, 7>(RotateNormalized{}, x);
    benchmark::DoNotOptimize(J);
  }
}
BENCHMARK(BM_CentralDifferenceJacobian);

void BM_PlainEvaluation(benchmark::State& state) {
  const Vec<double, 7> x = point();
  for (auto _ : state) {
    auto y = RotateNormalized{}(x);
    benchmark::DoNotOptimize(y);
  }
}
BENCHMARK(BM_PlainEvaluation);
}  // namespace
