// Specification of TrackingNmpc's condensed QP (qp_gradient, qp_hessian,
// qp_constraints and the bounds) by an oracle that shares none of the NMPC's
// condensing, sensitivity or residual code. At an iterate with multiple-shooting
// gaps (a control period that is not a multiple of h, so the shifted plan is
// interpolated) and a measured state away from the plan's node 0, with tr P
// perception, agent-agent avoidance and an obstacle active:
// - qp_gradient() and qp_hessian() are the gradient at Δu = 0 and the Hessian of
//   the Gauss-Newton model
//     ½ Σ_k ‖r_k + J_k Δz_k‖² + ½ Σ_k w_u ‖ū_k + Δu_k‖²
//   along the lifted rollout Δz_k+1 = A_k Δz_k + B_k Δu_k + d_k from
//   Δz_0 = (x0 - x̄_0, p0 - p̄_0). A_k, B_k are central differences of the
//   nonlinear coupled step (CoupledStep::step is the model; quaternion entries
//   are plain coordinates, as in the NMPC), d_k = F(z̄_k, ū_k) - z̄_k+1 the gaps
//   of the recorded plan, and r_k the residuals written here from the equations
//   (ocp/costs.hpp) with central-difference Jacobians J_k (node N uses u_N-1);
// - the rotor-force rows are the γ rows of the same rollout, with bounds
//   γ_min - γ̂_k and γ_max - γ̂_k around its zero-input prediction γ̂_k, and the
//   simple bounds are rate_min - ū_k, rate_max - ū_k;
// for two quadrotors observing a constant-position target (the second camera with
// the marker camera's image-angle terms), and a quadrotor with a tilted hexarotor
// observing a constant-velocity one (the shared instances).
// The lost-target pull (NmpcSettings::lost_target_pull) is on, with a gate cone
// narrow enough that both agents count as partly lost: its residual is
// written here from LostTargetPull's rule, its gate from the level camera's
// geometry at the plan's node 0.
// Before comparing, the test confirms what makes the comparison meaningful: the
// gaps and Δz_0 are non-zero, the hinges are active and away from their kinks,
// both branches of the guarded square root occur, and every cost term carries
// enough of g and H that an error in it would exceed the tolerance.
#include <cotrack/model/presets.hpp>
#include <cotrack/ocp/coupled_step.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "check.hpp"
#include "shared_instances.hpp"  // the NMPCs used here are compiled once, in instances/

using namespace cotrack;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

/// Hamilton product of quaternions stored (w, x, y, z) (docs/decisions.md convention).
Vec4<double> hamilton(const Vec4<double>& a, const Vec4<double>& b) {
  const Vec3<double> av = a.tail<3>(), bv = b.tail<3>();
  Vec4<double> r;
  r(0) = a(0) * b(0) - av.dot(bv);
  const Vec3<double> cross(av(1) * bv(2) - av(2) * bv(1), av(2) * bv(0) - av(0) * bv(2), av(0) * bv(1) - av(1) * bv(0));
  r.tail<3>() = a(0) * bv + b(0) * av + cross;
  return r;
}

/// Rotation vector (angle ∈ [0, π] times axis) of a quaternion, not assumed unit:
/// 2 atan2(‖v‖, w) v / ‖v‖ with q and -q alike.
Vec3<double> rotation_vector(Vec4<double> q) {
  if (q(0) < 0) q = -q;
  const Vec3<double> v = q.tail<3>();
  const double s = v.norm();
  return s > 0 ? Vec3<double>(2 * std::atan2(s, q(0)) / s * v) : Vec3<double>(2 / q(0) * v);
}

/// √x continued by its tangent below the guard (costs.hpp, docs/decisions.md).
double guarded_root(double x, double guard) {
  return x >= guard ? std::sqrt(x) : std::sqrt(guard) + (x - guard) / (2 * std::sqrt(guard));
}

/// R(q) v by the Hamilton product q ⊗ (0, v) ⊗ q*, for unit q.
Vec3<double> rotated(const Vec4<double>& q, const Vec3<double>& v) {
  const Vec4<double> qc(q(0), -q(1), -q(2), -q(3));
  return hamilton(hamilton(q, Vec4<double>(0, v(0), v(1), v(2))), qc).tail<3>();
}

/// max(0, d_safe - ‖a - b‖).
double hinge(const Vec3<double>& a, const Vec3<double>& b, double d_safe) {
  return std::max(0.0, d_safe - (a - b).norm());
}

double relative(const MatrixXd& a, const MatrixXd& b) { return (a - b).norm() / b.norm(); }

