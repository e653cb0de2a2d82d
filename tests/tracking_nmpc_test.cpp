// Specification of TrackingNmpc's optimisation (nmpc/tracking_nmpc.hpp and ocp/tracking/,
// solve/condense.hpp, ocp/coupled_step.hpp): the condensed QP's gradient is the
// gradient of the nonlinear objective (central finite differences of
// evaluate_cost), its Hessian is the objective's where the residuals vanish
// (second differences), the coupled RK4 block sensitivities are the derivatives of the
// coupled map, repeated SQP iterations reach a KKT point, and the perception term
// moves a quadrotor the way the thesis reports (section 6.2.1); the gradients and
// sensitivities also with the cameras' image-angle terms (the marker camera).
#include <cotrack/math/jacobian.hpp>
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/nmpc/tracking_nmpc.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPCs used here are compiled once, in instances/

using namespace cotrack;

using Quad = Multirotor<4>;
using Solo = Team<Quad>;
using Duo = HomogeneousTeam<Quad, 2>;
template class cotrack::CoupledStep<Duo, ConstantVelocity>;
template class cotrack::AgentCondensing<17, 4, 6, 10>;

namespace {

/// Reference weights with the horizontal position free, as in section 6.2.1.
ReferenceWeights free_horizontal() {
  ReferenceWeights w;
  w.position = Vec3<double>(0, 0, 0.1);
  return w;
}

/// The condensed gradient after the first linearisation (forward-simulated plan,
/// no gaps, Δx0 = 0) equals ½ ∇ of the nonlinear objective (J = Σ‖r‖², the QP
/// models ½ J), by central differences in every input. With `obstacles` > 0,
/// that many spheres 0.6 m around the first agent (inside radius + margin, so
/// every obstacle row starts active) add as many coupling rows per node and agent:
/// 3 + 5 exercises the register-blocked coupling products, 3 + 14 the general
/// product beyond their 16 rows.
template <class TeamT, int N>
void check_gradient(TeamT team, const typename TrackingNmpc<TeamT, ConstantPosition, N>::State& x0,
                    PerceptionObjective objective, double tolerance, int obstacles = 0) {
  NmpcSettings settings;
  settings.perception = objective;
  settings.perception_weight = 1e3;
  settings.avoidance.weight = 10.0;
  settings.avoidance.agent_distance = 3.0;
  settings.max_obstacles = obstacles;
  TrackingNmpc<TeamT, ConstantPosition, N> nmpc(team, ConstantPosition{}, settings);
  for (int a = 0; a < TeamT::size; ++a) nmpc.set_weights(a, free_horizontal());
  nmpc.set_static_target(Vec3<double>(0.3, -0.2, 0));
  std::vector<SphereObstacle> spheres(static_cast<std::size_t>(obstacles));
  for (int i = 0; i < obstacles; ++i) {
    // Golden-angle spiral on the sphere of radius 0.6 m around the first agent.
    const double z = 1.0 - (2.0 * i + 1.0) / obstacles, rho = std::sqrt(1.0 - z * z), phi = 2.39996 * i;
    spheres[static_cast<std::size_t>(i)].center =
        x0.template head<3>() + 0.6 * Vec3<double>(rho * std::cos(phi), rho * std::sin(phi), z);
    spheres[static_cast<std::size_t>(i)].radius = 0.3;
  }
  CHECK(nmpc.set_obstacles(spheres.data(), obstacles));
  const Mat3<double> P0 = Vec3<double>(2e-3, 3e-3, 1e-2).asDiagonal();
  nmpc.step(x0, P0);
  const Eigen::VectorXd g = nmpc.condensed_gradient();

  std::array<Vec<double, TeamT::nu>, N> inputs;
  for (auto& u : inputs) u.setZero();
  double worst = 0;
  const double h = 1e-4;
  for (int j = 0; j < N * TeamT::nu; ++j) {
    auto plus = inputs, minus = inputs;
    plus[j / TeamT::nu](j % TeamT::nu) += h;
    minus[j / TeamT::nu](j % TeamT::nu) -= h;
    const double fd = (nmpc.evaluate_cost(x0, P0, plus).total() - nmpc.evaluate_cost(x0, P0, minus).total()) / (2 * h);
    worst = std::max(worst, std::abs(0.5 * fd - g(j)) / std::max(1e-3, std::abs(g(j))));
  }
  const double avoidance = nmpc.evaluate_cost(x0, P0, inputs).avoidance;
  std::printf("gradient check (%s, %d agents, %d obstacles): worst relative error %.2e, |g| = %.3e, "
              "avoidance cost %.3e\n",
              to_string(objective), TeamT::size, obstacles, worst, g.norm(), avoidance);
  CHECK(g.norm() > 1e-6);  // something to compare
  if (obstacles > 0) CHECK(avoidance > 0);  // the obstacle rows are active
  CHECK(worst < tolerance);
}

/// `c` with the marker camera's image-angle terms on (model/camera.hpp): depth
/// worse off the image centre, both variances worse for an oblique tag.
Camera with_angle_terms(Camera c) {
  c.f_z = 1000 * c.f_xy;
  c.offcentre_lateral = 2;
  c.offcentre_depth = 20;
  c.oblique_lateral = 2000;
  c.oblique_depth = 11;
  return c;
}

/// The coupled step's blocks are the Jacobian of the coupled RK4 map (with the
/// cameras' image-angle terms if `angle_terms`).
void check_coupled_step_sensitivities(bool angle_terms) {
  Duo team(presets::thesis_quadrotor(), presets::thesis_quadrotor());
  if (angle_terms)
    for (Camera& c : team.cameras) c = with_angle_terms(c);
  KalmanBucy<ConstantVelocity> kb{ConstantVelocity{}};
  Vec<double, Duo::nx> x = team.hover_state({Vec3<double>(0.8, 0, 2), Vec3<double>(-0.7, 0.2, 1.8)});
  x.segment<4>(3) = quat_exp<double>(Vec3<double>(0.1, -0.05, 0.2));
  x.segment<3>(10) = Vec3<double>(0.2, -0.1, 0.3);
  x.segment<4>(13) += Vec4<double>(0.1, -0.2, 0.05, 0.0);
  Vec<double, Duo::nu> u;
  u << 1, -2, 0.5, 3, -1, 0.2, 0.4, -0.3;
  Mat<double, 6, 6> P = Mat<double, 6, 6>::Identity() * 1e-2;
  P(0, 3) = P(3, 0) = 2e-3;
  const Vec<double, 21> p = KalmanBucy<ConstantVelocity>::pack<double>(P);
  const Vec3<double> t1(0.15, 0.25, 0);
  const double h = 0.05;
  using Step = CoupledStep<Duo, ConstantVelocity>;
  Step::Result r;
  Step::step(team, kb, x, u, p, t1, h, r);
  CHECK(r.status == CovarianceStepStatus::Converged);

  // Stack (x, u, p) into one vector and difference the coupled map.
  constexpr int nz = Duo::nx + Duo::nu + 21;
  Vec<double, nz> z;
  z << x, u, p;
  auto map = [&](const Vec<double, nz>& v) {
    Step::Result out;
    Step::step(team, kb, v.head<Duo::nx>(), v.segment<Duo::nu>(Duo::nx), v.tail<21>(), t1, h, out);
    Vec<double, Duo::nx + 21> y;
    y << std::get<0>(out.agents).x_next, std::get<1>(out.agents).x_next, out.p_next;
    return y;
  };
  const Mat<double, Duo::nx + 21, nz> J = numeric_jacobian<Duo::nx + 21, nz>(map, z, 1e-6);
  // Agent 0 rows.
  const auto& b0 = std::get<0>(r.agents);
  const auto& b1 = std::get<1>(r.agents);
  const Mat<double, 17, 17> J00 = J.block<17, 17>(0, 0);
  const Mat<double, 17, 4> J0u = J.block<17, 4>(0, Duo::nx);
  CHECK_MATRIX_NEAR(b0.A_x, J00, 1e-6);
  CHECK_MATRIX_NEAR(b0.B_u, J0u, 1e-6);
  const Mat<double, 17, 17> J01 = J.block<17, 17>(0, 17);
  CHECK(J01.norm() < 1e-8);  // agents are decoupled
  const Mat<double, 17, 17> J11 = J.block<17, 17>(17, 17);
  CHECK_MATRIX_NEAR(b1.A_x, J11, 1e-6);
  // Covariance rows: scale-aware, P ~ 1e-2.
  const Mat<double, 21, 21> Jpp = J.block<21, 21>(Duo::nx, nz - 21);
  const Mat<double, 21, 17> Jp0 = J.block<21, 17>(Duo::nx, 0);
  const Mat<double, 21, 17> Jp1 = J.block<21, 17>(Duo::nx, 17);
  const Mat<double, 21, 4> Jpu1 = J.block<21, 4>(Duo::nx, Duo::nx + 4);
  CHECK_MATRIX_NEAR(r.P_p, Jpp, 1e-6);
  CHECK_MATRIX_NEAR(b0.P_x(), Jp0, 1e-7);
  CHECK_MATRIX_NEAR(b1.P_x(), Jp1, 1e-7);
  CHECK_MATRIX_NEAR(b1.P_u, Jpu1, 1e-9);
  CHECK(b0.P_x().norm() > 1e-6);  // the camera information does couple

  // ∂p+/∂z+ for agent 1's end pose z+ = (p, q), which condensing uses: difference
  // the implicit covariance step alone in that pose.
  auto covariance_in_pose = [&](const Vec<double, 7>& z1) {
    const Mat3<double> W =
        camera_information(team.cameras[0], b0.x_next.segment<3>(0), b0.x_next.segment<4>(3), t1).W +
        camera_information(team.cameras[1], z1.head<3>(), z1.tail<4>(), t1).W;
    CovarianceStep<ConstantVelocity> cov;
    cov.solve(kb, p, W, h, nullptr, false);
    return cov.p_next;
  };
  Vec<double, 7> z1;
  z1 << b1.x_next.segment<3>(0), b1.x_next.segment<4>(3);
  const Mat<double, 21, 7> Jpz1 = numeric_jacobian<21, 7>(covariance_in_pose, z1, 1e-6);
  CHECK_MATRIX_NEAR(b1.P_z, Jpz1, 1e-7);
  CHECK(b1.P_z.norm() > 1e-6);
}

/// Where every residual vanishes (hover at the reference, perception off, zero
/// input rates) the Gauss-Newton Hessian is the exact one: the QP's H equals
/// ½ ∇² of the nonlinear objective, checked by central second differences of
/// evaluate_cost along random input directions, dᵀHd = ½ (J(hd) - 2J(0) + J(-hd)) / h².
/// This checks the condensed reference and input terms (the cost-to-go and Γ)
/// independently of how they are assembled.
void check_hessian_at_hover() {
  NmpcSettings settings;
  settings.perception = PerceptionObjective::None;
  const Quad quad = presets::thesis_quadrotor();
  TrackingNmpc<Solo, ConstantPosition, 20> nmpc(Solo(quad), ConstantPosition{}, settings);
  AgentReference ref;
  ref.position = Vec3<double>(0.5, -0.3, 2.0);
  nmpc.set_reference(0, ref);
  nmpc.set_static_target(Vec3<double>::Zero());
  const Vec<double, 17> x0 = quad.hover_state(ref.position);
  const Mat3<double> P0 = Mat3<double>::Identity() * 1e-2;
  CHECK(nmpc.step(x0, P0).status == NmpcStatus::Ok);
  const Eigen::MatrixXd& H = nmpc.qp_hessian();

  std::array<Vec<double, 4>, 20> zero;
  for (auto& u : zero) u.setZero();
  const double J0 = nmpc.evaluate_cost(x0, P0, zero).total();
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  const double h = 1e-3;
  double worst = 0;
  for (int trial = 0; trial < 30; ++trial) {
    Eigen::VectorXd d(80);
    for (int i = 0; i < 80; ++i) d(i) = normal(rng);
    auto plus = zero, minus = zero;
    for (int k = 0; k < 20; ++k) {
      plus[k] = h * d.segment<4>(4 * k);
      minus[k] = -h * d.segment<4>(4 * k);
    }
    const double second = (nmpc.evaluate_cost(x0, P0, plus).total() - 2 * J0 +
                           nmpc.evaluate_cost(x0, P0, minus).total()) / (h * h);
    const double model = d.dot(H * d);
    worst = std::max(worst, std::abs(0.5 * second - model) / model);
  }
  std::printf("Hessian at hover: J(0) = %.2e, worst relative error of d'Hd over 30 directions %.2e\n", J0, worst);
  CHECK(J0 < 1e-20);
  CHECK(worst < 1e-5);
}

/// Repeated SQP iterations from a fixed state converge to a KKT point: the
/// final step vanishes, so the QP's stationarity g + Aᵀλ + μ = -H Δu → 0.
template <class TeamT>
void check_kkt(TeamT team, const typename TrackingNmpc<TeamT, ConstantPosition, 20>::State& x0) {
  NmpcSettings settings;
  settings.sqp_iterations = 40;
  settings.perception_weight = 100;
  TrackingNmpc<TeamT, ConstantPosition, 20> nmpc(team, ConstantPosition{}, settings);
  for (int a = 0; a < TeamT::size; ++a) nmpc.set_weights(a, free_horizontal());
  nmpc.set_static_target(Vec3<double>(0.4, 0.1, 0));
  const Mat3<double> P0 = Mat3<double>::Identity() * 5e-3;
  const NmpcResult r = nmpc.step(x0, P0);
  CHECK(r.status == NmpcStatus::Ok);
  const Eigen::VectorXd Hdu = nmpc.qp_hessian() * nmpc.last_step();
  const double kkt = Hdu.norm() / std::max(1.0, nmpc.condensed_gradient().norm());
  std::printf("KKT after %d SQP iterations (%d agents): relative residual %.2e, last |du| %.2e\n",
              r.sqp_iterations, TeamT::size, kkt, r.step_norm);
  CHECK(kkt < 1e-6);
  // A converged plan also has (numerically) no multiple-shooting gaps left: the
  // planned states are the simulation of the planned inputs.
  const NmpcCost planned = nmpc.evaluate_cost(x0, P0, nmpc.planned_inputs());
  CHECK_NEAR(planned.total(), r.cost.total(), 1e-6 * std::max(1.0, r.cost.total()));
}

/// Section 6.2.1: perception on, static target, height reference 2 m, horizontal
/// references free: the predicted trajectory heads for the point above the target,
/// pulled by the distance law, or (`off_centre_pull`) by the off-centre depth term.
void check_perception_pulls_towards_target(bool off_centre_pull) {
  NmpcSettings settings;
  settings.perception_weight = 100;
  settings.sqp_iterations = 5;
  // With constant variances a single camera's tr P does not depend on where it
  // looks from (tr Λ^{-1/2} is rotation invariant); the pull towards the point
  // above the target comes from the variances growing with distance.
  Solo solo(presets::thesis_quadrotor());
  solo.cameras[0].variance_growth = 1.0;
  if (off_centre_pull) {  // the same pull from the depth variance growing off the image centre alone
    solo.cameras[0].variance_growth = 0;
    solo.cameras[0].f_z = 1000 * solo.cameras[0].f_xy;
    solo.cameras[0].offcentre_depth = 20;
  }
  TrackingNmpc<Solo, ConstantPosition, 20> nmpc(solo, ConstantPosition{}, settings);
  nmpc.set_weights(0, free_horizontal());
  AgentReference ref;
  ref.position = Vec3<double>(1.0, 0.5, 2.0);
  nmpc.set_reference(0, ref);
  nmpc.set_static_target(Vec3<double>::Zero());
  const Vec<double, 17> x0 = presets::thesis_quadrotor().hover_state(Vec3<double>(1.0, 0.5, 2.0));
  const NmpcResult r = nmpc.step(x0, Mat3<double>::Identity() * 2e-3);
  CHECK(r.status == NmpcStatus::Ok);
  const Vec3<double> start = x0.head<3>();
  const Vec3<double> end = nmpc.planned_states()[20].head<3>();
  const double before = start.head<2>().norm(), after = end.head<2>().norm();
  std::printf("perception (%s): horizontal distance to target %.3f m -> %.3f m over the horizon\n",
              off_centre_pull ? "off-centre depth term" : "distance law", before, after);
  CHECK(after < before - 0.01);
  // Perception off: the same quadrotor holds its position.
  nmpc.set_perception(PerceptionObjective::None, 0);
  nmpc.reset();
  nmpc.step(x0, Mat3<double>::Identity() * 2e-3);
  CHECK((nmpc.planned_states()[20].head<3>() - start).norm() < 1e-3);
}

}  // namespace

