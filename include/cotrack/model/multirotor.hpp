#pragma once
// Generically-tilted multirotor (GTM) dynamics, thesis section 4.1, eq. 4.1-4.5,
// with the body-frame angular velocity of docs/decisions.md, decision 2.
//
// State  x = [p, q, v, ω, γ] ∈ R^(13+n):
//   p  position of the body origin (centre of mass) in the world frame [m]
//   q  attitude, unit Hamilton quaternion (w, x, y, z), body to world
//   v  velocity in the world frame [m/s]
//   ω  angular velocity in the BODY frame [rad/s]
//   γ  rotor forces [N]
// Input  u = dγ/dt [N/s] (eq. 4.2).
//
//   ṗ = v
//   q̇ = ½ q ⊗ [0; ω]
//   v̇ = R(q) G_f γ / m - g e_z                 (world frame, z up)
//   ω̇ = J⁻¹ (G_t γ - ω × J ω)                   (Euler's equation, body frame)
//   γ̇ = u
//
// R(q) is quat_to_rotation(q) (equivalently quat_rotate), which equals the
// thesis's q ⊗ F ⊗ q* for unit q. The model does not renormalise q: keep it
// unit in the integrator or simulator.

#include <type_traits>

#include <Eigen/LU>

#include "cotrack/math/quaternion.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/model/concepts.hpp"
#include "cotrack/model/rotors.hpp"

namespace cotrack {

/// Physical parameters of one multirotor (two agents of one type may differ).
template <int NR>
struct MultirotorParams {
  double mass = 1;                                   ///< m [kg]
  Mat3<double> inertia{Mat3<double>::Identity()};    ///< J about the centre of mass, body frame [kg m²]
  Allocation<NR> allocation;                         ///< G_f, G_t (make_allocation)
  Vec<double, NR> gamma_min{Vec<double, NR>::Zero()};  ///< lower rotor force bounds γ_min [N] (eq. 4.60)
  Vec<double, NR> gamma_max{Vec<double, NR>::Zero()};  ///< upper rotor force bounds γ_max [N]
  Vec<double, NR> rate_min{Vec<double, NR>::Zero()};   ///< lower bounds on u = dγ/dt [N/s] (eq. 4.61)
  Vec<double, NR> rate_max{Vec<double, NR>::Zero()};   ///< upper bounds on u [N/s]
  double gravity = kGravity;                         ///< g [m/s²], acting along -z of the world
  /// Constant accelerations that the model adds to its own, standing for what it
  /// leaves out (wind, a mass, thrust or inertia error): offset-free MPC sets them
  /// from a DisturbanceObserver's estimate (TrackingNmpc::set_disturbance). Zero by default.
  Vec3<double> acceleration_offset{Vec3<double>::Zero()};          ///< added to v̇, world frame [m/s²]
  Vec3<double> angular_acceleration_offset{Vec3<double>::Zero()};  ///< added to ω̇, body frame [rad/s²]
};

/// What is wrong with a MultirotorParams, if anything.
enum class MultirotorStatus {
  ok,
  invalid_mass,
  invalid_inertia,
  invalid_gravity,
  non_finite_allocation,
  invalid_force_bounds,
  invalid_rate_bounds,
  non_finite_offset
};

/// Human-readable name of a MultirotorStatus.
inline const char* to_string(MultirotorStatus s) {
  switch (s) {
    case MultirotorStatus::ok: return "ok";
    case MultirotorStatus::invalid_mass: return "mass must be finite and > 0";
    case MultirotorStatus::invalid_inertia: return "inertia must be finite, symmetric and positive definite";
    case MultirotorStatus::invalid_gravity: return "gravity must be finite and >= 0";
    case MultirotorStatus::non_finite_allocation: return "allocation matrices contain non-finite entries";
    case MultirotorStatus::invalid_force_bounds: return "rotor force bounds must be finite with gamma_min <= gamma_max";
    case MultirotorStatus::invalid_rate_bounds: return "rotor rate bounds must be finite with rate_min <= 0 <= rate_max";
    case MultirotorStatus::non_finite_offset: return "acceleration offsets must be finite";
  }
  return "unknown";
}

/// Checks a parameter set once, at setup (cheap, but not meant for the control loop).
template <int NR>
MultirotorStatus validate(const MultirotorParams<NR>& p) {
  if (!std::isfinite(p.mass) || !(p.mass > 0)) return MultirotorStatus::invalid_mass;
  const Mat3<double>& J = p.inertia;
  if (!J.allFinite() || (J - J.transpose()).cwiseAbs().maxCoeff() > 1e-12 * J.cwiseAbs().maxCoeff())
    return MultirotorStatus::invalid_inertia;
  // Sylvester's criterion: all leading principal minors positive.
  const double m1 = J(0, 0), m2 = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0), m3 = J.determinant();
  if (!(m1 > 0) || !(m2 > 0) || !(m3 > 0)) return MultirotorStatus::invalid_inertia;
  if (!std::isfinite(p.gravity) || p.gravity < 0) return MultirotorStatus::invalid_gravity;
  if (!p.allocation.G_f.allFinite() || !p.allocation.G_t.allFinite())
    return MultirotorStatus::non_finite_allocation;
  if (!p.gamma_min.allFinite() || !p.gamma_max.allFinite() || (p.gamma_min.array() > p.gamma_max.array()).any())
    return MultirotorStatus::invalid_force_bounds;
  if (!p.rate_min.allFinite() || !p.rate_max.allFinite() || (p.rate_min.array() > 0).any() ||
      (p.rate_max.array() < 0).any())
    return MultirotorStatus::invalid_rate_bounds;
  if (!p.acceleration_offset.allFinite() || !p.angular_acceleration_offset.allFinite())
    return MultirotorStatus::non_finite_offset;
  return MultirotorStatus::ok;
}