/// The set-up of one comparison: what the NMPC is given, and what the oracle
/// rebuilds the problem from (none of it read back from the NMPC but the plan).
template <class TeamT>
struct Setup {
  static constexpr int K = TeamT::size;
  NmpcSettings settings;
  std::array<ReferenceWeights, K> weights;
  std::array<AgentReference, K> references;
  std::vector<SphereObstacle> obstacles;
  Vec3<double> target = Vec3<double>::Zero();
};

/// The optimal control problem written from the equations, around a recorded plan.
template <class Nmpc>
struct Oracle {
  using TeamT = typename Nmpc::TeamType;
  using Target = typename Nmpc::TargetType;
  using Step = CoupledStep<TeamT, Target>;
  static constexpr int N = Nmpc::horizon_nodes, K = Nmpc::K, nx = Nmpc::nx, nu = Nmpc::nu, np = Nmpc::np;
  static constexpr int dim = Nmpc::dim, nz = nx + np, nv = N * nu;
  using Z = Vec<double, nz>;
  using U = Vec<double, nu>;

  const TeamT& team;
  KalmanBucy<Target> kb;
  double h;
  const Setup<TeamT>& setup;
  /// The covariance objective's weight: w, or w (limit / tr P₀)² when tr P₀, the
  /// position block's trace at the plan's node 0, exceeds
  /// NmpcSettings::perception_trace_limit (set by with_trace_limit).
  double perception_weight = setup.settings.perception_weight;
  /// Each agent's gate g of the lost-target pull (set by with_pull_gates).
  std::array<double, K> pull_gate{};
  // Residual rows: reference (18 per agent), perception, agent pairs, obstacles,
  // lost-target pull (2 per agent).
  int pair_rows = K * (K - 1) / 2, obstacle_rows = K * setup.settings.max_obstacles;
  int rows = 18 * K + dim + pair_rows + obstacle_rows + 2 * K;
  bool steps_converged = true;

  /// Agent I's state within the stacked state.
  template <int I>
  static Vec<double, TeamT::template Agent<I>::nx> agent_state(const Z& z) {
    return z.template segment<TeamT::template Agent<I>::nx>(TeamT::template x_offset<I>);
  }
  template <int I>
  static Vec3<double> position(const Z& z) {
    return agent_state<I>(z).template segment<3>(TeamT::template Agent<I>::ip);
  }

  /// F(z, u): one shooting interval of the agents and the covariance.
  Z step(const Z& z, const U& u) {
    typename Step::Result r;
    Step::step(team, kb, z.template head<nx>(), u, z.template tail<np>(), setup.target, h, r);
    steps_converged = steps_converged && r.status == CovarianceStepStatus::Converged;
    Z out;
    TeamT::for_each_agent([&](auto I) {
      out.template segment<TeamT::template Agent<I>::nx>(TeamT::template x_offset<I>) = std::get<I>(r.agents).x_next;
    });
    out.template tail<np>() = r.p_next;
    return out;
  }

  /// Applies NmpcSettings::perception_trace_limit to the weight, for a plan whose
  /// node 0 has the packed covariance p0. Returns tr P₀.
  double with_trace_limit(const Vec<double, np>& p0) {
    const double trace = KalmanBucy<Target>::template unpack<double>(p0).template topLeftCorner<3, 3>().trace();
    const double limit = setup.settings.perception_trace_limit;
    if (limit > 0 && trace > limit) perception_weight *= (limit / trace) * (limit / trace);
    return trace;
  }

