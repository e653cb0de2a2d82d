// Specification of the rotor-force rows' bounds and of moving a step onto them
// (ocp/tracking/force_rows.hpp), on one quadrotor's layout (N = 20). The rows
// are Δγ_k = h Σ_{j<k} Δu_j per rotor; the oracle is the QP solver on exactly
// those rows with a KKT check, and the rows' own arithmetic.
// - From a plan inside the force bounds the rows' bounds are the force bounds,
//   nothing relaxed.
// - From a predicted force path that every row can reach alone but not all
//   together (above γ_max at node 1, far below γ_min at node 2), the bands are
//   relaxed until some Δu within the rate bounds meets them all.
// - move_onto_force_rows leaves a step that meets the rows as it is, and moves
//   one that misses them (every rate at its upper bound, as a capped QP's
//   iterate may be) onto them, within the rate bounds.
#include <cotrack/model/presets.hpp>
#include <cotrack/model/target.hpp>
#include <cotrack/ocp/tracking/force_rows.hpp>
#include <cotrack/solve/active_set_qp.hpp>

#include <memory>

#include "check.hpp"

using namespace cotrack;
using namespace cotrack::tracking;

namespace {

using Quad = Multirotor<4>;
using Solo = Team<Quad>;
using L = Layout<Solo, ConstantPosition, 20>;
constexpr int N = L::horizon, nu = L::nu, n = L::num_variables;

/// A hovering plan with zero rates; `gamma(k)` overrides node k's forces.
struct Plan {
  Solo team{presets::thesis_quadrotor()};
  RotorLimits<Solo> limits{team};
  std::unique_ptr<Workspace<L>> w = std::make_unique<Workspace<L>>();
  double h = 0.05;
  Eigen::VectorXd lb = Eigen::VectorXd::Zero(n), ub = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd lbA = Eigen::VectorXd::Zero(n), ubA = Eigen::VectorXd::Zero(n);

  Plan() {
    for (auto& u : w->u) u.setZero();
    for (int k = 0; k <= N; ++k) {
      w->x[static_cast<std::size_t>(k)] = team.hover_state({Vec3<double>(0, 0, 2)});
      std::get<0>(w->agents).z[static_cast<std::size_t>(k)].setZero();
    }
  }
  void set_forces(int k, const Vec<double, 4>& gamma) { w->x[static_cast<std::size_t>(k)].segment<4>(Quad::ig) = gamma; }
  bool bound() { return force_bounds<L>(*w, limits, h, lb, ub, lbA, ubA); }
  /// The rows: A(row of (k, r), column of (j, r)) = h for j < k.
  Eigen::MatrixXd rows() const {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    for (int k = 1; k <= N; ++k)
      for (int j = 0; j < k; ++j)
        for (int r = 0; r < nu; ++r) A((k - 1) * nu + r, j * nu + r) = h;
    return A;
  }
  /// Largest miss of the rows and of the rate bounds by du.
  double miss(const Eigen::VectorXd& du) const {
    const Eigen::VectorXd Adu = rows() * du;
    return std::max({(lbA - Adu).maxCoeff(), (Adu - ubA).maxCoeff(), (lb - du).maxCoeff(), (du - ub).maxCoeff()});
  }
};

void bounds_inside_the_force_bounds_are_not_relaxed() {
  Plan p;
  CHECK(!p.bound());
  const Vec<double, 4> hover = p.team.agent<0>().hover_forces();
  for (int k = 1; k <= N; ++k)
    for (int r = 0; r < nu; ++r) {
      CHECK_NEAR(p.lbA((k - 1) * nu + r), p.limits.gamma_min(r) - hover(r), 1e-12);
      CHECK_NEAR(p.ubA((k - 1) * nu + r), p.limits.gamma_max(r) - hover(r), 1e-12);
    }
}

void bands_out_of_joint_reach_are_relaxed_until_feasible() {
  Plan p;
  const double c = p.h * p.limits.rate_max(0);  // most one interval changes a force [N]
  // Node 1 above γ_max by 0.1c: Δγ_1 ≤ -0.1c. Node 2 below γ_min by 0.95c:
  // Δγ_2 ≥ 0.95c. Each alone is within reach (c, 2c); together Δγ_2 - Δγ_1 ≥
  // 1.05c exceeds the c one interval allows.
  p.set_forces(1, p.limits.gamma_max.array() + 0.1 * c);
  p.set_forces(2, p.limits.gamma_min.array() - 0.95 * c);
  CHECK(p.bound());
  CHECK((p.lbA.array() <= p.ubA.array()).all());
  QpSettings settings;
  ActiveSetQp<> qp(n, n, settings);
  const QpInfo info = qp.solve(Eigen::MatrixXd::Identity(n, n), Eigen::VectorXd::Zero(n), p.rows(), p.lb, p.ub, p.lbA,
                               p.ubA);
  CHECK(info.status == QpStatus::Solved);
  CHECK(p.miss(qp.solution()) <= 1e-9);
}

void a_step_meeting_the_rows_is_kept() {
  Plan p;
  p.bound();
  Eigen::VectorXd du(n);
  for (int j = 0; j < N; ++j)
    for (int r = 0; r < nu; ++r) du(j * nu + r) = (j % 2 == 0 ? 0.5 : -0.5) * p.ub(j * nu + r) * (r + 1) / nu;
  CHECK(p.miss(du) <= 0);
  const Eigen::VectorXd before = du;
  move_onto_force_rows<L>(p.lb, p.ub, p.lbA, p.ubA, p.h, du);
  CHECK((du - before).cwiseAbs().maxCoeff() == 0.0);
}

void a_step_missing_the_rows_is_moved_onto_them() {
  Plan p;
  p.bound();
  Eigen::VectorXd du = p.ub;  // every rate at its upper bound: forces far above γ_max
  CHECK(p.miss(du) > 1);
  move_onto_force_rows<L>(p.lb, p.ub, p.lbA, p.ubA, p.h, du);
  CHECK(p.miss(du) <= 1e-12);
  // Early on, where the rows still allow it, the rates stay where they were.
  CHECK_NEAR(du(0), p.ub(0), 1e-12);
}

void relaxed_bands_are_met_by_the_moved_step() {
  Plan p;
  const double c = p.h * p.limits.rate_max(0);
  p.set_forces(1, p.limits.gamma_max.array() + 0.1 * c);
  p.set_forces(2, p.limits.gamma_min.array() - 0.95 * c);
  p.bound();
  Eigen::VectorXd du = Eigen::VectorXd::Zero(n);
  move_onto_force_rows<L>(p.lb, p.ub, p.lbA, p.ubA, p.h, du);
  CHECK(p.miss(du) <= 1e-12);
}

}  // namespace

int main() {
  bounds_inside_the_force_bounds_are_not_relaxed();
  bands_out_of_joint_reach_are_relaxed_until_feasible();
  a_step_meeting_the_rows_is_kept();
  a_step_missing_the_rows_is_moved_onto_them();
  relaxed_bands_are_met_by_the_moved_step();
  return cotrack_test::report("force_rows");
}
