// One RK4 step (50 ms) of the models the NMPC integrates, with and without the
// exact sensitivities it linearises with:
// - the thesis quadrotor alone (nx = 17), analytic Jacobians vs Dual AD;
// - the quadrotor plus the embedded Kalman-Bucy covariance of a constant-position
//   (nx = 23) or constant-velocity (nx = 38) target, the camera's information
//   v R⁻¹ coupling the two. "FullAD" differentiates the whole right-hand side
//   with Dual<nx + nu>; "Structured" uses the quadrotor's analytic Jacobian and
//   AD only of the covariance rows over the (p, q, P) they depend on.
// And the intermittent filter's per-period work: predict + two updates, and the
// 20-node extrapolation of a constant-acceleration target.
#include <benchmark/benchmark.h>

#include <cotrack/estimate/intermittent_kf.hpp>
#include <cotrack/estimate/kalman_bucy.hpp>
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/model/camera.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>

namespace {
using namespace cotrack;
using Quad = Multirotor<4>;

// Quadrotor state followed by the packed target covariance; dynamics only (AD path).
template <class T>
struct QuadCovarianceAD {
  using KB = KalmanBucy<T>;
  static constexpr int nq = Quad::nx, nx = Quad::nx + KB::n, nu = Quad::nu;
  Quad quad = presets::thesis_quadrotor();
  Camera camera;
  KB kb;
  Vec3<double> target = Vec3<double>(0.3, -0.2, 0.0);

  template <class S>
  Vec<S, nx> dynamics(const Vec<S, nx>& x, const Vec<S, nu>& u) const {
    Vec<S, nx> f;
    f.template head<nq>() = quad.dynamics<S>(x.template head<nq>().eval(), u);
    const Mat3<S> W = camera.information<S>(x.template segment<3>(Quad::ip).eval(), x.template segment<4>(Quad::iq).eval(),
                                            target.cast<S>().eval());
    f.template tail<KB::n>() = kb.template derivative<S>(x.template tail<KB::n>().eval(), W);
    return f;
  }
};

// The same model with a block-structured linearize(): the quadrotor's analytic
// Jacobian, and one Dual<7 + n> evaluation for the covariance rows (which depend
// on p, q and P only, not on v, ω, γ or u).
template <class T>
struct QuadCovarianceStructured : QuadCovarianceAD<T> {
  using Base = QuadCovarianceAD<T>;
  using KB = typename Base::KB;
  static constexpr int nq = Base::nq, nx = Base::nx, nu = Base::nu, n = KB::n;