  /// The lost-target pull's gates for a plan whose node 0 is z0 and the target:
  /// 1 - σ(κ (cos β - cos θ_g)), β the angle between the ray from the camera
  /// centre and the camera's optical axis with the body turned level about the
  /// vertical (heading kept).
  void with_pull_gates(const Z& z0) {
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      const Camera& camera = team.cameras[I];
      const Vec4<double> q = agent_state<I>(z0).template segment<4>(A::iq);
      const Vec4<double> level = Vec4<double>(q(0), 0, 0, q(3)).normalized();
      const Vec3<double> axis = rotated(level, camera.mounting.col(2));
      const Vec3<double> ray = setup.target - (position<I>(z0) + rotated(q.normalized(), camera.offset));
      const double theta = setup.settings.lost_target_pull.half_angle > 0 ? setup.settings.lost_target_pull.half_angle
                                                                            : camera.fov_half_angle;
      const double t = camera.fov_sharpness * (axis.dot(ray) / ray.norm() - std::cos(theta));
      pull_gate[I] = 1 - 1 / (1 + std::exp(-t));
    });
  }

  /// r(z, u) at one node: every term of the objective but the input's.
  VectorXd residual(const Z& z, const U& u) const {
    VectorXd r = VectorXd::Zero(rows);
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      const auto xa = agent_state<I>(z);
      const Vec<double, A::nu> ua = u.template segment<A::nu>(TeamT::template u_offset<I>);
      const Vec<double, A::nx> f = team.template agent<I>().template dynamics<double>(xa, ua);
      const ReferenceWeights& w = setup.weights[I];
      const AgentReference& ref = setup.references[I];
      const Vec4<double> ref_conjugate(ref.attitude(0), -ref.attitude(1), -ref.attitude(2), -ref.attitude(3));
      auto row = r.segment<18>(18 * I);
      row.template segment<3>(0) = w.position.cwiseSqrt().cwiseProduct(xa.template segment<3>(A::ip) - ref.position);
      row.template segment<3>(3) =
          w.attitude.cwiseSqrt().cwiseProduct(rotation_vector(hamilton(xa.template segment<4>(A::iq), ref_conjugate)));
      row.template segment<3>(6) = w.velocity.cwiseSqrt().cwiseProduct(xa.template segment<3>(A::iv) - ref.velocity);
      row.template segment<3>(9) =
          w.angular_velocity.cwiseSqrt().cwiseProduct(xa.template segment<3>(A::iw) - ref.angular_velocity);
      row.template segment<3>(12) =
          w.acceleration.cwiseSqrt().cwiseProduct(f.template segment<3>(A::iv) - ref.acceleration);
      row.template segment<3>(15) =
          w.angular_acceleration.cwiseSqrt().cwiseProduct(f.template segment<3>(A::iw) - ref.angular_acceleration);
    });
    const auto P = KalmanBucy<Target>::template unpack<double>(Vec<double, np>(z.template tail<np>()));
    for (int i = 0; i < dim; ++i)
      r(18 * K + i) = std::sqrt(perception_weight) * guarded_root(P(i, i), setup.settings.variance_guard);
    const double sa = std::sqrt(setup.settings.avoidance.weight);
    int row = 18 * K + dim;
    TeamT::for_each_agent([&](auto I) {
      TeamT::for_each_agent([&](auto J) {
        if constexpr (J > I) r(row++) = sa * hinge(position<I>(z), position<J>(z), setup.settings.avoidance.agent_distance);
      });
    });
    TeamT::for_each_agent([&](auto I) {
      for (int o = 0; o < setup.settings.max_obstacles; ++o, ++row) {
        if (o >= static_cast<int>(setup.obstacles.size())) continue;
        const SphereObstacle& s = setup.obstacles[static_cast<std::size_t>(o)];
        r(row) = sa * hinge(position<I>(z), s.center, s.radius + setup.settings.avoidance.obstacle_margin);
      }
    });
    const LostTargetPull& pull = setup.settings.lost_target_pull;
    TeamT::for_each_agent([&](auto I) {
      const Vec<double, 2> e = (position<I>(z) - setup.target).template head<2>();
      const double s = 1 + e.squaredNorm() / (pull.scale * pull.scale);
      r.segment<2>(row + 2 * I) = std::sqrt(pull.weight * pull_gate[I]) * std::pow(s, -0.25) * e;
    });
    return r;
  }

  /// Central-difference steps: 1e-5 of each coordinate's scale (1 for states
  /// and inputs of order 1, √(P_ii P_jj) for the covariance entry (i, j)), where
  /// truncation (δ²) and rounding (ε/δ) errors are both near 1e-10 relative.
  Vec<double, nz + nu> steps(const Z& z, const U& u) const {
    Vec<double, nz + nu> d;
    for (int i = 0; i < nx; ++i) d(i) = 1e-5 * std::max(1.0, std::abs(z(i)));
    const auto P = KalmanBucy<Target>::template unpack<double>(Vec<double, np>(z.template tail<np>()));
    for (int i = 0; i < dim; ++i)
      for (int j = i; j < dim; ++j) d(nx + KalmanBucy<Target>::index(i, j)) = 1e-5 * std::sqrt(P(i, i) * P(j, j));
    for (int i = 0; i < nu; ++i) d(nz + i) = 1e-5 * std::max(1.0, std::abs(u(i)));
    return d;
  }

  /// Central differences of g(z, u) in (z, u), as [∂g/∂z | ∂g/∂u].
  template <class G>
  MatrixXd jacobian(G&& g, const Z& z, const U& u) {
    const Vec<double, nz + nu> d = steps(z, u);
    MatrixXd J;
    for (int i = 0; i < nz + nu; ++i) {
      Z zp = z, zm = z;
      U up = u, um = u;
      if (i < nz) {
        zp(i) += d(i);
        zm(i) -= d(i);
      } else {
        up(i - nz) += d(i);
        um(i - nz) -= d(i);
      }
      const VectorXd column = (VectorXd(g(zp, up)) - VectorXd(g(zm, um))) / (2 * d(i));
      if (i == 0) J.setZero(column.size(), nz + nu);
      J.col(i) = column;
    }
    return J;
  }

  /// The quadratic model in Δu, and each term's share of it.
  struct Model {
    MatrixXd H;
    VectorXd g;
    MatrixXd force_rows;     // Δγ_k (k = 1..N, stacked like the QP's rows) as a function of Δu
    VectorXd gamma_predicted;  // γ̂_k, the rollout's γ at Δu = 0, stacked likewise
    std::vector<MatrixXd> term_H;  // reference, perception, agent pairs, obstacles, input
    std::vector<VectorXd> term_g;
    double max_gap = 0;        // max_k ‖d_k‖ (agents' part), ‖d_k‖ (covariance part, relative)
    double max_covariance_gap = 0;
  };

  Model model(const std::array<typename Nmpc::State, N + 1>& xs, const std::array<Vec<double, np>, N + 1>& ps,
              const std::array<U, N>& us, const Z& dz0) {
    std::array<Z, N + 1> zs;
    for (int k = 0; k <= N; ++k) zs[k] << xs[k], ps[k];
    Model m;
    // Lifted rollout Δz_k = S_k Δu + c_k.
    std::vector<MatrixXd> S(N + 1, MatrixXd::Zero(nz, nv));
    std::vector<VectorXd> c(N + 1);
    c[0] = dz0;
    for (int k = 0; k < N; ++k) {
      const MatrixXd AB = jacobian([&](const Z& z, const U& u) { return step(z, u); }, zs[k], us[k]);
      const Z gap = step(zs[k], us[k]) - zs[k + 1];
      m.max_gap = std::max(m.max_gap, gap.template head<nx>().norm());
      m.max_covariance_gap = std::max(m.max_covariance_gap, gap.template tail<np>().norm() / ps[k + 1].norm());
      S[k + 1] = AB.leftCols(nz) * S[k];
      S[k + 1].middleCols(k * nu, nu) += AB.rightCols(nu);
      c[k + 1] = AB.leftCols(nz) * c[k] + gap;
    }
    // Residual terms, by row groups.
    const int groups[6] = {0, 18 * K, 18 * K + dim, 18 * K + dim + pair_rows, rows - 2 * K, rows};
    m.term_H.assign(6, MatrixXd::Zero(nv, nv));
    m.term_g.assign(6, VectorXd::Zero(nv));
    for (int k = 0; k <= N; ++k) {
      const U& u = us[std::min(k, N - 1)];
      const MatrixXd J = jacobian([&](const Z& z, const U& v) { return residual(z, v); }, zs[k], u);
      MatrixXd G = J.leftCols(nz) * S[k];  // the residual's change per Δu ...
      G.middleCols(std::min(k, N - 1) * nu, nu) += J.rightCols(nu);
      const VectorXd rho = residual(zs[k], u) + J.leftCols(nz) * c[k];  // ... and its value at Δu = 0
      for (int t = 0; t < 5; ++t) {
        const int r0 = groups[t], n = groups[t + 1] - groups[t];
        m.term_H[t] += G.middleRows(r0, n).transpose() * G.middleRows(r0, n);
        m.term_g[t] += G.middleRows(r0, n).transpose() * rho.segment(r0, n);
      }
    }
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      for (int j = 0; j < N; ++j)
        for (int r = 0; r < A::nu; ++r) {
          const int v = j * nu + TeamT::template u_offset<I> + r;
          m.term_H[5](v, v) += setup.weights[I].input;
          m.term_g[5](v) += setup.weights[I].input * us[j](TeamT::template u_offset<I> + r);
        }
    });
    m.H = m.term_H[0] + m.term_H[1] + m.term_H[2] + m.term_H[3] + m.term_H[4] + m.term_H[5];
    m.g = m.term_g[0] + m.term_g[1] + m.term_g[2] + m.term_g[3] + m.term_g[4] + m.term_g[5];
    // γ_k = γ̄_k + Δγ_k for k = 1..N: the γ rows of the rollout.
    m.force_rows.setZero(nv, nv);
    m.gamma_predicted.setZero(nv);
    TeamT::for_each_agent([&](auto I) {
      using A = typename TeamT::template Agent<I>;
      const int g0 = TeamT::template x_offset<I> + A::ig;
      for (int k = 1; k <= N; ++k) {
        const int row = (k - 1) * nu + TeamT::template u_offset<I>;
        m.force_rows.middleRows(row, A::nu) = S[k].middleRows(g0, A::nu);
        m.gamma_predicted.segment(row, A::nu) = xs[k].segment(g0, A::nu) + c[k].segment(g0, A::nu);
      }
    });
    return m;
  }
};