/// The rotor forces that hold a level vehicle at rest, and how good they are.
template <int NR>
struct HoverSolution {
  Vec<double, NR> gamma;  ///< least-norm γ with G_f γ = m g e_z, G_t γ = 0 [N]; not clamped
  double residual;        ///< ‖W γ - [m g e_z; 0]‖ [N, N m]: > 0 if the geometry cannot hover level
  bool within_bounds;     ///< γ_min ≤ γ ≤ γ_max
};

/// GTM with NR rotors: a DynamicModel and AnalyticallyLinearizable model whose
/// dynamics are templated on the scalar (double or Dual) for exact derivatives.
template <int NR>
class Multirotor {
 public:
  static_assert(NR > 0, "a multirotor needs at least one rotor");
  static constexpr int n_rotors = NR, nx = 13 + NR, nu = NR;
  /// Offsets of p, q, v, ω (body), γ in the state vector.
  static constexpr int ip = 0, iq = 3, iv = 7, iw = 10, ig = 13;

  MultirotorParams<NR> params;  ///< public and per instance; check with status() after editing

  explicit Multirotor(const MultirotorParams<NR>& p) : params(p) {}

  /// validate(params): call once at setup, and again after editing params.
  MultirotorStatus status() const { return validate(params); }

  /// ẋ = f(x, u), eq. 4.1-4.5 with body-frame ω (file comment). Generic in S;
  /// smooth (no branches), so Dual evaluation gives exact Jacobians.
  template <class S>
  Vec<S, nx> dynamics(const Vec<S, nx>& x, const Vec<S, nu>& u) const {
    Vec<S, nx> dx;
    dx.template segment<3>(ip) = x.template segment<3>(iv);
    dx.template segment<4>(iq) =
        quat_derivative<S>(Vec4<S>(x.template segment<4>(iq)), Vec3<S>(x.template segment<3>(iw)));
    dx.template segment<6>(iv) = accelerations<S>(x);
    dx.template segment<NR>(ig) = u;
    return dx;
  }

