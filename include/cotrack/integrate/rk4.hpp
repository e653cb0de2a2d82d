#pragma once
// Fixed-step classical Runge-Kutta (RK4) for any DynamicModel, with the exact
// derivatives of the discrete map for multiple-shooting linearisation.
//
// One step of size h from x with the input u held:
//   k1 = f(x, u),            k2 = f(x + h/2 k1, u),
//   k3 = f(x + h/2 k2, u),   k4 = f(x + h k3, u),
//   x⁺ = x + h/6 (k1 + 2 k2 + 2 k3 + k4).
// The sensitivities are the derivatives of this map (internal differentiation),
// not of the continuous flow: with D_i = ∂k_i/∂(x, u) and [A_i B_i] the model's
// Jacobians at stage i,
//   D1 = [A1 B1],  D_i = [A_i B_i] + c_i h A_i D_{i-1}  (c = ½, ½, 1),
//   ∂x⁺/∂(x, u) = [I 0] + h/6 (D1 + 2 D2 + 2 D3 + D4).
// An NMPC built on them sees the gradient of exactly the prediction it uses.
// Substeps chain by the product rule. Models that are StructuredJacobian form
// each stage's D_i themselves from their sparse A, on Dᵀ (model/concepts.hpp).
//
// Quaternions (a decision): RK4 is generic and does not renormalise, so the
// map stays smooth and its sensitivities exact. For q̇ = ½ q ⊗ [0; ω] with ω
// constant the norm shrinks by (h|ω|/2)⁶/144 per step (2.5e-8 over a 1 s
// horizon at 50 ms steps for |ω| = 3 rad/s); with ω changing, RK4's O(h⁵)
// local error also has a component along q: about 1e-6 for a tumbling rigid
// body and 5e-6 for the thesis quadrotor rocking at up to 2 rad/s (ω̇ up to
// ~10 rad/s²), over 1 s at 50 ms (tests/rk4_test.cpp, tests/rk4_cvode_test.cpp).
// Simulators that integrate for a long time renormalise the quaternion after
// each step (the model's offsets say where it is).
//
// Neither step allocates on the heap; sensitivities are computed only when
// asked for (the overload with output arguments).

#include <stdexcept>
#include <utility>

#include "cotrack/math/dual.hpp"
#include "cotrack/model/concepts.hpp"
#include "cotrack/solve/detail/fixed_rows_product.hpp"

namespace cotrack {

/// f(x, u) and its Jacobians A = ∂f/∂x, B = ∂f/∂u: model.linearize(x, u) if the
/// model is AnalyticallyLinearizable, else one forward-mode evaluation of
/// model.dynamics on Dual<double, nx + nu>.
template <DynamicModel M>
Linearization<M::nx, M::nu> linearize_model(const M& model, const Vec<double, M::nx>& x, const Vec<double, M::nu>& u) {
  if constexpr (AnalyticallyLinearizable<M>) {
    return model.linearize(x, u);
  } else {
    constexpr int nx = M::nx, nu = M::nu;
    using D = Dual<double, nx + nu>;
    Vec<D, nx> xd;
    Vec<D, nu> ud;
    for (int i = 0; i < nx; ++i) xd(i) = D::variable(x(i), i);
    for (int i = 0; i < nu; ++i) ud(i) = D::variable(u(i), nx + i);
    const Vec<D, nx> fd = model.template dynamics<D>(xd, ud);
    Linearization<nx, nu> lin;
    for (int r = 0; r < nx; ++r) {
      lin.f(r) = fd(r).a;
      lin.A.row(r) = fd(r).d.template head<nx>().transpose();
      lin.B.row(r) = fd(r).d.template tail<nu>().transpose();
    }
    return lin;
  }
}

/// Fixed-step RK4 integrator holding the model by value; `substeps` RK4 steps
/// of dt/substeps make one call to step().
template <DynamicModel M>
class Rk4 {
 public:
  static constexpr int nx = M::nx;
  static constexpr int nu = M::nu;
  using State = Vec<double, nx>;
  using Input = Vec<double, nu>;
  using StateJacobian = Mat<double, nx, nx>;
  using InputJacobian = Mat<double, nx, nu>;

