#pragma once
// The embedded Kalman-Bucy filter's covariance ODE (thesis section 4.4,
// docs/decisions.md, decision 9), for any target motion model:
//
//   dP/dt = A_c P + P A_cᵀ + Q_c - P Λ P,   Λ = Hᵀ W H,   W = Σ_i v_i R_i⁻¹,
//
// where W (3x3, 1/m²·s) is the fused measurement information of the team:
// each agent's camera contributes its visibility-weighted inverse measurement
// covariance (model/camera.hpp builds v_i R_i⁻¹ from the agent pose and the
// target position). With nobody seeing the target W = 0 and P grows by the
// prior terms alone; nothing is inverted, so nothing divides by zero.
//
// P is carried as its dim(dim+1)/2 unique entries (6, 21, 45 for constant
// position, velocity, acceleration) so that it can join the NMPC state and be
// integrated by Rk4. Packing order: the upper triangle row by row,
//   p = [P00, P01, ..., P0,d-1, P11, P12, ..., P_{d-1,d-1}].
// Everything is generic in the scalar S, so RK4 sensitivities through the
// covariance (with respect to it and to the agents' poses inside W) are exact.
// Products mixing S with the model's double matrices are coefficient-based
// (lazyProduct): Eigen's blocked kernels need one scalar type.

#include <array>

#include "cotrack/math/types.hpp"
#include "cotrack/model/concepts.hpp"

namespace cotrack {

/// Covariance ODE of the Kalman-Bucy filter for target model T, on packed P.
template <TargetMotionModel T>
struct KalmanBucy {
  static constexpr int dim = T::dim;
  /// Number of unique entries of the symmetric dim x dim covariance.
  static constexpr int n = dim * (dim + 1) / 2;

  /// The target model providing A_c, Q_c and H; its parameters may change.
  T target;

  /// Position of P(i, j) = P(j, i) in the packed vector.
  static constexpr int index(int i, int j) {
    if (i > j) {
      const int t = i;
      i = j;
      j = t;
    }
    return i * dim - i * (i - 1) / 2 + (j - i);
  }

  /// Position of P(i, i) in the packed vector.
  static constexpr int diagonal_index(int i) { return index(i, i); }

  /// All diagonal positions, e.g. for √P_ii residuals.
  static constexpr std::array<int, dim> diagonal_indices() {
    std::array<int, dim> d{};
    for (int i = 0; i < dim; ++i) d[i] = diagonal_index(i);
    return d;
  }

  /// Unique entries of P (its upper triangle; P is assumed symmetric).
  template <class S>
  static Vec<S, n> pack(const Mat<S, dim, dim>& P) {
    Vec<S, n> p;
    int k = 0;
    for (int i = 0; i < dim; ++i)
      for (int j = i; j < dim; ++j) p(k++) = P(i, j);
    return p;
  }

  /// The symmetric matrix with unique entries p.
  template <class S>
  static Mat<S, dim, dim> unpack(const Vec<S, n>& p) {
    Mat<S, dim, dim> P;
    int k = 0;
    for (int i = 0; i < dim; ++i)
      for (int j = i; j < dim; ++j) {
        P(i, j) = p(k);
        P(j, i) = p(k);
        ++k;
      }
    return P;
  }

  /// tr P from the packed entries (the thesis's T-optimal objective).
  template <class S>
  static S trace(const Vec<S, n>& p) {
    S t = p(0);
    for (int i = 1; i < dim; ++i) t += p(diagonal_index(i));
    return t;
  }

  /// Trace of the 3x3 position block (the first three diagonal entries).
  template <class S>
  static S position_trace(const Vec<S, n>& p) {
    return p(diagonal_index(0)) + p(diagonal_index(1)) + p(diagonal_index(2));
  }

  /// Λ = Hᵀ W H, the information rate in the target's state space.
  template <class S>
  static Mat<S, dim, dim> information_matrix(const Mat3<S>& fused_information) {
    const Mat<double, 3, dim> H = T::H();
    const Mat<S, dim, 3> HtW = H.transpose().lazyProduct(fused_information);
    return HtW.lazyProduct(H);
  }

  /// dp/dt for the fused information W = Σ_i v_i R_i⁻¹ (symmetric, PSD):
  /// the packed A_c P + P A_cᵀ + Q_c - P Hᵀ W H P.
  template <class S>
  Vec<S, n> derivative(const Vec<S, n>& p, const Mat3<S>& fused_information) const {
    const Mat<S, dim, dim> P = unpack<S>(p);
    const Mat<S, dim, dim> AP = target.A_c().lazyProduct(P);
    const Mat<double, dim, dim> Qc = target.Q_c();
    const Mat<S, dim, 3> PHt = P.lazyProduct(T::H().transpose());
    const Mat<S, dim, 3> PHtW = PHt.lazyProduct(fused_information);
    Vec<S, n> dp;
    int k = 0;
    for (int i = 0; i < dim; ++i)
      for (int j = i; j < dim; ++j) dp(k++) = AP(i, j) + AP(j, i) + Qc(i, j) - PHtW.row(i).dot(PHt.row(j));
    return dp;
  }

  /// The prior part A_c P + P A_cᵀ + Q_c alone (W = 0: nobody sees the target).
  template <class S>
  Vec<S, n> prior_derivative(const Vec<S, n>& p) const {
    return derivative<S>(p, Mat3<S>::Zero());
  }

  /// One agent's contribution -P Hᵀ W_i H P for its information W_i = v_i R_i⁻¹;
  /// derivative(p, Σ W_i) = prior_derivative(p) + Σ_i information_derivative(p, W_i).
  template <class S>
  static Vec<S, n> information_derivative(const Vec<S, n>& p, const Mat3<S>& information) {
    const Mat<S, dim, dim> P = unpack<S>(p);
    const Mat<S, dim, 3> PHt = P.lazyProduct(T::H().transpose());
    const Mat<S, dim, 3> PHtW = PHt.lazyProduct(information);
    Vec<S, n> dp;
    int k = 0;
    for (int i = 0; i < dim; ++i)
      for (int j = i; j < dim; ++j) dp(k++) = -PHtW.row(i).dot(PHt.row(j));
    return dp;
  }
};

}  // namespace cotrack
