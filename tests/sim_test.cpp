// The closed-loop simulator's parts, each against something independent:
// - RandomSource: sample mean and covariance of normal3(C) against C (20 000
//   draws, bounds ~5 standard errors), uniform range, reproducibility by seed;
// - TargetTrajectory: piecewise-constant velocity against hand-integrated
//   positions, continuity at the velocity changes, scripted velocity against
//   the analytic derivative;
// - DisturbanceSchedule: each event handed out once, in time order, also after add();
// - CameraSimulator: no measurement outside the cone or behind the camera; the
//   normalised errors zᵀR⁻¹z of in-view measurements average 3 (χ²₃) and their
//   sample covariance matches R; dropout frequency; latency delays delivery;
// - information_rate_camera: information scales with the rate;
// - TeamPlant (RK4): a hovering quadrotor and hexarotor stay put; with zero
//   rotor forces the quadrotor falls as z0 - g t²/2 (exact for RK4, a
//   polynomial of degree 2); γ integrates a held rate exactly; the quaternion
//   is unit after every period; disturbances move p by the step and v by J/m;
// - CsvWriter: header and rows read back, a short row is reported.
#include <cotrack/model/presets.hpp>
#include <cotrack/sim/camera_simulator.hpp>
#include <cotrack/sim/csv_writer.hpp>
#include <cotrack/sim/disturbance.hpp>
#include <cotrack/sim/random.hpp>
#include <cotrack/sim/target_trajectory.hpp>
#include <cotrack/sim/team_plant.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "check.hpp"

using namespace cotrack;
using namespace cotrack::sim;
using V3 = Vec3<double>;

using Quad = Multirotor<4>;
using Hex = Multirotor<6>;
using QuadTeam = Team<Quad>;
using MixedTeam = Team<Quad, Hex>;

template class cotrack::sim::TeamPlant<QuadTeam>;
template class cotrack::sim::TeamPlant<MixedTeam>;
template class cotrack::sim::Rk4AgentIntegrator<Quad>;

