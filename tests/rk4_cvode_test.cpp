// Specification of integrate/cvode.hpp, and of Rk4's accuracy against it:
// - CvodePlant at rtol 1e-12 reproduces the analytic solution of a forced
//   oscillator (BDF and Adams), and the two methods agree on a quadrotor;
// - RK4 is fourth order on a 2 s quadrotor manoeuvre (thesis quadrotor, rotor
//   force rates varying every 50 ms interval): halving the step cuts the error
//   about 16x; the default step's (50 ms, one RK4 step per interval) error is
//   printed and bounded (1.2e-4 in the state, 0.12 mm in position, over 2 s); the quaternion-norm drift over 1 s is measured;
// - the plant is reusable: repeated calls equal fresh plants bit for bit; moves work;
// - CVODE failures are reported, never ignored, and leave x unchanged: invalid
//   input, a right-hand side that is not finite, finite-time blow-up, too few
//   allowed steps; bad settings throw at construction.
#include <cotrack/integrate/cvode.hpp>
#include <cotrack/integrate/rk4.hpp>
#include <cotrack/model/presets.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>
#include <vector>

#include "check.hpp"

using namespace cotrack;

namespace {

// ẍ = -w² x + u, state [x, ẋ].
struct Oscillator {
  static constexpr int nx = 2, nu = 1;
  double w = 2.0;
  template <class S>
  Vec<S, 2> dynamics(const Vec<S, 2>& x, const Vec<S, 1>& u) const {
    return Vec<S, 2>(x(1), -w * w * x(0) + u(0));
  }
};

// ẋ = x²: blows up at t = 1/x(0).
struct Blowup {
  static constexpr int nx = 1, nu = 1;
  template <class S>
  Vec<S, 1> dynamics(const Vec<S, 1>& x, const Vec<S, 1>&) const {
    return Vec<S, 1>(x(0) * x(0));
  }
};

// A right-hand side that is never finite.
struct Broken {
  static constexpr int nx = 2, nu = 1;
  template <class S>
  Vec<S, 2> dynamics(const Vec<S, 2>& x, const Vec<S, 1>&) const {
    return Vec<S, 2>(x(0) * std::numeric_limits<double>::quiet_NaN(), x(1));
  }
};

Vec<double, 2> oscillator_exact(double w, const Vec<double, 2>& x0, double u, double t) {
  const double xe = u / (w * w), a = x0(0) - xe, b = x0(1) / w;
  return Vec<double, 2>(xe + a * std::cos(w * t) + b * std::sin(w * t), w * (-a * std::sin(w * t) + b * std::cos(w * t)));
}

using Quad = Multirotor<4>;
constexpr int kIntervals = 40;  // 2 s at 50 ms
constexpr double kDt = 0.05;

// The manoeuvre: from hover, rotor forces follow γ_d(t) = γ_hover + Σ_m a_m
// (cos(w_m t) - cos(2 w_m t)) c_m over the collective, roll, pitch and yaw
// patterns c_m (rotors at +x, +y, -x, -y); this shape starts at zero and its
// first two integrals stay bounded, so the vehicle rocks about all three axes
// (up to ~25°, a few rad/s) and climbs instead of tumbling. The held input on
// each 50 ms interval is u_k = (γ_d(t_{k+1}) - γ_d(t_k)) / dt (zero-order hold).
Vec<double, 4> force_offset(double t) {
  const double amp[4] = {0.5, 0.3, 0.15, 0.2}, freq[4] = {0.5, 1.0, 0.8, 0.6};
  const double pattern[4][4] = {{1, 1, 1, 1}, {0, 1, 0, -1}, {1, 0, -1, 0}, {1, -1, 1, -1}};
  Vec<double, 4> g = Vec<double, 4>::Zero();
  for (int m = 0; m < 4; ++m) {
    const double w = 2 * std::numbers::pi * freq[m];
    for (int i = 0; i < 4; ++i) g(i) += amp[m] * (std::cos(w * t) - std::cos(2 * w * t)) * pattern[m][i];
  }
  return g;
}
Vec<double, 4> manoeuvre_input(int k) { return (force_offset((k + 1) * kDt) - force_offset(k * kDt)) / kDt; }

std::vector<Vec<double, Quad::nx>> reference_trajectory(const Quad& quad, CvodeMethod method) {
  CvodePlant<Quad> plant(quad, CvodeSettings{1e-12, 1e-12, method, 1000000});
  Vec<double, Quad::nx> x = quad.hover_state(Vec3<double>(0, 0, 1));
  std::vector<Vec<double, Quad::nx>> traj{x};
  for (int k = 0; k < kIntervals; ++k) {
    CHECK(plant.integrate(x, manoeuvre_input(k), kDt) == CvodeStatus::kOk);
    traj.push_back(x);
  }
  return traj;
}

void test_oscillator_reference() {
  for (CvodeMethod method : {CvodeMethod::kBdf, CvodeMethod::kAdams}) {
    CvodePlant<Oscillator> plant(Oscillator{}, CvodeSettings{1e-12, 1e-12, method, 1000000});
    Vec<double, 2> x(1.0, -0.5), x_exact = x;
    double worst = 0;
    for (int k = 0; k < 20; ++k) {
      const double u = 0.3 * k - 2.0;
      CHECK(plant.integrate(x, Vec<double, 1>(u), 0.1) == CvodeStatus::kOk);
      x_exact = oscillator_exact(2.0, x_exact, u, 0.1);
      worst = std::max(worst, (x - x_exact).norm());
    }
    std::printf("  CVODE %s on the oscillator: max error %.2e (%ld steps in the last interval)\n",
                method == CvodeMethod::kBdf ? "BDF" : "Adams", worst, plant.last_steps());
    CHECK(worst < 1e-9);
    CHECK(plant.last_steps() > 0);
  }
}

void test_quadrotor_order() {
  const Quad quad = presets::thesis_quadrotor();
  const auto ref = reference_trajectory(quad, CvodeMethod::kBdf);
  const auto ref_adams = reference_trajectory(quad, CvodeMethod::kAdams);
  double method_gap = 0, max_rate = 0, max_speed = 0;
  for (int k = 0; k <= kIntervals; ++k) {
    method_gap = std::max(method_gap, (ref[k] - ref_adams[k]).cwiseAbs().maxCoeff());
    max_rate = std::max(max_rate, ref[k].segment<3>(Quad::iw).norm());
    max_speed = std::max(max_speed, ref[k].segment<3>(Quad::iv).norm());
  }
  double tilt = 0;
  for (const auto& x : ref) {
    const Mat3<double> R = quat_to_rotation<double>(Vec4<double>(x.segment<4>(Quad::iq)));
    tilt = std::max(tilt, std::acos(std::clamp(R(2, 2), -1.0, 1.0)) * 180 / std::numbers::pi);
  }
  std::printf("  manoeuvre: max |w| %.2f rad/s, max |v| %.2f m/s, max tilt %.1f deg, |p(2 s) - p(0)| %.2f m\n",
              max_rate, max_speed, tilt, (ref.back() - ref.front()).head<3>().norm());
  std::printf("  CVODE BDF vs Adams at rtol 1e-12: %.2e\n", method_gap);
  CHECK(method_gap < 1e-8);
  CHECK(max_rate > 0.5);  // a manoeuvre, not a hover

  double err[4];
  for (int level = 0; level < 4; ++level) {
    const Rk4<Quad> rk(quad, 1 << level);
    Vec<double, Quad::nx> x = ref.front();
    double worst = 0, worst_position = 0;
    for (int k = 0; k < kIntervals; ++k) {
      x = rk.step(x, manoeuvre_input(k), kDt);
      worst = std::max(worst, (x - ref[k + 1]).cwiseAbs().maxCoeff());
      worst_position = std::max(worst_position, (x - ref[k + 1]).head<3>().norm());
    }
    err[level] = worst;
    std::printf("  RK4 h = %5.2f ms: max state error over 2 s %.3e (position %.3e m)\n", 1e3 * kDt / (1 << level), worst,
                worst_position);
    if (level == 0) CHECK(worst < 5e-4);  // the default step (50 ms, no substeps): 1.2e-4 measured
  }
  for (int level = 1; level < 4; ++level) {
    const double ratio = err[level - 1] / err[level];
    std::printf("  error ratio for halving the step: %.2f\n", ratio);
    CHECK(ratio > 13.0 && ratio < 19.0);
  }

  // Quaternion-norm drift over a 1 s horizon at 50 ms steps (no renormalisation).
  const Rk4<Quad> rk(quad);
  Vec<double, Quad::nx> x = ref.front();
  double drift = 0;
  for (int k = 0; k < 20; ++k) {
    x = rk.step(x, manoeuvre_input(k), kDt);
    drift = std::max(drift, std::abs(x.segment<4>(Quad::iq).norm() - 1.0));
  }
  std::printf("  quadrotor quaternion norm drift over 1 s at 50 ms: %.3e\n", drift);
  CHECK(drift < 2e-5);  // 4.9e-6 measured: ω changes at up to ~10 rad/s²
}

void test_reuse_and_move() {
  const Quad quad = presets::thesis_quadrotor();
  CvodePlant<Quad> plant(quad, 1e-9, 1e-9);
  Vec<double, Quad::nx> x = quad.hover_state(Vec3<double>(1, 2, 3));
  bool identical = true;
  for (int k = 0; k < 10; ++k) {
    Vec<double, Quad::nx> fresh_x = x;
    CvodePlant<Quad> fresh(quad, 1e-9, 1e-9);
    CHECK(fresh.integrate(fresh_x, manoeuvre_input(k), kDt) == CvodeStatus::kOk);
    CHECK(plant.integrate(x, manoeuvre_input(k), kDt) == CvodeStatus::kOk);
    identical = identical && std::memcmp(x.data(), fresh_x.data(), sizeof(double) * Quad::nx) == 0;
  }
  CHECK(identical);
  CvodePlant<Quad> moved(std::move(plant));
  Vec<double, Quad::nx> a = x, b = x;
  CHECK(moved.integrate(a, manoeuvre_input(3), kDt) == CvodeStatus::kOk);
  CvodePlant<Quad> other(quad, 1e-9, 1e-9);
  other = std::move(moved);
  CHECK(other.integrate(b, manoeuvre_input(3), kDt) == CvodeStatus::kOk);
  CHECK(std::memcmp(a.data(), b.data(), sizeof(double) * Quad::nx) == 0);
  CHECK(other.model().params.mass == quad.params.mass);
  // dt = 0 is a no-op.
  Vec<double, Quad::nx> c = x;
  CHECK(other.integrate(c, manoeuvre_input(0), 0.0) == CvodeStatus::kOk);
  CHECK(c == x);
}

void test_failures() {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CvodePlant<Oscillator> plant(Oscillator{}, 1e-8, 1e-10);
  Vec<double, 2> x(1.0, 0.0);
  const Vec<double, 2> x0 = x;
  CHECK(plant.integrate(x, Vec<double, 1>(nan), 0.1) == CvodeStatus::kInvalidInput);
  CHECK(plant.integrate(x, Vec<double, 1>(0.0), -0.1) == CvodeStatus::kInvalidInput);
  CHECK(plant.integrate(x, Vec<double, 1>(0.0), nan) == CvodeStatus::kInvalidInput);
  Vec<double, 2> xn(nan, 0.0);
  CHECK(plant.integrate(xn, Vec<double, 1>(0.0), 0.1) == CvodeStatus::kInvalidInput);
  CHECK(x == x0);

  {
    CvodePlant<Broken> broken(Broken{}, 1e-8, 1e-10);
    Vec<double, 2> y(1.0, 1.0);
    const CvodeStatus s = broken.integrate(y, Vec<double, 1>(0.0), 0.1);
    std::printf("  broken rhs: %s (%s)\n", to_string(s), broken.last_error_message());
    CHECK(s == CvodeStatus::kRhsFailure);
    CHECK(y(0) == 1.0 && y(1) == 1.0);
    CHECK(std::strlen(broken.last_error_message()) > 0);
  }
  {
    CvodePlant<Blowup> blow(Blowup{}, 1e-8, 1e-10);
    Vec<double, 1> y(1.0);
    const CvodeStatus s = blow.integrate(y, Vec<double, 1>(0.0), 2.0);
    std::printf("  blow-up at t = 1 integrated to 2: %s (%s)\n", to_string(s), blow.last_error_message());
    CHECK(s != CvodeStatus::kOk);
    CHECK(y(0) == 1.0);
    // The same plant still works on a feasible interval afterwards.
    CHECK(blow.integrate(y, Vec<double, 1>(0.0), 0.5) == CvodeStatus::kOk);
    CHECK_NEAR(y(0), 2.0, 1e-5);  // x(t) = 1 / (1 - t)
  }
  {
    CvodePlant<Oscillator> short_leash(Oscillator{}, CvodeSettings{1e-10, 1e-12, CvodeMethod::kBdf, 5});
    Vec<double, 2> y(1.0, 0.0);
    const CvodeStatus s = short_leash.integrate(y, Vec<double, 1>(0.0), 50.0);
    CHECK(s == CvodeStatus::kTooMuchWork);
    CHECK(y(0) == 1.0 && y(1) == 0.0);
  }
  int throws = 0;
  for (const CvodeSettings& bad : {CvodeSettings{0.0, 1e-9}, CvodeSettings{1e-9, -1.0}, CvodeSettings{nan, 1e-9},
                                   CvodeSettings{1e-9, 1e-9, CvodeMethod::kAdams, 0}}) {
    try {
      CvodePlant<Oscillator> p(Oscillator{}, bad);
    } catch (const std::invalid_argument&) {
      ++throws;
    }
  }
  CHECK(throws == 4);
  for (CvodeStatus s : {CvodeStatus::kOk, CvodeStatus::kInvalidInput, CvodeStatus::kTooMuchWork, CvodeStatus::kTooMuchAccuracy,
                        CvodeStatus::kErrorTestFailure, CvodeStatus::kConvergenceFailure, CvodeStatus::kLinearSolverFailure,
                        CvodeStatus::kRhsFailure, CvodeStatus::kNonFiniteResult, CvodeStatus::kOtherFailure})
    CHECK(std::strlen(to_string(s)) > 0);
}

}  // namespace

template class cotrack::CvodePlant<Oscillator>;
template class cotrack::CvodePlant<Multirotor<4>>;
template class cotrack::Rk4<Multirotor<4>>;

int main() {
  test_oscillator_reference();
  test_quadrotor_order();
  test_reuse_and_move();
  test_failures();
  return cotrack_test::report("rk4_cvode");
}