  Linearization<nx, nu> linearize(const Vec<double, nx>& x, const Vec<double, nu>& u) const {
    Linearization<nx, nu> lin;
    const Linearization<nq, nu> lq = this->quad.linearize(x.template head<nq>().eval(), u);
    lin.A.setZero();
    lin.B.setZero();
    lin.f.template head<nq>() = lq.f;
    lin.A.template topLeftCorner<nq, nq>() = lq.A;
    lin.B.template topRows<nq>() = lq.B;
    using D = Dual<double, 7 + n>;
    Vec3<D> p;
    Vec4<D> q;
    Vec<D, n> P;
    for (int i = 0; i < 3; ++i) p(i) = D::variable(x(Quad::ip + i), i);
    for (int i = 0; i < 4; ++i) q(i) = D::variable(x(Quad::iq + i), 3 + i);
    for (int i = 0; i < n; ++i) P(i) = D::variable(x(nq + i), 7 + i);
    const Mat3<D> W = this->camera.template information<D>(p, q, this->target.template cast<D>().eval());
    const Vec<D, n> dP = this->kb.template derivative<D>(P, W);
    for (int r = 0; r < n; ++r) {
      lin.f(nq + r) = dP(r).a;
      lin.A.template block<1, 7>(nq + r, Quad::ip) = dP(r).d.template head<7>().transpose();
      lin.A.template block<1, n>(nq + r, nq) = dP(r).d.template tail<n>().transpose();
    }
    return lin;
  }
};

template <class M>
Vec<double, M::nx> initial_state(const M&) {
  Vec<double, M::nx> x = Vec<double, M::nx>::Zero();
  const Quad quad = presets::thesis_quadrotor();
  x.template head<Quad::nx>() = quad.hover_state(Vec3<double>(0.0, 0.0, 2.0));
  x(Quad::iw) = 0.3;
  if constexpr (M::nx > Quad::nx) {
    using KB = KalmanBucy<ConstantVelocity>;
    constexpr int n = M::nx - Quad::nx;
    constexpr int dim = n == KB::n ? 6 : 3;
    const Mat<double, dim, dim> P = 0.5 * Mat<double, dim, dim>::Identity();
    int k = 0;
    for (int i = 0; i < dim; ++i)
      for (int j = i; j < dim; ++j) x(Quad::nx + k++) = P(i, j);
  }
  return x;
}

template <class M>
void BM_Rk4Step(benchmark::State& state) {
  const Rk4<M> rk(M{});
  const Vec<double, M::nx> x = initial_state(M{});
  const Vec<double, M::nu> u = Vec<double, M::nu>::Constant(0.1);
  for (auto _ : state) {
    Vec<double, M::nx> y = rk.step(x, u, 0.05);
    benchmark::DoNotOptimize(y);
  }
}

template <class M>
void BM_Rk4StepSensitivities(benchmark::State& state) {
  const Rk4<M> rk(M{});
  const Vec<double, M::nx> x = initial_state(M{});
  const Vec<double, M::nu> u = Vec<double, M::nu>::Constant(0.1);
  Mat<double, M::nx, M::nx> A;
  Mat<double, M::nx, M::nu> B;
  for (auto _ : state) {
    Vec<double, M::nx> y = rk.step(x, u, 0.05, A, B);
    benchmark::DoNotOptimize(y);
    benchmark::DoNotOptimize(A.data());
    benchmark::DoNotOptimize(B.data());
  }
}

// The quadrotor alone: the analytic model, and a wrapper hiding linearize().
struct QuadAnalytic : Quad {
  QuadAnalytic() : Quad(presets::thesis_quadrotor()) {}
};
struct QuadAD {
  static constexpr int nx = Quad::nx, nu = Quad::nu;
  Quad quad = presets::thesis_quadrotor();
  template <class S>
  Vec<S, nx> dynamics(const Vec<S, nx>& x, const Vec<S, nu>& u) const {
    return quad.dynamics<S>(x, u);
  }
};

BENCHMARK(BM_Rk4Step<QuadAnalytic>)->Name("Rk4Step/quadrotor");
BENCHMARK(BM_Rk4StepSensitivities<QuadAnalytic>)->Name("Rk4Sensitivities/quadrotor/analytic");
BENCHMARK(BM_Rk4StepSensitivities<QuadAD>)->Name("Rk4Sensitivities/quadrotor/AD");
BENCHMARK(BM_Rk4Step<QuadCovarianceAD<ConstantPosition>>)->Name("Rk4Step/quadrotor+P(CP,nx=23)");
BENCHMARK(BM_Rk4StepSensitivities<QuadCovarianceAD<ConstantPosition>>)->Name("Rk4Sensitivities/quadrotor+P(CP,nx=23)/FullAD");
BENCHMARK(BM_Rk4StepSensitivities<QuadCovarianceStructured<ConstantPosition>>)
    ->Name("Rk4Sensitivities/quadrotor+P(CP,nx=23)/Structured");
BENCHMARK(BM_Rk4StepSensitivities<QuadCovarianceAD<ConstantVelocity>>)->Name("Rk4Sensitivities/quadrotor+P(CV,nx=38)/FullAD");
BENCHMARK(BM_Rk4StepSensitivities<QuadCovarianceStructured<ConstantVelocity>>)
    ->Name("Rk4Sensitivities/quadrotor+P(CV,nx=38)/Structured");

void BM_IkfPeriod(benchmark::State& state) {
  IntermittentKF<ConstantAcceleration> kf(ConstantAcceleration{}, Vec<double, 9>::Zero(), Mat<double, 9, 9>::Identity());
  Mat3<double> R1 = 0.01 * Mat3<double>::Identity(), R2 = 0.02 * Mat3<double>::Identity();
  R1(0, 1) = R1(1, 0) = 0.002;
  const TargetMeasurement ms[2] = {{Vec3<double>(0.1, 0.0, 0.0), R1, true}, {Vec3<double>(0.0, 0.1, 0.0), R2, true}};
  for (auto _ : state) {
    const KfStatus s = kf.step(0.001, ms);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(kf.mean().data());
  }
}
BENCHMARK(BM_IkfPeriod)->Name("IntermittentKF/CA/predict+2updates");

void BM_IkfExtrapolate(benchmark::State& state) {
  const IntermittentKF<ConstantAcceleration> kf(ConstantAcceleration{}, Vec<double, 9>::Zero(), Mat<double, 9, 9>::Identity());
  Mat<double, 9, 21> means;
  std::array<Mat<double, 9, 9>, 21> covs;
  for (auto _ : state) {
    const KfStatus s = kf.extrapolate<20>(0.05, means, &covs);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(means.data());
    benchmark::DoNotOptimize(covs.data());
  }
}
BENCHMARK(BM_IkfExtrapolate)->Name("IntermittentKF/CA/extrapolate20");

}  // namespace
