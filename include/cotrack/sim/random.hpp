#pragma once
// Reproducible random numbers for the closed-loop simulator. std::normal_distribution
// is implementation-defined (different standard libraries give different streams
// for one seed); std::mt19937_64 is specified bit for bit, so the normal variates
// here come from it by the Box-Muller transform and a run is reproducible on any
// platform for a given seed.

#include <Eigen/Cholesky>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

#include "cotrack/math/types.hpp"

namespace cotrack::sim {

/// Seeded source of uniform and Gaussian variates (one per simulated sensor, so
/// adding a sensor does not change the others' streams).
class RandomSource {
 public:
  explicit RandomSource(std::uint64_t seed) : engine_(seed) {}

  /// Uniform on [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * (1.0 / 9007199254740992.0); }

  /// Standard normal N(0, 1) (Box-Muller; the second variate of a pair is kept).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    const double angle = 2.0 * std::numbers::pi * u2;
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }

  /// A draw from N(0, C) for a symmetric positive semi-definite 3x3 C [units of C^½]:
  /// L n with C = L D Lᵀ (LDLT, robust to a singular C) and n standard normal.
  Vec3<double> normal3(const Mat3<double>& C) {
    const Vec3<double> n(normal(), normal(), normal());
    const Eigen::LDLT<Mat3<double>> ldlt(C);
    const Vec3<double> d = ldlt.vectorD().cwiseMax(0.0).cwiseSqrt();
    // C = Pᵀ L D Lᵀ P, so Pᵀ L D^½ n has covariance C.
    const Vec3<double> scaled = ldlt.matrixL() * Vec3<double>(d.cwiseProduct(n));
    return ldlt.transpositionsP().transpose() * scaled;
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace cotrack::sim