/// Runs the NMPC a few control periods, records the prepared plan, feeds back a
/// measured state and covariance away from it, and compares the QP with the oracle.
template <class Nmpc>
void check_qp(const char* name, const typename Nmpc::TeamType& team, const typename Nmpc::TargetType& target,
              const Setup<typename Nmpc::TeamType>& setup, typename Nmpc::State x, typename Nmpc::CovarianceMatrix P,
              const typename Nmpc::State& offset) {
  using TeamT = typename Nmpc::TeamType;
  using O = Oracle<Nmpc>;
  constexpr int N = O::N, nu = O::nu, np = O::np, nx = O::nx, nv = O::nv, K = O::K;
  // A few control periods of τ = 0.74 h, each measured where the plan put the
  // team after τ (interpolated between nodes 0 and 1) plus a fixed offset, then
  // the preparation of the next.
  const typename Nmpc::State x_start = x;
  const typename Nmpc::CovarianceMatrix P_start = P;
  const auto run = [&](const NmpcSettings& settings) {
    auto nmpc = std::make_unique<Nmpc>(team, target, settings);
    for (int a = 0; a < K; ++a) {
      CHECK(nmpc->set_weights(a, setup.weights[static_cast<std::size_t>(a)]));
      CHECK(nmpc->set_reference(a, setup.references[static_cast<std::size_t>(a)]));
    }
    CHECK(nmpc->set_obstacles(setup.obstacles.data(), static_cast<int>(setup.obstacles.size())));
    CHECK(nmpc->set_static_target(setup.target) == NmpcStatus::Ok);
    const double s = settings.control_period / nmpc->interval();
    x = x_start;
    P = P_start;
    for (int i = 0; i < 3; ++i) {
      CHECK(nmpc->step(x, P).status == NmpcStatus::Ok);
      x = (1 - s) * nmpc->planned_states()[0] + s * nmpc->planned_states()[1] + offset;
      P = 1.05 * ((1 - s) * nmpc->planned_covariance(0) + s * nmpc->planned_covariance(1));
      TeamT::for_each_agent([&](auto I) {
        auto q = x.template segment<4>(TeamT::template x_offset<I> + TeamT::template Agent<I>::iq);
        q.normalize();
      });
    }
    CHECK(nmpc->prepare() == NmpcStatus::Ok);
    return nmpc;
  };
  // The guard of √P_ii at the median variance of a first run's plan, so that
  // both branches of the guarded root occur in the run compared.
  std::vector<double> variances;
  {
    const auto probe = run(setup.settings);
    for (int k = 0; k <= N; ++k)
      for (int i = 0; i < O::dim; ++i) variances.push_back(probe->planned_covariance(k)(i, i));
    std::sort(variances.begin(), variances.end());
  }
  Setup<TeamT> guarded = setup;
  guarded.settings.variance_guard = variances[variances.size() / 2];
  const auto nmpc_ptr = run(guarded.settings);
  Nmpc& nmpc = *nmpc_ptr;
  const auto xs = nmpc.planned_states();
  const auto us = nmpc.planned_inputs();
  std::array<Vec<double, np>, N + 1> ps;
  for (int k = 0; k <= N; ++k) ps[k] = KalmanBucy<typename Nmpc::TargetType>::pack(nmpc.planned_covariance(k));
  const NmpcResult result = nmpc.feedback(x, P);
  CHECK(result.status == NmpcStatus::Ok);
  CHECK(!result.bounds_relaxed);  // the oracle's bounds are the unrelaxed ones

  O oracle{nmpc.team(), KalmanBucy<typename Nmpc::TargetType>{target}, nmpc.interval(), guarded};
  const double trace_p0 = oracle.with_trace_limit(ps[0]);
  std::printf("%s: tr P0 of the plan %.3g m^2, perception weight %.3g of %.3g (trace limit %.3g m^2)\n", name,
              trace_p0, oracle.perception_weight, guarded.settings.perception_weight,
              guarded.settings.perception_trace_limit);
  typename O::Z z0;
  z0 << xs[0], ps[0];
  oracle.with_pull_gates(z0);
  std::printf("%s: lost-target pull gates %.3f, %.3f\n", name, oracle.pull_gate[0], oracle.pull_gate[1]);
  CHECK(oracle.pull_gate[0] > 0.1 && oracle.pull_gate[0] < 0.99 && oracle.pull_gate[1] > 0.1 &&
        oracle.pull_gate[1] < 0.99);  // the gate itself is compared, not only its saturations
  typename O::Z dz0;
  dz0 << x - xs[0], KalmanBucy<typename Nmpc::TargetType>::pack(P) - ps[0];
  const typename O::Model m = oracle.model(xs, ps, us, dz0);
  CHECK(oracle.steps_converged);

  // What makes the comparison meaningful.
  std::printf("%s: max gap %.2e (agents), %.2e (covariance, relative); |dz0| = %.2e\n", name, m.max_gap,
              m.max_covariance_gap, dz0.norm());
  CHECK(m.max_gap > 1e-4);
  CHECK(m.max_covariance_gap > 1e-4);
  CHECK(dz0.template head<nx>().norm() > 1e-3 && dz0.template tail<np>().norm() > 1e-3 * ps[0].norm());
  int pair_active = 0, obstacle_active = 0, below_guard = 0, above_guard = 0;
  double nearest_kink = INFINITY, nearest_guard = INFINITY;
  for (int k = 0; k <= N; ++k) {
    typename O::Z z;
    z << xs[k], ps[k];
    const double d = (O::template position<0>(z) - O::template position<1>(z)).norm();
    pair_active += d < setup.settings.avoidance.agent_distance;
    nearest_kink = std::min(nearest_kink, std::abs(d - setup.settings.avoidance.agent_distance));
    const SphereObstacle& o = setup.obstacles[0];
    const double e = (O::template position<0>(z) - o.center).norm(), safe = o.radius + setup.settings.avoidance.obstacle_margin;
    obstacle_active += e < safe;
    nearest_kink = std::min(nearest_kink, std::abs(e - safe));
    for (int i = 0; i < O::dim; ++i) {
      const double v = nmpc.planned_covariance(k)(i, i), guard = guarded.settings.variance_guard;
      below_guard += v < guard;
      above_guard += v >= guard;
      nearest_guard = std::min(nearest_guard, std::abs(v - guard) / guard);
    }
  }
  std::printf("%s: hinge active at %d (pair) and %d (obstacle) of %d nodes, nearest kink %.2e m; "
              "P_ii below / above the guard %.2e: %d / %d, nearest %.1e relative\n",
              name, pair_active, obstacle_active, N + 1, nearest_kink, guarded.settings.variance_guard, below_guard,
              above_guard, nearest_guard);
  CHECK(pair_active > 0 && obstacle_active > 0);
  // No central difference straddles a kink of the hinges (FD steps ≤ 2e-5 m) or
  // the guard's change of curvature (steps 1e-5 of P_ii).
  CHECK(nearest_kink > 1e-4);
  CHECK(below_guard > 0 && above_guard > 0);
  CHECK(nearest_guard > 1e-4);

  // The comparison. The FD Jacobians carry ~1e-10..1e-9 relative error (steps()),
  // and the model's products ~1e-8 at most; 1e-6 allows for the covariance's
  // rounding under strong information while staying 10x below every term's share.
  const double tolerance = 1e-6;
  const MatrixXd H = nmpc.qp_hessian();
  const VectorXd& g = nmpc.qp_gradient();
  CHECK(H.rows() == nv && H.cols() == nv && g.size() == nv);
  const double err_H = relative(H, m.H), err_g = relative(g, m.g);
  const char* terms[6] = {"reference", "perception", "agent pairs", "obstacles", "lost pull", "input"};
  std::printf("%s: |H - H_oracle|/|H_oracle| = %.2e, |g - g_oracle|/|g_oracle| = %.2e (tolerance %.0e)\n", name,
              err_H, err_g, tolerance);
  for (int t = 0; t < 6; ++t) {
    const double share_H = m.term_H[t].norm() / m.H.norm(), share_g = m.term_g[t].norm() / m.g.norm();
    std::printf("  %-11s share of H %.2e, of g %.2e\n", terms[t], share_H, share_g);
    CHECK(share_H > 10 * tolerance && share_g > 10 * tolerance);  // a term wrong by its size would show
  }
  CHECK(err_H < tolerance);
  CHECK(err_g < tolerance);

  // Rotor-force rows (the first N·nu rows of A) and their bounds.
  const MatrixXd& A = nmpc.qp_constraints();
  CHECK(A.rows() == nv && A.cols() == nv);  // no distance rows in this set-up
  const double err_rows = relative(A.topRows(nv), m.force_rows);
  VectorXd lo(nv), hi(nv), lb(nv), ub(nv);
  TeamT::for_each_agent([&](auto I) {
    using Agent = typename TeamT::template Agent<I>;
    const auto& params = team.template agent<I>().params;
    for (int k = 0; k < N; ++k) {
      const int row = k * nu + TeamT::template u_offset<I>;
      lo.segment(row, Agent::nu) = params.gamma_min - m.gamma_predicted.segment(row, Agent::nu);
      hi.segment(row, Agent::nu) = params.gamma_max - m.gamma_predicted.segment(row, Agent::nu);
      lb.segment(row, Agent::nu) = params.rate_min - us[k].template segment<Agent::nu>(TeamT::template u_offset<I>);
      ub.segment(row, Agent::nu) = params.rate_max - us[k].template segment<Agent::nu>(TeamT::template u_offset<I>);
    }
  });
  const double err_bounds = std::max((nmpc.qp_row_lower_bounds().head(nv) - lo).cwiseAbs().maxCoeff(),
                                     (nmpc.qp_row_upper_bounds().head(nv) - hi).cwiseAbs().maxCoeff());
  const double err_simple = std::max((nmpc.qp_lower_bounds() - lb).cwiseAbs().maxCoeff(),
                                     (nmpc.qp_upper_bounds() - ub).cwiseAbs().maxCoeff());
  std::printf("%s: force rows relative error %.2e, their bounds %.2e N, rate bounds %.2e N/s\n", name, err_rows,
              err_bounds, err_simple);
  CHECK(err_rows < 1e-8);    // γ+ = γ + h u: differences exact to rounding
  CHECK(err_bounds < 1e-8);  // [N]
  CHECK(err_simple < 1e-12);
}

