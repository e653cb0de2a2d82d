// Specification of estimate/intermittent_kf.hpp:
// - consistency: over 200 Monte Carlo runs per target model (truth sampled
//   from the model, two agents measuring intermittently), the average NEES at
//   the end lies inside its 95 % chi-square interval;
// - two sequential updates equal one information-form batch update (1e-10);
// - γ = 0 is exactly a pure prediction; predict matches A x, A P Aᵀ + Q;
// - invalid input (NaN/inf z, bad R, bad dt, bad reset) returns a status and
//   leaves the state bit-identical;
// - extrapolation equals repeated prediction and the exact discretisation
//   A(k dt) P A(k dt)ᵀ + Q(k dt);
// - a closed loop of a truth target leaving and re-entering two cameras' view
//   shows the covariance growing every step while unseen and shrinking when
//   seen again (thesis figures 6.2-6.4);
// - no call allocates.
#include <cotrack/estimate/intermittent_kf.hpp>
#include <cotrack/model/target.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "check.hpp"

using namespace cotrack;

template class cotrack::IntermittentKF<ConstantPosition>;
template class cotrack::IntermittentKF<ConstantVelocity>;
template class cotrack::IntermittentKF<ConstantAcceleration>;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Camera-like covariance R = f_xy I + (f_z - f_xy) r rᵀ along the ray r.
Mat3<double> ray_covariance(const Vec3<double>& ray, double f_xy, double f_z) {
  const Vec3<double> r = ray.normalized();
  return f_xy * Mat3<double>::Identity() + (f_z - f_xy) * r * r.transpose();
}

// A sample of N(0, C) for symmetric PSD C.
template <int N>
Vec<double, N> sample(std::mt19937_64& rng, const Mat<double, N, N>& C) {
  std::normal_distribution<double> n(0.0, 1.0);
  // Dynamic size: one solver instantiation for every N (compile time).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> e{Eigen::MatrixXd(C)};
  Vec<double, N> w;
  for (int i = 0; i < N; ++i) w(i) = n(rng) * std::sqrt(std::max(0.0, e.eigenvalues()(i)));
  return Vec<double, N>(e.eigenvectors() * w);
}

// Chi-square quantile by the Wilson-Hilferty approximation (good to ~1e-3
// relative for the hundreds of degrees of freedom used here).
double chi2_quantile(double dof, double z) {
  const double a = 2.0 / (9.0 * dof);
  const double c = 1.0 - a + z * std::sqrt(a);
  return dof * c * c * c;
}

template <class T>
bool same_bits(const IntermittentKF<T>& a, const IntermittentKF<T>& b) {
  const double ta = a.seconds_since_update(), tb = b.seconds_since_update();
  return std::memcmp(a.mean().data(), b.mean().data(), sizeof(double) * T::dim) == 0 &&
         std::memcmp(a.covariance().data(), b.covariance().data(), sizeof(double) * T::dim * T::dim) == 0 &&
         std::memcmp(&ta, &tb, sizeof(double)) == 0;
}

template <class T>
void test_nees(const T& model, const char* name, std::uint64_t seed) {
  constexpr int d = T::dim;
  using Cov = Mat<double, d, d>;
  const int runs = 200, steps = 60;
  const double dt = 0.05;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const Cov P0 = 0.5 * Cov::Identity();
  const Cov Q = model.Q(dt), A = model.A(dt);
  const Vec3<double> cams[2] = {Vec3<double>(0.5, 0.0, 2.0), Vec3<double>(-0.5, 0.3, 2.0)};
  double nees_sum = 0;
  for (int run = 0; run < runs; ++run) {
    const Vec<double, d> x0_hat = Vec<double, d>::Zero();
    Vec<double, d> truth = x0_hat + sample<d>(rng, P0);
    IntermittentKF<T> kf(model, x0_hat, P0);
    for (int k = 0; k < steps; ++k) {
      truth = A * truth + sample<d>(rng, Q);
      CHECK(kf.predict(dt) == KfStatus::kOk);
      for (const Vec3<double>& c : cams) {
        if (uni(rng) > 0.6) continue;  // γ = 0 for this agent this period
        const Vec3<double> pos = truth.template head<3>();
        const Mat3<double> R = ray_covariance((pos - c).eval(), 0.002, 0.2);
        const Vec3<double> z = pos + sample<3>(rng, R);
        CHECK(kf.update(z, R) == KfStatus::kOk);
      }
    }
    const Vec<double, d> e = truth - kf.mean();
    nees_sum += e.dot(kf.covariance().ldlt().solve(e));
  }
  const double avg = nees_sum / runs;
  const double lo = chi2_quantile(runs * d, -1.959964) / runs, hi = chi2_quantile(runs * d, 1.959964) / runs;
  std::printf("  NEES %s: average %.3f over %d runs, 95%% interval [%.3f, %.3f]\n", name, avg, runs, lo, hi);
  CHECK(avg > lo && avg < hi);
}

