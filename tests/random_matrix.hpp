#pragma once
// Random test matrices shared by the kernel specifications.

#include <Eigen/Core>

#include <random>

namespace cotrack_test {

/// A rows x cols matrix of standard normal entries from `rng`, filled column by column.
inline Eigen::MatrixXd random_normal_matrix(std::mt19937& rng, int rows, int cols) {
  std::normal_distribution<double> n;
  Eigen::MatrixXd m(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) m(i, j) = n(rng);
  return m;
}

}  // namespace cotrack_test