  /// Throws std::invalid_argument if substeps < 1 (setup-time validation).
  explicit Rk4(M model_in, int substeps = 1) : model(std::move(model_in)), substeps_(substeps) {
    if (substeps < 1) throw std::invalid_argument("cotrack::Rk4: substeps must be >= 1");
  }

  /// The integrated model; its parameters may be changed between steps.
  M model;

  /// Number of RK4 steps per call.
  int substeps() const { return substeps_; }

  /// x(t + dt) ≈ RK4 map of x with u held over dt. No validation (hot path):
  /// non-finite inputs give non-finite outputs.
  State step(const State& x, const Input& u, double dt) const { return step_generic<double>(x, u, dt); }

  /// As above, also writing the exact Jacobians of the discrete map,
  /// dx_dx = ∂x⁺/∂x and dx_du = ∂x⁺/∂u. Uses model.linearize when the model is
  /// AnalyticallyLinearizable, forward-mode Dual AD of model.dynamics otherwise.
  State step(const State& x, const Input& u, double dt, StateJacobian& dx_dx, InputJacobian& dx_du) const {
    const double h = dt / substeps_;
    // The first substep writes straight into the outputs (with one substep, the
    // only one); later ones are chained onto them.
    State xk = substep_with_sensitivity(x, u, h, dx_dx, dx_du);
    for (int s = 1; s < substeps_; ++s) {
      StateJacobian local_x;
      InputJacobian local_u;
      xk = substep_with_sensitivity(xk, u, h, local_x, local_u);
      // ∂x_{s+1}/∂(x0, u) = ∂x_{s+1}/∂x_s · ∂x_s/∂(x0, u) + [0 ∂x_{s+1}/∂u], by the
      // register-blocked kernel: Eigen's general product costs seconds of
      // compilation per model for this rarely taken path.
      StateJacobian chained_x;
      detail::fixed_rows_product<nx, nx>(local_x.data(), nx, dx_dx.data(), nx, nx, chained_x.data(), nx);
      detail::fixed_rows_product_add<nx, nx>(local_x.data(), nx, dx_du.data(), nx, nu, local_u.data(), nx);
      dx_dx = chained_x;
      dx_du = local_u;
    }
    return xk;
  }

