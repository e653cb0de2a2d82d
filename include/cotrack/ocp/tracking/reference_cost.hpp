#pragma once
// The reference-tracking cost of one agent at one node (thesis eq. 4.31-4.33):
// Gauss-Newton pieces of its weighted residual
//   r = √w ⊙ [p - p_r; log(q ⊗ q_r*); v - v_r; ω - ω_r; v̇ - a_r; ω̇ - α_r]
// with v̇, ω̇ and their Jacobians from the model's f and ∂f/∂x.

#include "cotrack/math/dual.hpp"
#include "cotrack/math/quaternion.hpp"
#include "cotrack/math/types.hpp"
#include "cotrack/model/concepts.hpp"
#include "cotrack/ocp/costs.hpp"
#include "cotrack/solve/detail/fixed_rows_product.hpp"

namespace cotrack::tracking {

/// Q = JᵀJ and q = Jᵀr of agent model A's reference residual at its state xa,
/// with lin = A's linearisation there (f, ∂f/∂x); returns ‖r‖². J is the weighted
/// identity on p, v and ω, 3 x 4 on q, and dense only in the six acceleration
/// rows, so Q is built by blocks (a third of a dense JᵀJ).
template <class A>
double reference_residual(const AgentReference& ref, const Vec<double, 18>& sw, const Vec<double, A::nx>& xa,
                          const Linearization<A::nx, A::nu>& lin, Mat<double, A::nx, A::nx>& Q,
                          Vec<double, A::nx>& q) {
  constexpr int ax = A::nx;
  Vec<double, 18> r;
  r.template segment<3>(0) = xa.template segment<3>(A::ip) - ref.position;
  // Attitude: rotation vector of q ⊗ q_r*, differentiated by forward AD in q.
  using D4 = Dual<double, 4>;
  Vec4<D4> qd;
  for (int i = 0; i < 4; ++i) qd(i) = D4::variable(xa(A::iq + i), i);
  const Vec3<D4> e = quat_log<D4>(quat_multiply<D4>(qd, quat_conjugate<double>(ref.attitude).template cast<D4>()));
  Mat<double, 3, 4> J_q;
  for (int i = 0; i < 3; ++i) {
    r(3 + i) = e(i).a;
    J_q.row(i) = sw(3 + i) * e(i).d.transpose();
  }
  r.template segment<3>(6) = xa.template segment<3>(A::iv) - ref.velocity;
  r.template segment<3>(9) = xa.template segment<3>(A::iw) - ref.angular_velocity;
  r.template segment<3>(12) = lin.f.template segment<3>(A::iv) - ref.acceleration;
  r.template segment<3>(15) = lin.f.template segment<3>(A::iw) - ref.angular_acceleration;
  r.array() *= sw.array();
  Mat<double, 6, ax> J_acc;
  J_acc.template topRows<3>() = sw.template segment<3>(12).asDiagonal() * lin.A.template middleRows<3>(A::iv);
  J_acc.template bottomRows<3>() = sw.template segment<3>(15).asDiagonal() * lin.A.template middleRows<3>(A::iw);

  // J_accᵀ J_acc by the register-blocked kernel (Eigen's fixed-size product of
  // these odd sizes runs in half-width registers).
  const Mat<double, ax, 6> J_acc_t = J_acc.transpose();
  cotrack::detail::fixed_rows_product<ax, 6>(J_acc_t.data(), ax, J_acc.data(), 6, ax, Q.data(), ax);
  q.noalias() = J_acc_t * r.template tail<6>();
  Q.template block<4, 4>(A::iq, A::iq).noalias() += J_q.transpose() * J_q;
  q.template segment<4>(A::iq).noalias() += J_q.transpose() * r.template segment<3>(3);
  const auto add_identity_block = [&](int index, int row) {
    Q.diagonal().template segment<3>(index) += sw.template segment<3>(row).array().square().matrix();
    q.template segment<3>(index) += sw.template segment<3>(row).cwiseProduct(r.template segment<3>(row));
  };
  add_identity_block(A::ip, 0);
  add_identity_block(A::iv, 6);
  add_identity_block(A::iw, 9);
  return r.squaredNorm();
}

}  // namespace cotrack::tracking