int main() {
  check_coupled_step_sensitivities(false);
  check_coupled_step_sensitivities(true);

  const Quad quad = presets::thesis_quadrotor();
  Vec<double, 17> x1 = quad.hover_state(Vec3<double>(0.9, -0.4, 1.8));
  x1.segment<4>(3) = quat_exp<double>(Vec3<double>(0.05, -0.08, 0.3));
  x1.segment<3>(7) = Vec3<double>(0.2, 0.1, -0.1);
  check_gradient<Solo, 20>(Solo(quad), x1, PerceptionObjective::TraceP, 2e-4);
  check_gradient<Solo, 20>(Solo(quad), x1, PerceptionObjective::DeterminantP, 2e-4);
  check_gradient<Solo, 20>(Solo(quad), x1, PerceptionObjective::TraceR, 2e-4);
  check_gradient<Solo, 20>(Solo(quad), x1, PerceptionObjective::TraceR, 2e-4, 5);
  check_gradient<Solo, 20>(Solo(quad), x1, PerceptionObjective::TraceP, 2e-4, 14);

  Duo duo(quad, quad);
  Vec<double, 34> x2 = duo.hover_state({Vec3<double>(0.9, -0.4, 1.8), Vec3<double>(-0.6, 0.7, 2.1)});
  x2.segment<3>(17 + 7) = Vec3<double>(-0.1, 0.2, 0.0);
  check_gradient<Duo, 20>(duo, x2, PerceptionObjective::TraceP, 2e-4);
  // The marker camera's image-angle terms: the same exact gradients.
  Solo solo_marker(quad);
  solo_marker.cameras[0] = with_angle_terms(solo_marker.cameras[0]);
  check_gradient<Solo, 20>(solo_marker, x1, PerceptionObjective::TraceP, 2e-4);
  Duo duo_marker = duo;
  for (Camera& c : duo_marker.cameras) c = with_angle_terms(c);
  check_gradient<Duo, 20>(duo_marker, x2, PerceptionObjective::TraceP, 2e-4);

  check_hessian_at_hover();
  check_kkt<Solo>(Solo(quad), x1);
  check_kkt<Duo>(duo, x2);
  check_perception_pulls_towards_target(false);
  check_perception_pulls_towards_target(true);
  return cotrack_test::report("tracking_nmpc");
}