  /// [v̇ (world) [m/s²]; ω̇ (body) [rad/s²]]: functions of the state only, since
  /// the rotor forces γ are part of it.
  template <class S>
  Vec<S, 6> accelerations(const Vec<S, nx>& x) const {
    const Vec4<S> q = x.template segment<4>(iq);
    const Vec3<S> w = x.template segment<3>(iw);
    const Vec<S, NR> gamma = x.template segment<NR>(ig);
    const Vec3<S> force = params.allocation.G_f * gamma;   // body [N]
    const Vec3<S> torque = params.allocation.G_t * gamma;  // body [N m]
    const Mat3<double>& J = params.inertia;
    const Mat3<double> J_inv = J.inverse();
    Vec<S, 6> a;
    a.template head<3>() =
        quat_rotate<S>(q, force) * S(1.0 / params.mass) + params.acceleration_offset.template cast<S>();
    a(2) -= S(params.gravity);
    const Vec3<S> Jw = J * w;
    a.template tail<3>() =
        J_inv * Vec3<S>(torque - cross<S>(w, Jw)) + params.angular_acceleration_offset.template cast<S>();
    return a;
  }

  /// f, A = ∂f/∂x and B = ∂f/∂u at (x, u) in closed form (agrees with AD of
  /// dynamics(); see tests/multirotor_test.cpp, and the benchmark for the speed-up).
  Linearization<nx, nu> linearize(const Vec<double, nx>& x, const Vec<double, nu>& u) const {
    const JacobianBlocks b = jacobian_blocks(x, u);
    Linearization<nx, nu> lin;
    lin.f = b.f;
    lin.A.setZero();
    lin.A.template block<3, 3>(ip, iv).setIdentity();
    lin.A.template block<4, 4>(iq, iq) = b.qq_t.transpose();
    lin.A.template block<4, 3>(iq, iw) = b.qw_t.transpose();
    lin.A.template block<3, 4>(iv, iq) = b.vq_t.transpose();
    lin.A.template block<3, NR>(iv, ig) = b.vg_t.transpose();
    lin.A.template block<3, 3>(iw, iw) = b.ww_t.transpose();
    lin.A.template block<3, NR>(iw, ig) = b.wg_t.transpose();
    lin.B.setZero();
    lin.B.template block<NR, NR>(ig, 0).setIdentity();
    return lin;
  }

