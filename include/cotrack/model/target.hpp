#pragma once
// Linear target motion models of thesis section 4.2 (tables 4.1-4.3): the
// target's position p (world frame, m) and, depending on the model, its
// velocity and acceleration, driven by white noise:
//
//   continuous:  ẋ = A_c x + w(t),          E[w(t) w(s)ᵀ] = Q_c δ(t - s)
//   discrete:    x_{k+1} = A(dt) x_k + w_k,  w_k ~ N(0, Q(dt))
//   measurement: z = H x + v,                H = [I₃ 0 ...] (table 4.3)
//
// Discretisation (our choice; the thesis gives none): A(dt) = exp(A_c dt)
// and Q(dt) = ∫₀^dt exp(A_c τ) Q_c exp(A_c τ)ᵀ dτ, the exact (Van Loan)
// discretisation of (A_c, Q_c). Its first-order term Q_c dt is table 4.2
// literally, with table 4.2's order-of-magnitude scaling per derivative:
// Q_c = noise_scale · blockdiag(I, 10 I, 100 I). The exact form is chosen so
// that the intermittent Kalman filter's prediction and the covariance ODE of
// the embedded Kalman-Bucy filter (estimate/kalman_bucy.hpp) agree exactly
// when nobody sees the target: the ODE dP/dt = A_c P + P A_cᵀ + Q_c started at
// P(0) has the solution A(t) P(0) A(t)ᵀ + Q(t). Table 4.2 literally would make
// them differ by O(dt²) per step.
//
// State layouts (3 numbers per derivative, world frame, SI units):
//   ConstantPosition      [p]          dim 3
//   ConstantVelocity      [p, v]       dim 6
//   ConstantAcceleration  [p, v, a]    dim 9

#include "cotrack/math/types.hpp"

namespace cotrack {

/// Kinematic target model with `Order` + 1 blocks of 3 (position and its first
/// `Order` derivatives; the last one is driven by white noise, and table 4.2's
/// scaling adds noise on every block, ×10 per derivative). The closed forms
/// below hold because A_c is nilpotent: exp(A_c t) is a finite polynomial.
/// Aggregate: `ConstantVelocity{.noise_scale = 0.5}`.
template <int Order>
struct KinematicTarget {
  static_assert(Order >= 0, "KinematicTarget: Order is the number of derivatives, >= 0");
  static constexpr int blocks = Order + 1;
  static constexpr int dim = 3 * blocks;

  /// Multiplies Q_c (table 4.2); spectral density of the position noise in
  /// m²/s, ×10 per derivative. Must be ≥ 0.
  double noise_scale = 1.0;

  /// Continuous-time spectral density of block i: noise_scale · 10^i.
  double block_density(int i) const {
    double q = noise_scale;
    for (int k = 0; k < i; ++k) q *= 10.0;
    return q;
  }

  /// Continuous-time transition: each block's derivative is the next block.
  Mat<double, dim, dim> A_c() const {
    Mat<double, dim, dim> A = Mat<double, dim, dim>::Zero();
    for (int i = 0; i + 1 < blocks; ++i) A.template block<3, 3>(3 * i, 3 * (i + 1)).setIdentity();
    return A;
  }

  /// Continuous-time noise density noise_scale · blockdiag(I, 10 I, 100 I).
  Mat<double, dim, dim> Q_c() const {
    Mat<double, dim, dim> Q = Mat<double, dim, dim>::Zero();
    for (int i = 0; i < blocks; ++i) Q.template block<3, 3>(3 * i, 3 * i).setIdentity() *= block_density(i);
    return Q;
  }

  /// exp(A_c dt): block (i, j) is dt^(j-i)/(j-i)! I for j ≥ i. For constant
  /// acceleration the position row reads [I, dt I, dt²/2 I]; table 4.1 prints
  /// dt² there, which is not the kinematics of constant acceleration.
  Mat<double, dim, dim> A(double dt) const {
    Mat<double, dim, dim> F = Mat<double, dim, dim>::Zero();
    for (int i = 0; i < blocks; ++i) {
      double c = 1.0;  // dt^(j-i) / (j-i)!
      for (int j = i; j < blocks; ++j) {
        F.template block<3, 3>(3 * i, 3 * j).setIdentity() *= c;
        c *= dt / double(j - i + 1);
      }
    }
    return F;
  }

  /// Exact discrete noise ∫₀^dt exp(A_c τ) Q_c exp(A_c τ)ᵀ dτ. With
  /// exp(A_c τ)_(i,k) = τ^(k-i)/(k-i)! and Q_c diagonal in blocks (density q_k),
  /// block (i, j) is Σ_k q_k dt^(2k-i-j+1) / ((k-i)! (k-j)! (2k-i-j+1)).
  Mat<double, dim, dim> Q(double dt) const {
    Mat<double, dim, dim> Qd = Mat<double, dim, dim>::Zero();
    for (int i = 0; i < blocks; ++i) {
      for (int j = 0; j < blocks; ++j) {
        double s = 0.0;
        for (int k = (i > j ? i : j); k < blocks; ++k) {
          const int power = 2 * k - i - j + 1;
          double term = block_density(k) / (factorial(k - i) * factorial(k - j) * power);
          for (int e = 0; e < power; ++e) term *= dt;
          s += term;
        }
        Qd.template block<3, 3>(3 * i, 3 * j).setIdentity() *= s;
      }
    }
    return Qd;
  }

  /// Position is observed: H = [I₃ 0 ...] (table 4.3).
  static Mat<double, 3, dim> H() {
    Mat<double, 3, dim> h = Mat<double, 3, dim>::Zero();
    h.template leftCols<3>().setIdentity();
    return h;
  }

 private:
  static constexpr double factorial(int n) { return n <= 1 ? 1.0 : n * factorial(n - 1); }
};

/// Target at rest up to a random walk of its position: x = p, A_c = 0,
/// Q_c = noise_scale I₃. The model of the thesis's embedded filter (section 4.4).
using ConstantPosition = KinematicTarget<0>;

/// Nearly constant velocity: x = [p, v], Q_c = noise_scale · blockdiag(I, 10 I).
using ConstantVelocity = KinematicTarget<1>;

/// Nearly constant acceleration: x = [p, v, a], Q_c = noise_scale ·
/// blockdiag(I, 10 I, 100 I). The IKF's model in the thesis (section 5.3).
using ConstantAcceleration = KinematicTarget<2>;

}  // namespace cotrack