void test_sequential_equals_batch() {
  std::mt19937_64 rng(21);
  const ConstantVelocity model{.noise_scale = 0.3};
  using Cov = Mat<double, 6, 6>;
  Cov G;
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 36; ++i) G.data()[i] = n(rng);
  const Cov P = G * G.transpose() / 6 + 0.1 * Cov::Identity();
  Vec<double, 6> x;
  for (int i = 0; i < 6; ++i) x(i) = n(rng);
  const Mat3<double> R1 = ray_covariance(Vec3<double>(0.2, 0.1, -1), 0.01, 0.5);
  const Mat3<double> R2 = ray_covariance(Vec3<double>(-1, 0.4, -0.5), 0.02, 0.3);
  const Vec3<double> z1(0.3, -0.2, 0.1), z2(0.5, 0.1, -0.3);

  IntermittentKF<ConstantVelocity> kf(model, x, P);
  CHECK(kf.update(z1, R1) == KfStatus::kOk);
  CHECK(kf.update(z2, R2) == KfStatus::kOk);

  // Information form: P⁺ = (P⁻¹ + Hᵀ (R1⁻¹ + R2⁻¹) H)⁻¹, x⁺ = P⁺ (P⁻¹ x + Hᵀ (R1⁻¹ z1 + R2⁻¹ z2)).
  const Mat<double, 3, 6> H = ConstantVelocity::H();
  const Cov Y = P.inverse() + H.transpose() * (R1.inverse() + R2.inverse()) * H;
  const Cov P_batch = Y.inverse();
  const Vec<double, 6> x_batch = P_batch * (P.inverse() * x + H.transpose() * (R1.inverse() * z1 + R2.inverse() * z2));
  CHECK_MATRIX_NEAR(kf.covariance(), P_batch, 1e-10);
  CHECK_MATRIX_NEAR(kf.mean(), x_batch, 1e-10);

  // The same through step() with a span of measurements, one of them absent.
  IntermittentKF<ConstantVelocity> a(model, x, P), b(model, x, P);
  const TargetMeasurement ms[3] = {{z1, R1, true}, {Vec3<double>::Constant(9.0), R1, false}, {z2, R2, true}};
  CHECK(a.step(0.1, ms) == KfStatus::kOk);
  CHECK(b.predict(0.1) == KfStatus::kOk);
  CHECK(b.update(z1, R1) == KfStatus::kOk);
  CHECK(b.update(z2, R2) == KfStatus::kOk);
  CHECK(same_bits(a, b));
}

void test_gamma_zero_and_predict() {
  const ConstantAcceleration model{.noise_scale = 0.2};
  Vec<double, 9> x;
  x << 1, 2, 3, 0.1, -0.2, 0.3, 0.01, 0.02, -0.03;
  const Mat<double, 9, 9> P = Mat<double, 9, 9>::Identity() * 0.3;
  IntermittentKF<ConstantAcceleration> a(model, x, P), b(model, x, P);
  const double dt = 0.04;
  CHECK(a.predict(dt) == KfStatus::kOk);
  CHECK(a.update(TargetMeasurement{Vec3<double>(5, 5, 5), Mat3<double>::Identity(), false}) == KfStatus::kOk);
  const TargetMeasurement none[1] = {{Vec3<double>(5, 5, 5), Mat3<double>::Identity(), false}};
  IntermittentKF<ConstantAcceleration> c(model, x, P);
  CHECK(c.step(dt, none) == KfStatus::kOk);
  CHECK(b.predict(dt) == KfStatus::kOk);
  CHECK(same_bits(a, b));
  CHECK(same_bits(c, b));
  const Mat<double, 9, 9> A = model.A(dt);
  const Vec<double, 9> x_pred = A * x;
  const Mat<double, 9, 9> P_pred = A * P * A.transpose() + model.Q(dt);
  CHECK_MATRIX_NEAR(b.mean(), x_pred, 1e-15);
  CHECK_MATRIX_NEAR(b.covariance(), P_pred, 1e-15);
  CHECK_NEAR(b.seconds_since_update(), dt, 0.0);
  CHECK(b.predict(0.0) == KfStatus::kOk);  // dt = 0 is allowed
}