/// Weights with every term of comparable size (table 6.1's acceleration and
/// input weights would leave those terms below the tolerance's reach).
ReferenceWeights weights(double scale) {
  ReferenceWeights w;
  w.position = scale * Vec3<double>(0.3, 0.2, 0.5);
  w.attitude = scale * Vec3<double>(0.75, 0.6, 0.9);
  w.velocity = scale * Vec3<double>(0.25, 0.3, 0.5);
  w.angular_velocity = scale * Vec3<double>(0.5, 0.4, 0.6);
  w.acceleration = scale * Vec3<double>(2e-2, 3e-2, 1e-2);
  w.angular_acceleration = scale * Vec3<double>(1e-2, 2e-2, 3e-2);
  w.input = scale * 1e-3;
  return w;
}

AgentReference reference(const Vec3<double>& position, const Vec3<double>& rotation) {
  AgentReference r;
  r.position = position;
  r.attitude = quat_exp<double>(rotation);
  r.velocity = Vec3<double>(0.1, -0.2, 0.05);
  r.angular_velocity = Vec3<double>(0.02, 0.0, -0.05);
  r.acceleration = Vec3<double>(0.1, 0.0, -0.1);
  r.angular_acceleration = Vec3<double>(0.0, 0.05, 0.1);
  return r;
}