  /// One RK4 stage's sensitivity, transposed (StructuredJacobian): with A, B the
  /// Jacobians at (x, u), sets D_t = ([A B] + c·A·D_prev)ᵀ from D_prev_t = D_prevᵀ
  /// (nullptr: D_prev = 0), and returns f(x, u). A is zero outside the blocks
  /// (p,v) = I, (q,q), (q,ω), (v,q), (v,γ), (ω,ω), (ω,γ), and B outside (γ,u) = I,
  /// so column i of D_t (row i of D) is a sum over the few non-zeros of A's row i,
  /// of whole columns of D_prev_t, formed in registers: 76 column multiply-adds
  /// for a quadrotor, against 17 · 21 · 17 multiply-adds dense (checked against
  /// the dense product in tests/multirotor_test.cpp).
  template <int P>
  Vec<double, nx> transposed_stage_sensitivity(const Vec<double, nx>& x, const Vec<double, nu>& u, double c,
                                               const std::type_identity_t<Mat<double, P, nx>>* D_prev_t,
                                               Mat<double, P, nx>& D_t) const {
    static_assert(P >= nx + nu, "transposed_stage_sensitivity: D_t needs nx + nu rows");
    const JacobianBlocks b = jacobian_blocks(x, u);
    // Plain loops over whole columns (one Eigen type per P) rather than block
    // expressions of seven shapes: the same arithmetic, far fewer instantiations.
    using Column = Eigen::Map<Vec<double, P>>;
    using ConstColumn = Eigen::Map<const Vec<double, P>>;
    if (D_prev_t == nullptr) {
      D_t.setZero();
    } else {
      const double* Dp = D_prev_t->data();
      // Column i = c·Σ_j A(i, j) D_prev_t.col(j) over the two non-zero blocks of A's
      // row i; `first` and `second` hold A(i, ·) on those blocks, contiguously.
      const auto combine = [&](int i, int first_col, const double* first, int n1, int second_col,
                               const double* second, int n2) {
        Vec<double, P> sum = first[0] * ConstColumn(Dp + first_col * P);
        for (int k = 1; k < n1; ++k) sum += first[k] * ConstColumn(Dp + (first_col + k) * P);
        for (int k = 0; k < n2; ++k) sum += second[k] * ConstColumn(Dp + (second_col + k) * P);
        Column(D_t.data() + i * P) = c * sum;
      };
      for (int r = 0; r < 3; ++r) Column(D_t.data() + (ip + r) * P) = c * ConstColumn(Dp + (iv + r) * P);
      for (int r = 0; r < 4; ++r) combine(iq + r, iq, b.qq_t.col(r).data(), 4, iw, b.qw_t.col(r).data(), 3);
      for (int r = 0; r < 3; ++r) combine(iv + r, iq, b.vq_t.col(r).data(), 4, ig, b.vg_t.col(r).data(), NR);
      for (int r = 0; r < 3; ++r) combine(iw + r, iw, b.ww_t.col(r).data(), 3, ig, b.wg_t.col(r).data(), NR);
      for (int r = 0; r < NR; ++r) Column(D_t.data() + (ig + r) * P).setZero();
    }
    // + [A B]ᵀ, by its non-zero blocks (already transposed, column-major).
    const auto add_block = [&](int row, int col, const double* block, int rows, int cols) {
      for (int j = 0; j < cols; ++j)
        for (int i = 0; i < rows; ++i) D_t(row + i, col + j) += block[j * rows + i];
    };
    for (int r = 0; r < 3; ++r) D_t(iv + r, ip + r) += 1.0;
    add_block(iq, iq, b.qq_t.data(), 4, 4);
    add_block(iw, iq, b.qw_t.data(), 3, 4);
    add_block(iq, iv, b.vq_t.data(), 4, 3);
    add_block(ig, iv, b.vg_t.data(), NR, 3);
    add_block(iw, iw, b.ww_t.data(), 3, 3);
    add_block(ig, iw, b.wg_t.data(), NR, 3);
    for (int r = 0; r < NR; ++r) D_t(nx + r, ig + r) += 1.0;
    return b.f;
  }

  /// Least-norm rotor forces for a level hover at rest (G_f γ = m g e_z, G_t γ = 0),
  /// with its residual and whether it respects [γ_min, γ_max]. Setup-time (SVD).
  HoverSolution<NR> hover_solution() const {
    Vec<double, 6> wrench = Vec<double, 6>::Zero();
    wrench(2) = params.mass * params.gravity;
    HoverSolution<NR> h;
    h.gamma = least_norm_forces(params.allocation, wrench);
    h.residual = (params.allocation.wrench_matrix() * h.gamma - wrench).norm();
    h.within_bounds = (h.gamma.array() >= params.gamma_min.array()).all() &&
                      (h.gamma.array() <= params.gamma_max.array()).all();
    return h;
  }

  /// hover_solution().gamma: the least-norm level-hover forces, NOT clamped to the
  /// bounds (a clamped γ would not hover); check hover_solution().within_bounds.
  Vec<double, NR> hover_forces() const { return hover_solution().gamma; }

  /// Level (q = identity), at rest, at `position` [m], rotors at hover_forces().
  Vec<double, nx> hover_state(const Vec3<double>& position) const {
    Vec<double, nx> x = Vec<double, nx>::Zero();
    x.template segment<3>(ip) = position;
    x.template segment<4>(iq) = quat_identity<double>();
    x.template segment<NR>(ig) = hover_forces();
    return x;
  }

