#pragma once
// Intermittent Kalman filter (thesis section 4.2.4, eq. 4.13-4.19) for a
// linear target motion model, fusing any number of position measurements per
// period from any number of agents:
//
//   predict:  x̂ ← A(dt) x̂,   P ← A(dt) P A(dt)ᵀ + Q(dt)                (4.13-4.14)
//   update (one per measurement that arrived, γ = 1):
//             S = H P Hᵀ + R,   K = P Hᵀ S⁻¹,   x̂ ← x̂ + K (z - H x̂)     (4.15-4.18)
//             P ← (I - K H) P (I - K H)ᵀ + K R Kᵀ                       (Joseph form)
//
// γ = 0 (no measurement) means no update call, so the period is a pure
// prediction. Sequential updates of measurements taken at the same instant
// equal one batch update with the summed information Σ Hᵀ R_i⁻¹ H, because the
// measurement noises are independent. The Joseph form keeps P symmetric
// positive definite where (I - K H) P loses it to rounding.
//
// Every call validates its input; on rejection the filter's state (mean,
// covariance, time since the last update) is bit-identical to before.
// No call allocates or throws, except the constructor, which validates the
// initial estimate once and throws std::invalid_argument.

#include <Eigen/Cholesky>

#include <array>
#include <cmath>
#include <span>
#include <stdexcept>
#include <utility>

#include "cotrack/math/types.hpp"
#include "cotrack/model/concepts.hpp"