namespace {

void random_source() {
  RandomSource r(42);
  Mat3<double> C;
  C << 2.0, 0.3, -0.1, 0.3, 0.5, 0.05, -0.1, 0.05, 0.05;  // positive definite (Schur complement 0.036)
  const int n = 20000;
  V3 sum = V3::Zero();
  Mat3<double> outer = Mat3<double>::Zero();
  std::vector<V3> draws;
  for (int i = 0; i < n; ++i) {
    const V3 x = r.normal3(C);
    draws.push_back(x);
    sum += x;
    outer += x * x.transpose();
  }
  const V3 m = sum / n;
  const Mat3<double> S = outer / n - m * m.transpose();
  for (int i = 0; i < 3; ++i) {
    CHECK(std::abs(m(i)) < 5 * std::sqrt(C(i, i) / n));
    for (int j = 0; j < 3; ++j) CHECK(std::abs(S(i, j) - C(i, j)) < 5 * std::sqrt((C(i, i) * C(j, j) + C(i, j) * C(i, j)) / n));
  }
  // A singular covariance (rank 1) is fine: draws lie on its range.
  Mat3<double> rank1 = V3(1, 2, 3) * V3(1, 2, 3).transpose();
  const V3 y = r.normal3(rank1);
  CHECK(cross<double>(y, V3(1, 2, 3)).norm() < 1e-9 * (1 + y.norm()));

  bool in_range = true;
  for (int i = 0; i < 1000; ++i) {
    const double u = r.uniform();
    in_range = in_range && u >= 0 && u < 1;
  }
  CHECK(in_range);
  RandomSource a(7), b(7), c(8);
  const double xa = a.normal(), xb = b.normal(), xc = c.normal();
  CHECK(xa == xb);
  CHECK(xa != xc);
}

void target_trajectory() {
  const TargetTrajectory still = TargetTrajectory::fixed(V3(1, 2, 0));
  CHECK_MATRIX_NEAR(still.position(12.0), V3(1, 2, 0), 0.0);
  CHECK_MATRIX_NEAR(still.velocity(3.0), V3::Zero(), 0.0);

  // At rest until 1 s, then (0.5, 0, 0) until 3 s, then (0, -0.2, 0.1); given unsorted.
  const TargetTrajectory t = TargetTrajectory::piecewise_velocity(
      V3(0, 0, 0), {{3.0, V3(0, -0.2, 0.1)}, {1.0, V3(0.5, 0, 0)}});
  CHECK_MATRIX_NEAR(t.position(0.5), V3::Zero(), 1e-15);
  CHECK_MATRIX_NEAR(t.position(2.0), V3(0.5, 0, 0), 1e-15);
  CHECK_MATRIX_NEAR(t.position(3.0), V3(1.0, 0, 0), 1e-15);
  CHECK_MATRIX_NEAR(t.position(5.0), V3(1.0, -0.4, 0.2), 1e-15);
  CHECK_MATRIX_NEAR(t.velocity(2.0), V3(0.5, 0, 0), 0.0);
  CHECK_MATRIX_NEAR(t.velocity(3.0), V3(0, -0.2, 0.1), 0.0);
  CHECK_MATRIX_NEAR(t.velocity(0.2), V3::Zero(), 0.0);
  CHECK((t.position(3.0 + 1e-9) - t.position(3.0 - 1e-9)).norm() < 1e-8);  // continuous

  const TargetTrajectory s = TargetTrajectory::scripted([](double time) { return V3(std::sin(time), 0, 2 * time); });
  CHECK_MATRIX_NEAR(s.position(0.7), V3(std::sin(0.7), 0, 1.4), 0.0);
  CHECK_MATRIX_NEAR(s.velocity(0.7), V3(std::cos(0.7), 0, 2), 1e-6);
}

void disturbance_schedule() {
  DisturbanceSchedule d({{2.0, 1, DisturbanceKind::PositionStep, V3(1, 0, 0)},
                         {1.0, 0, DisturbanceKind::ForceImpulse, V3(0, 1, 0)}});
  std::vector<double> seen;
  auto collect = [&](const Disturbance& e) { seen.push_back(e.time); };
  CHECK(d.due(0.5, collect) == 0);
  CHECK(d.due(1.0, collect) == 1);
  CHECK(d.due(1.5, collect) == 0);
  d.add({1.7, 0, DisturbanceKind::PositionStep, V3(0, 0, 1)});
  CHECK(d.due(10.0, collect) == 2);
  CHECK(d.due(20.0, collect) == 0);
  CHECK(seen.size() == 3 && seen[0] == 1.0 && seen[1] == 1.7 && seen[2] == 2.0);
}

void camera_simulator() {
  const Camera cam;  // downward, 50° half angle
  const Vec4<double> level = quat_identity<double>();
  const V3 p(0.4, -0.3, 2.0);
  const V3 target(0, 0, 0);

  CameraSimulator sim(cam, 3, {}, 11);
  const int n = 4000;
  double nees = 0;
  V3 sum = V3::Zero();
  Mat3<double> outer = Mat3<double>::Zero();
  int delivered = 0;
  const Mat3<double> R = cam.covariance(cam.center(p, level), target);
  for (int i = 0; i < n; ++i) {
    CHECK(sim.observe(0.05 * i, p, level, target));
    delivered += sim.deliver(0.05 * i, [&](const SimulatedMeasurement& m) {
      const V3 e = m.z - target;
      nees += e.dot(m.R.inverse() * e);
      sum += e;
      outer += e * e.transpose();
      if (m.agent != 3) CHECK(m.agent == 3);
      if (!m.R.isApprox(R, 1e-12)) CHECK(m.R.isApprox(R, 1e-12));
    });
  }
  CHECK(delivered == n);
  // χ²₃ has mean 3 and variance 6: 5 standard errors of the mean of n draws.
  CHECK(std::abs(nees / n - 3.0) < 5 * std::sqrt(6.0 / n));
  const Mat3<double> S = outer / n;
  CHECK(std::abs(S(2, 2) - R(2, 2)) < 0.15 * R(2, 2));
  CHECK(std::abs(S(0, 0) - R(0, 0)) < 0.15 * R(0, 0));

  // Outside the cone (60° off axis) and behind the camera: nothing.
  CameraSimulator blind(cam, 0, {}, 1);
  const V3 far_side(2.0 * std::tan(60 * std::numbers::pi / 180), 0, 0);
  CHECK(!blind.observe(0, V3(0, 0, 2), level, far_side));
  CHECK(!blind.observe(0.1, V3(0, 0, -1), level, target));
  CHECK(blind.deliver(1.0, [](const SimulatedMeasurement&) {}) == 0);
  CHECK(!blind.in_view());

  // Dropout: about 30 % of 5000 images are lost (binomial, 5 standard deviations).
  CameraSimulator lossy(cam, 0, {.dropout_probability = 0.3}, 5);
  int got = 0;
  for (int i = 0; i < 5000; ++i) {
    lossy.observe(i, p, level, target);
    got += lossy.deliver(i, [](const SimulatedMeasurement&) {});
  }
  CHECK(std::abs(got - 3500) < 5 * std::sqrt(5000 * 0.3 * 0.7));

  // Latency 0.12 s: an image at t = 1 arrives at 1.12, not at 1.1.
  CameraSimulator late(cam, 0, {.latency = 0.12}, 5);
  late.observe(1.0, p, level, target);
  CHECK(late.deliver(1.1, [](const SimulatedMeasurement&) {}) == 0);
  double taken = -1, when = -1;
  CHECK(late.deliver(1.12, [&](const SimulatedMeasurement& m) {
    taken = m.taken;
    when = m.delivered;
  }) == 1);
  CHECK_NEAR(taken, 1.0, 0.0);
  CHECK_NEAR(when, 1.12, 1e-15);

  bool threw = false;
  try {
    CameraSimulator bad(cam, 0, {.dropout_probability = 1.0}, 1);
  } catch (const std::invalid_argument&) {
    threw = true;
  }
  CHECK(threw);

  const Camera fast = information_rate_camera(cam, 20);
  const Mat3<double> I1 = cam.information(p, level, target), I20 = fast.information(p, level, target);
  CHECK_MATRIX_NEAR(I20, 20 * I1, 1e-9 * I20.norm());
}

void team_plant() {
  const Quad quad = presets::thesis_quadrotor();
  const Hex hex = presets::tilted_hexarotor();
  MixedTeam team(quad, hex);
  TeamPlant<MixedTeam> plant(team, {.rk4_substeps = 5});
  auto x = team.hover_state({V3(1, 2, 3), V3(-1, 0, 2)});
  const auto x0 = x;
  const Vec<double, MixedTeam::nu> u = Vec<double, MixedTeam::nu>::Zero();
  for (int k = 0; k < 100; ++k) CHECK(plant.advance(x, u, 0.05) == PlantStatus::Ok);
  CHECK((x - x0).cwiseAbs().maxCoeff() < 1e-9);

  // Free fall: γ = 0, u = 0 ⇒ z(t) = z0 - g t²/2, RK4 exact for this quadratic.
  QuadTeam solo(quad);
  TeamPlant<QuadTeam> fall(solo, {.rk4_substeps = 1});
  auto xf = solo.hover_state({V3(0, 0, 10)});
  xf.segment<4>(Quad::ig).setZero();
  const Vec<double, 4> zero = Vec<double, 4>::Zero();
  for (int k = 0; k < 20; ++k) fall.advance(xf, zero, 0.05);
  CHECK_NEAR(xf(2), 10 - 0.5 * quad.params.gravity * 1.0, 1e-9);
  CHECK_NEAR(xf(Quad::iv + 2), -quad.params.gravity, 1e-9);

  // A held rate integrates into the forces exactly; the attitude stays unit while spinning.
  auto xs = solo.hover_state({V3(0, 0, 2)});
  Vec<double, 4> rate;
  rate << 4, -4, 4, -4;  // yaw torque, thrust unchanged
  const Vec<double, 4> gamma0 = xs.segment<4>(Quad::ig);
  for (int k = 0; k < 10; ++k) {
    fall.advance(xs, rate, 0.05);
    CHECK_NEAR(xs.segment<4>(Quad::iq).norm(), 1.0, 1e-14);
  }
  const Vec<double, 4> gamma_expected = gamma0 + 0.5 * rate;
  const Vec<double, 4> gamma_now = xs.segment<4>(Quad::ig);
  CHECK_MATRIX_NEAR(gamma_now, gamma_expected, 1e-12);
  CHECK(xs(Quad::iw + 2) != 0);

  // Disturbances.
  auto xd = x0;
  CHECK(plant.apply({0, 1, DisturbanceKind::PositionStep, V3(1.5, -1, 0)}, xd));
  CHECK_MATRIX_NEAR(xd.segment<3>(MixedTeam::x_offset<1> + Hex::ip), V3(0.5, -1, 2), 1e-15);
  CHECK(plant.apply({0, 0, DisturbanceKind::ForceImpulse, V3(0, 2.78, 0)}, xd));
  CHECK_MATRIX_NEAR(xd.segment<3>(Quad::iv), V3(0, 2.78 / quad.params.mass, 0), 1e-15);
  CHECK(!plant.apply({0, 2, DisturbanceKind::PositionStep, V3(1, 0, 0)}, xd));

  Vec<double, MixedTeam::nu> bad = u;
  bad(0) = std::nan("");
  auto xb = x0;
  CHECK(plant.advance(xb, bad, 0.05) == PlantStatus::InvalidInput);
  CHECK(plant.advance(xb, u, 0.0) == PlantStatus::InvalidInput);
  CHECK((xb - x0).norm() == 0);
}

void csv_writer() {
  const std::string path = (std::filesystem::temp_directory_path() / "cotrack_sim_test.csv").string();
  {
    CsvWriter w;
    CHECK(w.open(path, {"t", "p_x", "p_y", "p_z"}));
    CHECK(w.add(0.5).add(V3(1, 2, 3)).end_row());
    CHECK(w.add(1.0).add(V3(4, 5, 6) * 0.5).end_row());
    CHECK(w.ok());
    CHECK(w.rows() == 2);
  }
  std::ifstream in(path);
  std::string header, row1, row2;
  std::getline(in, header);
  std::getline(in, row1);
  std::getline(in, row2);
  CHECK(header == "t,p_x,p_y,p_z");
  CHECK(row1 == "0.5,1,2,3");
  CHECK(row2 == "1,2,2.5,3");
  {
    CsvWriter w;
    CHECK(w.open(path, {"a", "b"}));
    CHECK(!w.add(1.0).end_row());
    CHECK(!w.ok());
  }
  std::filesystem::remove(path);
  const std::vector<std::string> c = vector_columns("q", 4, "wxyz");
  CHECK(c.size() == 4 && c[0] == "q_w" && c[3] == "q_z");
  CsvWriter nowhere;
  CHECK(!nowhere.open("/nonexistent-dir/x.csv", {"a"}));
}

}  // namespace

int main() {
  random_source();
  target_trajectory();
  disturbance_schedule();
  camera_simulator();
  team_plant();
  csv_writer();
  return cotrack_test::report("sim");
}