 private:
  /// f and the non-zero blocks of A = ∂f/∂x, each stored transposed (so that a
  /// row of A is a contiguous column), in closed form.
  struct JacobianBlocks {
    Vec<double, nx> f;
    Mat<double, 4, 4> qq_t;   ///< (∂q̇/∂q)ᵀ
    Mat<double, 3, 4> qw_t;   ///< (∂q̇/∂ω)ᵀ
    Mat<double, 4, 3> vq_t;   ///< (∂v̇/∂q)ᵀ
    Mat<double, NR, 3> vg_t;  ///< (∂v̇/∂γ)ᵀ
    Mat<double, 3, 3> ww_t;   ///< (∂ω̇/∂ω)ᵀ
    Mat<double, NR, 3> wg_t;  ///< (∂ω̇/∂γ)ᵀ
  };

  JacobianBlocks jacobian_blocks(const Vec<double, nx>& x, const Vec<double, nu>& u) const {
    JacobianBlocks b;
    const double qw = x(iq), qx = x(iq + 1), qy = x(iq + 2), qz = x(iq + 3);
    const Vec3<double> qu(qx, qy, qz);
    const Vec3<double> w = x.template segment<3>(iw);
    const Vec<double, NR> gamma = x.template segment<NR>(ig);
    const Mat3<double>& J = params.inertia;
    const Mat3<double> J_inv = J.inverse();
    const double inv_m = 1.0 / params.mass;

    const Vec3<double> F = params.allocation.G_f * gamma;
    const Vec3<double> Jw = J * w;
    const Mat3<double> R = quat_to_rotation<double>(Vec4<double>(qw, qx, qy, qz));

    b.f.template segment<3>(ip) = x.template segment<3>(iv);
    b.f.template segment<4>(iq) = quat_derivative<double>(Vec4<double>(qw, qx, qy, qz), w);
    b.f.template segment<3>(iv) = (R * F) * inv_m + params.acceleration_offset;
    b.f(iv + 2) -= params.gravity;
    b.f.template segment<3>(iw) =
        J_inv * (params.allocation.G_t * gamma - cross<double>(w, Jw)) + params.angular_acceleration_offset;
    b.f.template segment<NR>(ig) = u;

    // q̇ = ½ q ⊗ [0; ω] = ½ R([0; ω]) q = ½ L(q) [0; ω].
    const double p = 0.5 * w(0), r = 0.5 * w(1), s = 0.5 * w(2);
    b.qq_t << 0, p, r, s,
              -p, 0, -s, r,
              -r, s, 0, -p,
              -s, -r, p, 0;
    b.qw_t << -qx, qw, qz, -qy,
              -qy, -qz, qw, qx,
              -qz, qy, -qx, qw;
    b.qw_t *= 0.5;

    // R(q) F = F + 2 qw (u × F) + 2 u × (u × F), u the vector part:
    //   ∂/∂qw = 2 u × F,  ∂/∂u = -2 qw [F]× + 2 ((u·F) I + u Fᵀ - 2 F uᵀ).
    const Vec3<double> uxF = cross<double>(qu, F);
    const Mat3<double> dRF_du = (2 * qu.dot(F)) * Mat3<double>::Identity() + 2 * qu * F.transpose() -
                                4 * F * qu.transpose() - (2 * qw) * skew<double>(F);
    b.vq_t.row(0) = (2 * inv_m) * uxF.transpose();
    b.vq_t.template bottomRows<3>() = inv_m * dRF_du.transpose();
    b.vg_t = ((inv_m * R) * params.allocation.G_f).transpose();

    // ω̇ = J⁻¹ (τ - ω × J ω):  ∂/∂ω = J⁻¹ ([J ω]× - [ω]× J).
    b.ww_t = (J_inv * (skew<double>(Jw) - skew<double>(w) * J)).transpose();
    b.wg_t = (J_inv * params.allocation.G_t).transpose();
    return b;
  }
};

}  // namespace cotrack
