// Cost of the multirotor model in the NMPC's inner loop: one dynamics
// evaluation, the analytic linearisation (f, A, B), and the same Jacobians by
// forward-mode AD (Dual<double, nx + nu>), for the preset quadrotor (NR = 4) and
// hexarotor (NR = 6); plus the camera information v R⁻¹ on double, on Duals,
// and with its closed-form derivatives.
#include <benchmark/benchmark.h>

#include <cotrack/math/jacobian.hpp>
#include <cotrack/model/camera.hpp>
#include <cotrack/model/multirotor.hpp>
#include <cotrack/model/presets.hpp>

#include <type_traits>

namespace {
using namespace cotrack;

template <int NR>
Multirotor<NR> preset() {
  if constexpr (NR == 4)
    return presets::thesis_quadrotor();
  else
    return presets::tilted_hexarotor();
}

// A generic flight state: tilted, moving, spinning, rotors off hover.
template <int NR>
Vec<double, 13 + NR> state(const Multirotor<NR>& m) {
  Vec<double, 13 + NR> x = m.hover_state(Vec3<double>(0.5, -1.0, 2.0));
  x.template segment<4>(3) = quat_exp<double>(Vec3<double>(0.2, -0.1, 0.7));
  x.template segment<3>(7) << 0.4, -0.3, 0.1;
  x.template segment<3>(10) << 0.5, -0.2, 0.9;
  for (int i = 0; i < NR; ++i) x(13 + i) += 0.1 * (i + 1);
  return x;
}

template <int NR>
Vec<double, NR> input() {
  Vec<double, NR> u;
  for (int i = 0; i < NR; ++i) u(i) = (i % 2 ? -1.0 : 1.0) * (1 + i);
  return u;
}

template <int NR>
void BM_Dynamics(benchmark::State& st) {
  const Multirotor<NR> m = preset<NR>();
  Vec<double, 13 + NR> x = state(m);
  const Vec<double, NR> u = input<NR>();
  for (auto _ : st) {
    benchmark::DoNotOptimize(x);
    Vec<double, 13 + NR> f = m.template dynamics<double>(x, u);
    benchmark::DoNotOptimize(f);
  }
}

template <int NR>
void BM_Linearize(benchmark::State& st) {
  const Multirotor<NR> m = preset<NR>();
  Vec<double, 13 + NR> x = state(m);
  const Vec<double, NR> u = input<NR>();
  for (auto _ : st) {
    benchmark::DoNotOptimize(x);
    Linearization<13 + NR, NR> lin = m.linearize(x, u);
    benchmark::DoNotOptimize(lin);
  }
}

template <int NR>
void BM_AdJacobian(benchmark::State& st) {
  constexpr int nx = 13 + NR, nu = NR;
  const Multirotor<NR> m = preset<NR>();
  Vec<double, nx + nu> z;
  z << state(m), input<NR>();
  auto f = [&](const auto& zz) {
    using S = typename std::decay_t<decltype(zz)>::Scalar;
    const Vec<S, nx> xs = zz.template head<nx>();
    const Vec<S, nu> us = zz.template tail<nu>();
    return m.template dynamics<S>(xs, us);
  };
  for (auto _ : st) {
    benchmark::DoNotOptimize(z);
    Vec<double, nx> value;
    Mat<double, nx, nx + nu> J = ad_jacobian<nx, nx + nu>(f, z, &value);
    benchmark::DoNotOptimize(J);
    benchmark::DoNotOptimize(value);
  }
}

void BM_CameraInformation(benchmark::State& st) {
  const Camera cam;
  Vec3<double> p(0.4, -0.3, 1.5), t(0.1, 0.2, 0.0);
  const Vec4<double> q = quat_exp<double>(Vec3<double>(0.1, -0.1, 0.3));
  for (auto _ : st) {
    benchmark::DoNotOptimize(p);
    Mat3<double> I = cam.information<double>(p, q, t);
    benchmark::DoNotOptimize(I);
  }
}

// Information on Duals: N = 7 seeds (p, q) only, as ocp/coupled_step.hpp does;
// N = 23 seeds a whole quadrotor state plus a constant-position covariance.
template <int N>
void BM_CameraInformationDual(benchmark::State& st) {
  using D = Dual<double, N>;
  const Camera cam;
  Vec3<D> p, t;
  Vec4<D> q;
  const Vec4<double> q0 = quat_exp<double>(Vec3<double>(0.1, -0.1, 0.3));
  for (int i = 0; i < 3; ++i) p(i) = D::variable(0.4 - 0.3 * i, i);
  for (int i = 0; i < 4; ++i) q(i) = D::variable(q0(i), 3 + i);
  t << D(0.1), D(0.2), D(0.0);
  for (auto _ : st) {
    benchmark::DoNotOptimize(p);
    Mat3<D> I = cam.information<D>(p, q, t);
    benchmark::DoNotOptimize(I);
  }
}

// The same derivatives (w.r.t. p, q, target) in closed form.
void BM_CameraInformationDerivatives(benchmark::State& st) {
  const Camera cam;
  Vec3<double> p(0.4, -0.3, 1.5), t(0.1, 0.2, 0.0);
  const Vec4<double> q = quat_exp<double>(Vec3<double>(0.1, -0.1, 0.3));
  for (auto _ : st) {
    benchmark::DoNotOptimize(p);
    InformationDerivatives d = cam.information_derivatives(p, q, t);
    benchmark::DoNotOptimize(d);
  }
}

}  // namespace

BENCHMARK_TEMPLATE(BM_Dynamics, 4);
BENCHMARK_TEMPLATE(BM_Linearize, 4);
BENCHMARK_TEMPLATE(BM_AdJacobian, 4);
BENCHMARK_TEMPLATE(BM_Dynamics, 6);
BENCHMARK_TEMPLATE(BM_Linearize, 6);
BENCHMARK_TEMPLATE(BM_AdJacobian, 6);
BENCHMARK(BM_CameraInformation);
BENCHMARK_TEMPLATE(BM_CameraInformationDual, 7);
BENCHMARK_TEMPLATE(BM_CameraInformationDual, 23);
BENCHMARK(BM_CameraInformationDerivatives);