namespace cotrack {

/// Outcome of an IntermittentKF call. Anything but kOk left the state untouched.
enum class KfStatus {
  kOk,                  ///< applied
  kInvalidTimeStep,     ///< dt negative, NaN or infinite
  kInvalidMeasurement,  ///< z has a NaN or infinite entry
  kInvalidCovariance,   ///< R or P0 not finite, not symmetric or not positive definite
  kInvalidState,        ///< x0 has a NaN or infinite entry
  kNumericalFailure,    ///< the innovation covariance was not positive definite, or the result not finite
};

/// Human-readable name of a KfStatus.
constexpr const char* to_string(KfStatus s) {
  switch (s) {
    case KfStatus::kOk: return "ok";
    case KfStatus::kInvalidTimeStep: return "invalid time step (negative or not finite)";
    case KfStatus::kInvalidMeasurement: return "invalid measurement (not finite)";
    case KfStatus::kInvalidCovariance: return "invalid covariance (not finite, not symmetric or not positive definite)";
    case KfStatus::kInvalidState: return "invalid state (not finite)";
    case KfStatus::kNumericalFailure: return "numerical failure";
  }
  return "unknown";
}

/// One agent's position measurement for one period: z (world frame, m), its
/// covariance R (m²), and γ (`received`): false when the agent saw nothing.
struct TargetMeasurement {
  Vec3<double> z = Vec3<double>::Zero();
  Mat3<double> R = Mat3<double>::Identity();
  bool received = true;
};

namespace detail {

// Finite, symmetric to a relative 1e-9, and Cholesky-factorisable.
template <int N>
bool is_spd(const Mat<double, N, N>& M) {
  if (!M.allFinite()) return false;
  const double scale = M.cwiseAbs().maxCoeff();
  if (!(scale > 0.0)) return false;
  if ((M - M.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return false;
  const Mat<double, N, N> sym = 0.5 * (M + M.transpose());
  Eigen::LLT<Mat<double, N, N>> llt(sym);
  return llt.info() == Eigen::Success && llt.matrixLLT().diagonal().minCoeff() > 0.0;
}

}  // namespace detail

/// Kalman filter for target model T whose measurements come and go.
template <TargetMotionModel T>
class IntermittentKF {
 public:
  static constexpr int dim = T::dim;
  using State = Vec<double, dim>;
  using Covariance = Mat<double, dim, dim>;

  /// Starts from the estimate (x0, P0); throws std::invalid_argument if x0 is
  /// not finite or P0 not symmetric positive definite.
  IntermittentKF(T model_in, const State& x0, const Covariance& P0) : model(std::move(model_in)) {
    if (reset(x0, P0) != KfStatus::kOk)
      throw std::invalid_argument("cotrack::IntermittentKF: x0 must be finite and P0 symmetric positive definite");
  }

  /// The target motion model (A(dt), Q(dt), H); its parameters may be changed.
  T model;

  /// Propagates the estimate over dt ≥ 0 seconds (eq. 4.13-4.14).
  KfStatus predict(double dt) {
    if (!std::isfinite(dt) || dt < 0.0) return KfStatus::kInvalidTimeStep;
    const Covariance A = model.A(dt);
    const State x = A * x_;
    Covariance P = A * P_ * A.transpose() + model.Q(dt);
    P = 0.5 * (P + P.transpose()).eval();
    if (!x.allFinite() || !P.allFinite()) return KfStatus::kNumericalFailure;
    x_ = x;
    P_ = P;
    since_update_ += dt;
    return KfStatus::kOk;
  }

  /// Fuses one position measurement z with covariance R (γ = 1, eq. 4.15-4.19,
  /// Joseph form). z must be finite, R symmetric positive definite.
  KfStatus update(const Vec3<double>& z, const Mat3<double>& R) {
    if (!z.allFinite()) return KfStatus::kInvalidMeasurement;
    if (!detail::is_spd<3>(R)) return KfStatus::kInvalidCovariance;
    const Mat3<double> Rs = 0.5 * (R + R.transpose());
    const Mat<double, 3, dim> H = T::H();
    const Mat<double, 3, dim> HP = H * P_;
    const Mat3<double> S = HP * H.transpose() + Rs;
    const Eigen::LLT<Mat3<double>> llt(S);
    if (llt.info() != Eigen::Success) return KfStatus::kNumericalFailure;
    // K = P Hᵀ S⁻¹ = (S⁻¹ H P)ᵀ, as S and P are symmetric.
    const Mat<double, dim, 3> K = llt.solve(HP).transpose();
    const State x = x_ + K * (z - H * x_);
    Covariance IKH = -K * H;
    IKH.diagonal().array() += 1.0;
    Covariance P = IKH * P_ * IKH.transpose() + K * Rs * K.transpose();
    P = 0.5 * (P + P.transpose()).eval();
    if (!x.allFinite() || !P.allFinite()) return KfStatus::kNumericalFailure;
    x_ = x;
    P_ = P;
    since_update_ = 0.0;
    return KfStatus::kOk;
  }

  /// update(m.z, m.R) if m.received, otherwise nothing (γ = 0) and kOk.
  KfStatus update(const TargetMeasurement& m) { return m.received ? update(m.z, m.R) : KfStatus::kOk; }

  /// One filter period: predict(dt), then update with every received
  /// measurement. Returns the first non-kOk status; a rejected measurement is
  /// skipped and the others are still applied. A rejected dt skips the period.
  KfStatus step(double dt, std::span<const TargetMeasurement> measurements) {
    const KfStatus p = predict(dt);
    if (p != KfStatus::kOk) return p;
    KfStatus first = KfStatus::kOk;
    for (const TargetMeasurement& m : measurements) {
      const KfStatus s = update(m);
      if (first == KfStatus::kOk) first = s;
    }
    return first;
  }

  /// Replaces the estimate by (x0, P0) if x0 is finite and P0 symmetric
  /// positive definite; also restarts seconds_since_update().
  KfStatus reset(const State& x0, const Covariance& P0) {
    if (!x0.allFinite()) return KfStatus::kInvalidState;
    if (!detail::is_spd<dim>(P0)) return KfStatus::kInvalidCovariance;
    x_ = x0;
    P_ = 0.5 * (P0 + P0.transpose());
    since_update_ = 0.0;
    return KfStatus::kOk;
  }

  /// Current estimate x̂ (layout of T: position first).
  const State& mean() const { return x_; }
  /// Its covariance P.
  const Covariance& covariance() const { return P_; }
  /// Estimated target position H x̂.
  Vec3<double> position() const { return T::H() * x_; }
  /// Position covariance H P Hᵀ.
  Mat3<double> position_covariance() const { return T::H() * P_ * T::H().transpose(); }

  /// Seconds of prediction since the last accepted update (or reset): large
  /// means the target has been unseen for long and the estimate is a guess.
  double seconds_since_update() const { return since_update_; }

  /// Open-loop predictions at t + k·dt, k = 0..N (column k of `means`, and
  /// (*covariances)[k] if given): the NMPC's target trajectory over the horizon
  /// and the initial covariance of its embedded filter. Leaves the filter as is;
  /// kInvalidTimeStep (outputs untouched) if dt is negative or not finite.
  template <int N>
  KfStatus extrapolate(double dt, Mat<double, dim, N + 1>& means,
                       std::array<Covariance, N + 1>* covariances = nullptr) const {
    static_assert(N >= 0, "extrapolate: N is the number of steps, >= 0");
    if (!std::isfinite(dt) || dt < 0.0) return KfStatus::kInvalidTimeStep;
    const Covariance A = model.A(dt);
    means.col(0) = x_;
    for (int k = 1; k <= N; ++k) means.col(k) = A * means.col(k - 1);
    if (covariances) {
      const Covariance Q = model.Q(dt);
      (*covariances)[0] = P_;
      for (int k = 1; k <= N; ++k) {
        const Covariance P = A * (*covariances)[k - 1] * A.transpose() + Q;
        (*covariances)[k] = 0.5 * (P + P.transpose());
      }
    }
    return KfStatus::kOk;
  }

 private:
  State x_;
  Covariance P_;
  double since_update_ = 0.0;
};

}  // namespace cotrack