template <class TeamT>
Setup<TeamT> common_setup() {
  Setup<TeamT> s;
  s.settings.horizon = 1.0;
  s.settings.control_period = 0.037;  // 0.74 h: the shifted plan is interpolated, with gaps
  s.settings.perception = PerceptionObjective::TraceP;
  s.settings.perception_weight = 100;
  s.settings.avoidance.weight = 20;
  s.settings.avoidance.agent_distance = 1.5;
  s.settings.avoidance.obstacle_margin = 0.5;
  s.settings.max_obstacles = 2;  // one slot left empty
  // The pull's gate cone (5.7°) narrower than the agents' rays (~13° and ~19°
  // off the vertical), its scale within the agents' offsets from the target.
  s.settings.lost_target_pull.weight = 2;
  s.settings.lost_target_pull.scale = 0.4;
  s.settings.lost_target_pull.half_angle = 0.1;
  s.weights = {weights(1.0), weights(0.7)};
  s.target = Vec3<double>(0.3, -0.2, 0.0);
  s.obstacles = {SphereObstacle{Vec3<double>(0.5, 0.8, 2.1), 0.3}};
  return s;
}

/// Two quadrotors 0.95 m apart (d_safe 1.5 m), one 0.6 m from the obstacle
/// (0.8 m required), observing a constant-position target.
void two_quadrotors() {
  using TeamT = instances::TwoQuadrotors;
  using Nmpc = TrackingNmpc<TeamT, ConstantPosition, 20>;
  TeamT team(presets::thesis_quadrotor(), presets::thesis_quadrotor());
  for (auto& c : team.cameras) c.variance_growth = 1.0;  // information depends on distance too
  // The second camera with the marker camera's image-angle terms (model/camera.hpp).
  team.cameras[1].offcentre_lateral = 2;
  team.cameras[1].offcentre_depth = 20;
  team.cameras[1].oblique_lateral = 2000;
  team.cameras[1].oblique_depth = 11;
  Setup<TeamT> s = common_setup<TeamT>();
  s.references = {reference(Vec3<double>(0.8, 0.4, 2.0), Vec3<double>(0, 0, 0.3)),
                  reference(Vec3<double>(-0.5, -0.6, 1.7), Vec3<double>(0.05, -0.02, -0.2))};
  Nmpc::State x = team.hover_state({Vec3<double>(0.5, 0.2, 2.0), Vec3<double>(-0.3, -0.4, 1.8)});
  x.segment<4>(3) = quat_exp<double>(Vec3<double>(0.05, -0.08, 0.3));
  x.segment<3>(7) = Vec3<double>(0.2, 0.1, -0.1);
  x.segment<3>(17 + 10) = Vec3<double>(0.1, -0.2, 0.05);
  Nmpc::State offset = Nmpc::State::Zero();
  offset.segment<3>(0) = Vec3<double>(0.02, -0.01, 0.015);
  offset.segment<4>(3) = Vec4<double>(0, 0.01, -0.005, 0.008);
  offset.segment<3>(17 + 7) = Vec3<double>(-0.05, 0.03, 0.02);
  offset.segment<3>(17 + 10) = Vec3<double>(0.02, 0.01, -0.03);
  offset.segment<4>(17 + 13) = Vec4<double>(0.05, -0.04, 0.03, -0.02);
  check_qp<Nmpc>("two quadrotors", team, ConstantPosition{}, s, x, Vec3<double>(2e-3, 3e-3, 1e-2).asDiagonal(),
                 offset);
}