void test_rejection() {
  const ConstantVelocity model;
  Vec<double, 6> x = Vec<double, 6>::Constant(0.5);
  IntermittentKF<ConstantVelocity> kf(model, x, Mat<double, 6, 6>::Identity());
  CHECK(kf.predict(0.1) == KfStatus::kOk);
  CHECK(kf.update(Vec3<double>(0.4, 0.5, 0.6), 0.1 * Mat3<double>::Identity()) == KfStatus::kOk);
  CHECK(kf.predict(0.3) == KfStatus::kOk);
  const IntermittentKF<ConstantVelocity> before = kf;
  const Mat3<double> R = 0.1 * Mat3<double>::Identity();

  CHECK(kf.update(Vec3<double>(kNaN, 0, 0), R) == KfStatus::kInvalidMeasurement);
  CHECK(same_bits(kf, before));
  CHECK(kf.update(Vec3<double>(0, kInf, 0), R) == KfStatus::kInvalidMeasurement);
  CHECK(same_bits(kf, before));
  Mat3<double> bad = R;
  bad(1, 1) = kNaN;
  CHECK(kf.update(Vec3<double>(0, 0, 0), bad) == KfStatus::kInvalidCovariance);
  bad = R;
  bad(0, 1) = 0.05;  // not symmetric
  CHECK(kf.update(Vec3<double>(0, 0, 0), bad) == KfStatus::kInvalidCovariance);
  bad = R;
  bad(2, 2) = -0.1;  // indefinite
  CHECK(kf.update(Vec3<double>(0, 0, 0), bad) == KfStatus::kInvalidCovariance);
  CHECK(kf.update(Vec3<double>(0, 0, 0), Mat3<double>::Zero()) == KfStatus::kInvalidCovariance);
  bad << 1, 1, 0, 1, 1, 0, 0, 0, 1;  // singular PSD
  CHECK(kf.update(Vec3<double>(0, 0, 0), bad) == KfStatus::kInvalidCovariance);
  CHECK(same_bits(kf, before));
  for (double dt : {-0.1, kNaN, kInf, -kInf}) {
    CHECK(kf.predict(dt) == KfStatus::kInvalidTimeStep);
    Mat<double, 6, 5> means = Mat<double, 6, 5>::Constant(7.0);
    CHECK(kf.extrapolate<4>(dt, means) == KfStatus::kInvalidTimeStep);
    CHECK((means.array() == 7.0).all());
  }
  CHECK(same_bits(kf, before));
  const TargetMeasurement ms[1] = {{Vec3<double>(kNaN, 0, 0), R, true}};
  CHECK(kf.step(kNaN, ms) == KfStatus::kInvalidTimeStep);
  CHECK(same_bits(kf, before));
  CHECK(kf.reset(Vec<double, 6>::Constant(kNaN), Mat<double, 6, 6>::Identity()) == KfStatus::kInvalidState);
  CHECK(kf.reset(x, -Mat<double, 6, 6>::Identity()) == KfStatus::kInvalidCovariance);
  CHECK(same_bits(kf, before));
  // A step whose measurement is rejected still predicts (and reports it).
  CHECK(kf.step(0.1, ms) == KfStatus::kInvalidMeasurement);
  CHECK_NEAR(kf.seconds_since_update(), before.seconds_since_update() + 0.1, 1e-15);

  bool threw = false;
  try {
    IntermittentKF<ConstantVelocity> broken(model, x, Mat<double, 6, 6>::Zero());
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  CHECK(threw);
  for (KfStatus s : {KfStatus::kOk, KfStatus::kInvalidTimeStep, KfStatus::kInvalidMeasurement,
                     KfStatus::kInvalidCovariance, KfStatus::kInvalidState, KfStatus::kNumericalFailure})
    CHECK(std::strlen(to_string(s)) > 0);
}

void test_extrapolation() {
  const ConstantAcceleration model{.noise_scale = 0.5};
  Vec<double, 9> x;
  x << 0, 1, 2, 1, 0, -1, 0.5, 0.5, 0;
  Mat<double, 9, 9> P = Mat<double, 9, 9>::Identity() * 0.2;
  P(0, 3) = P(3, 0) = 0.05;
  IntermittentKF<ConstantAcceleration> kf(model, x, P), stepped(model, x, P);
  constexpr int N = 20;
  const double dt = 0.05;
  Mat<double, 9, N + 1> means;
  std::array<Mat<double, 9, 9>, N + 1> covs;
  {
    cotrack_test::AllocationCounter counter;
    CHECK(kf.extrapolate<N>(dt, means, &covs) == KfStatus::kOk);
    CHECK(counter.allocations() == 0);
  }
  for (int k = 0; k <= N; ++k) {
    if (k > 0) CHECK(stepped.predict(dt) == KfStatus::kOk);
    CHECK_MATRIX_NEAR(means.col(k), stepped.mean(), 1e-13);
    CHECK_MATRIX_NEAR(covs[k], stepped.covariance(), 1e-12);
    const Mat<double, 9, 9> Ak = model.A(k * dt);
    const Mat<double, 9, 9> exact = Ak * P * Ak.transpose() + model.Q(k * dt);
    CHECK_MATRIX_NEAR(covs[k], exact, 1e-11);
    // Constant-acceleration kinematics: p(t) = p + v t + a t²/2.
    const double t = k * dt;
    const Vec3<double> p = x.head<3>() + x.segment<3>(3) * t + x.tail<3>() * (t * t / 2);
    CHECK_MATRIX_NEAR(means.col(k).head<3>(), p, 1e-12);
  }
  Mat<double, 9, N + 1> means_only;
  CHECK(kf.extrapolate<N>(dt, means_only) == KfStatus::kOk);
  CHECK(means_only == means);
}

// Truth: a target on the ground moving at piecewise-constant velocity past two
// cameras hovering 2 m up (downward, half-angle 40°). It leaves the field of
// view, turns around unseen and comes back, as in thesis section 6.1.
void test_closed_loop() {
  const ConstantAcceleration model{.noise_scale = 0.05};
  const double dt = 0.02, half_angle = 40.0 * 3.14159265358979 / 180.0;
  const Vec3<double> cams[2] = {Vec3<double>(0.5, 0.0, 2.0), Vec3<double>(-0.5, 0.0, 2.0)};
  std::mt19937_64 rng(99);
  Vec<double, 9> x0 = Vec<double, 9>::Zero();
  x0.head<3>() = Vec3<double>(-1.0, 0.2, 0.0);
  IntermittentKF<ConstantAcceleration> kf(model, x0, Mat<double, 9, 9>::Identity());

  Vec3<double> pos(-1.0, 0.2, 0.0);
  int unseen_steps = 0, unseen_growth_violations = 0, reacquisitions = 0, shrink_violations = 0, episodes = 0;
  bool was_seen = false;
  double trace_before_loss = 0, max_unseen_trace = 0, worst_seen_error_late = 0, max_since_update = 0;
  double last_trace = kf.position_covariance().trace();
  double seen_time = 0, error_at_reacquisition = 0, nees_sum = 0;
  int nees_count = 0;
  std::vector<double> trace_log;
  const int steps = 500;  // 10 s
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const Vec3<double> vel = t < 5.0 ? Vec3<double>(0.8, 0.0, 0.0) : Vec3<double>(-0.8, 0.1, 0.0);
    pos += vel * dt;
    CHECK(kf.predict(dt) == KfStatus::kOk);
    const double trace_pred = kf.position_covariance().trace();
    const double error_pred = (kf.position() - pos).norm();
    int seen_by = 0;
    for (const Vec3<double>& c : cams) {
      const Vec3<double> ray = pos - c;
      const double angle = std::acos(std::clamp(-ray.z() / ray.norm(), -1.0, 1.0));
      if (angle > half_angle) continue;
      const Mat3<double> R = ray_covariance(ray, 0.001, 0.1);
      CHECK(kf.update((pos + sample<3>(rng, R)).eval(), R) == KfStatus::kOk);
      ++seen_by;
    }
    const double trace = kf.position_covariance().trace();
    trace_log.push_back(trace);
    if (seen_by == 0) {
      ++unseen_steps;
      if (was_seen) {
        trace_before_loss = last_trace;
        ++episodes;
      }
      if (!(trace > last_trace)) ++unseen_growth_violations;  // P grows every step while unseen
      max_unseen_trace = std::max(max_unseen_trace, trace);
      max_since_update = std::max(max_since_update, kf.seconds_since_update());
      seen_time = 0;
    } else {
      if (!was_seen && k > 0) {
        ++reacquisitions;
        if (!(trace < trace_pred)) ++shrink_violations;  // shrinks as soon as seen
        error_at_reacquisition = std::max(error_at_reacquisition, error_pred);
      }
      CHECK(kf.seconds_since_update() == 0.0);
      seen_time += dt;
      if (seen_time > 1.0) {
        const Vec3<double> e = kf.position() - pos;
        worst_seen_error_late = std::max(worst_seen_error_late, e.norm());
        nees_sum += e.dot(kf.position_covariance().ldlt().solve(e));
        ++nees_count;
      }
    }
    was_seen = seen_by > 0;
    last_trace = trace;
  }
  std::printf("  closed loop: %d unseen steps in %d episode(s), %d reacquisition(s); position trace %.2e before loss, "
              "%.2e max unseen, %.2e at the end; longest unseen %.2f s; error %.3f m at reacquisition, worst %.3f m after 1 s in view, mean position NEES %.2f there\n",
              unseen_steps, episodes, reacquisitions, trace_before_loss, max_unseen_trace, trace_log.back(),
              max_since_update, error_at_reacquisition, worst_seen_error_late, nees_sum / nees_count);
  CHECK(unseen_steps > 50);
  CHECK(episodes >= 1 && reacquisitions >= 1);
  CHECK(unseen_growth_violations == 0);
  CHECK(shrink_violations == 0);
  CHECK(max_unseen_trace > 10.0 * trace_before_loss);
  CHECK(trace_log.back() < 2.0 * trace_before_loss);  // back to the seen level at the end
  CHECK(max_since_update > 1.0);
  // The turn while unseen makes the prediction wrong (as in thesis figure 6.2);
  // a second in view repairs it. The truth has no process noise, so the filter
  // is conservative there: mean position NEES below its nominal 3.
  CHECK(error_at_reacquisition > 0.5);
  CHECK(worst_seen_error_late < 0.3);
  CHECK(nees_sum / nees_count < 3.0);
}