  /// The RK4 map on any scalar S (e.g. a Dual, to differentiate through the
  /// integrator with respect to something else, such as model parameters).
  template <class S>
  Vec<S, nx> step_generic(const Vec<S, nx>& x, const Vec<S, nu>& u, double dt) const {
    const double h = dt / substeps_;
    Vec<S, nx> xk = x;
    for (int s = 0; s < substeps_; ++s) {
      const Vec<S, nx> k1 = model.template dynamics<S>(xk, u);
      const Vec<S, nx> k2 = model.template dynamics<S>((xk + (0.5 * h) * k1).eval(), u);
      const Vec<S, nx> k3 = model.template dynamics<S>((xk + (0.5 * h) * k2).eval(), u);
      const Vec<S, nx> k4 = model.template dynamics<S>((xk + h * k3).eval(), u);
      xk += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    return xk;
  }

  /// Value and Jacobians of ẋ = f(x, u) at one point: linearize_model(model, x, u).
  Linearization<nx, nu> linearize(const State& x, const Input& u) const { return linearize_model(model, x, u); }

 private:
  // ∂(·)/∂[x; u], nx x (nx + nu).
  using Sensitivity = Mat<double, nx, nx + nu>;

  // A fixed-size matrix's storage as one run-time-length array. Eigen vectorises
  // a fixed size only when a packet divides it (17 x 21 = 357 does not), a
  // run-time length in full packets with a scalar tail.
  template <class Matrix>
  static Eigen::Map<Eigen::ArrayXd> flat(Matrix& m) {
    return {m.data(), m.size()};
  }
  template <class Matrix>
  static Eigen::Map<const Eigen::ArrayXd> flat(const Matrix& m) {
    return {m.data(), m.size()};
  }

  // One RK4 step of size h; J_x and J_u receive ∂x⁺/∂x and ∂x⁺/∂u.
  State substep_with_sensitivity(const State& x, const Input& u, double h, StateJacobian& J_x,
                                 InputJacobian& J_u) const {
    if constexpr (StructuredJacobian<M>) return structured_substep(x, u, h, J_x, J_u);
    else return dense_substep(x, u, h, J_x, J_u);
  }

  // The four stages of one step of size h: stage(i, x_i, c_i h, w_i) returns
  // k_i = f(x_i) and, in the substeps below, forms D_i = [A_i B_i] + c_i h A_i D_{i-1}
  // and adds w_i h/6 D_i to the sensitivity. The D_i alternate between two
  // buffers and go straight into the sum, so no stage is copied.
  template <class StageFn>
  State rk4_stages(const State& x, double h, StageFn&& stage) const {
    State k_sum = stage(0, x, 0.0, 1.0);
    const State k2 = stage(1, x + (0.5 * h) * k_sum, 0.5 * h, 2.0);
    k_sum += 2.0 * k2;
    const State k3 = stage(2, x + (0.5 * h) * k2, 0.5 * h, 2.0);
    k_sum += 2.0 * k3;
    k_sum += stage(3, x + h * k3, h, 1.0);
    return x + (h / 6.0) * k_sum;
  }

  // The model's sparse stages on Dᵀ (StructuredJacobian): a row of D is a column
  // of Dᵀ padded to whole registers, so each non-zero of A costs a few full-width
  // multiply-adds. One transposition at the end gives J_x and J_u.
  State structured_substep(const State& x, const Input& u, double h, StateJacobian& J_x, InputJacobian& J_u) const
    requires StructuredJacobian<M>
  {
    using StageT = Mat<double, kStageRows<nx, nu>, nx>;
    StageT D_t[2], J_t;
    const State x_next = rk4_stages(x, h, [&](int i, const State& xs, double ch, double weight) {
      StageT& Di = D_t[i % 2];
      const State f = model.transposed_stage_sensitivity(xs, u, ch, i > 0 ? &D_t[(i + 1) % 2] : nullptr, Di);
      if (i > 0) J_t += (weight * h / 6.0) * Di;
      else J_t = (h / 6.0) * Di;
      return f;
    });
    J_x = J_t.template topRows<nx>().transpose();
    J_u = J_t.template middleRows<nu>(nx).transpose();
    J_x.diagonal().array() += 1.0;
    return x_next;
  }

  // Dense stages on D itself, for models without StructuredJacobian.
  State dense_substep(const State& x, const Input& u, double h, StateJacobian& J_x, InputJacobian& J_u) const {
    Sensitivity D[2];
    const State x_next = rk4_stages(x, h, [&](int i, const State& xs, double ch, double weight) {
      const Linearization<nx, nu> lin = linearize(xs, u);
      Sensitivity& Di = D[i % 2];
      flat(Di).head(nx * nx) = flat(lin.A);
      flat(Di).tail(nx * nu) = flat(lin.B);
      if (i > 0) {
        Di.noalias() += (ch * lin.A) * D[(i + 1) % 2];
        flat(J_x) += (weight * h / 6.0) * flat(Di).head(nx * nx);
        flat(J_u) += (weight * h / 6.0) * flat(Di).tail(nx * nu);
      } else {
        flat(J_x) = (h / 6.0) * flat(Di).head(nx * nx);
        flat(J_u) = (h / 6.0) * flat(Di).tail(nx * nu);
      }
      return lin.f;
    });
    J_x.diagonal().array() += 1.0;
    return x_next;
  }

  int substeps_;
};

}  // namespace cotrack