/// A quadrotor and a tilted hexarotor, observing a constant-velocity target.
void quadrotor_and_hexarotor() {
  using TeamT = instances::QuadHex;
  using Nmpc = TrackingNmpc<TeamT, ConstantVelocity, 20>;
  TeamT team(presets::thesis_quadrotor(), presets::tilted_hexarotor());
  for (auto& c : team.cameras) c.variance_growth = 1.0;
  Setup<TeamT> s = common_setup<TeamT>();
  // The velocity variances (~10x the positions') would leave the other terms
  // below the tolerance's reach: less perception weight, more avoidance.
  s.settings.perception_weight = 1;
  s.settings.avoidance.weight = 500;
  s.obstacles[0].radius = 0.5;
  s.references = {reference(Vec3<double>(0.8, 0.4, 2.0), Vec3<double>(0, 0, 0.3)),
                  reference(Vec3<double>(-0.5, -0.6, 1.7), Vec3<double>(0.1, -0.05, -0.2))};
  Nmpc::State x = team.hover_state({Vec3<double>(0.5, 0.2, 2.0), Vec3<double>(-0.3, -0.4, 1.8)});
  x.segment<4>(3) = quat_exp<double>(Vec3<double>(0.05, -0.08, 0.3));
  x.segment<3>(7) = Vec3<double>(0.2, 0.1, -0.1);
  x.segment<3>(17 + 10) = Vec3<double>(0.1, -0.2, 0.05);
  Nmpc::State offset = Nmpc::State::Zero();
  offset.segment<3>(0) = Vec3<double>(0.02, -0.01, 0.015);
  offset.segment<4>(3) = Vec4<double>(0, 0.01, -0.005, 0.008);
  offset.segment<3>(17 + 7) = Vec3<double>(-0.05, 0.03, 0.02);
  offset.segment<3>(17 + 10) = Vec3<double>(0.02, 0.01, -0.03);
  offset.segment<6>(17 + 13) << 0.05, -0.04, 0.03, -0.02, 0.01, 0.04;
  Nmpc::CovarianceMatrix P = Nmpc::CovarianceMatrix::Identity() * 0.05;
  P.topLeftCorner<3, 3>() = Vec3<double>(2e-3, 3e-3, 1e-2).asDiagonal();
  P(0, 3) = P(3, 0) = 1e-3;
  check_qp<Nmpc>("quadrotor + hexarotor", team, ConstantVelocity{}, s, x, P, offset);
}

}  // namespace

int main() {
  two_quadrotors();
  quadrotor_and_hexarotor();
  return cotrack_test::report("nmpc_qp_oracle");
}