void test_no_allocation() {
  IntermittentKF<ConstantAcceleration> kf(ConstantAcceleration{}, Vec<double, 9>::Zero(), Mat<double, 9, 9>::Identity());
  const TargetMeasurement ms[2] = {{Vec3<double>(0.1, 0, 0), 0.01 * Mat3<double>::Identity(), true},
                                   {Vec3<double>(0.1, 0, 0), 0.02 * Mat3<double>::Identity(), false}};
  cotrack_test::AllocationCounter counter;
  CHECK(kf.predict(0.01) == KfStatus::kOk);
  CHECK(kf.update(Vec3<double>(0.1, 0.2, 0.3), 0.01 * Mat3<double>::Identity()) == KfStatus::kOk);
  CHECK(kf.step(0.01, ms) == KfStatus::kOk);
  CHECK(kf.update(Vec3<double>(kNaN, 0, 0), Mat3<double>::Identity()) == KfStatus::kInvalidMeasurement);
  CHECK(counter.allocations() == 0);
}

}  // namespace

int main() {
  CHECK(cotrack_test::allocation_counter_works());  // the zero-allocation checks below are not blind
  test_nees(ConstantPosition{.noise_scale = 0.1}, "ConstantPosition", 1001);
  test_nees(ConstantVelocity{.noise_scale = 0.1}, "ConstantVelocity", 1002);
  test_nees(ConstantAcceleration{.noise_scale = 0.1}, "ConstantAcceleration", 1003);
  test_sequential_equals_batch();
  test_gamma_zero_and_predict();
  test_rejection();
  test_extrapolation();
  test_closed_loop();
  test_no_allocation();
  return cotrack_test::report("intermittent_kf");
}
