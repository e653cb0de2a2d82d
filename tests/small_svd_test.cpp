// Specification of math/small_svd.hpp: on random matrices of the shapes that
// allocation matrices have (6 x n for n = 1..12, and transposed shapes), the
// singular values agree with Eigen's JacobiSVD, V is orthogonal and A V = Ũ with
// orthogonal columns; rank-deficient matrices get the right rank; solve() is the
// least-norm least-squares solution (Eigen's SVD solve, and the normal
// equations' residual Aᵀ(Ax - b) = 0 with x in the row space).
#include <cotrack/math/small_svd.hpp>

#include <Eigen/SVD>

#include <algorithm>
#include <random>
#include <vector>

#include "check.hpp"
#include "random_matrix.hpp"

using namespace cotrack;

namespace {

Eigen::MatrixXd as_matrix(const std::vector<double>& data, int rows, int cols) {
  return Eigen::Map<const Eigen::MatrixXd>(data.data(), rows, cols);
}

void check_decomposition(const Eigen::MatrixXd& A, int expected_rank) {
  const int m = static_cast<int>(A.rows()), n = static_cast<int>(A.cols());
  const SmallSvd svd = small_svd(A.data(), m, n, m);
  const Eigen::MatrixXd U = as_matrix(svd.scaled_u, m, n), V = as_matrix(svd.v, n, n);
  const double scale = std::max(1.0, A.norm());
  CHECK_MATRIX_NEAR(V.transpose() * V, Eigen::MatrixXd::Identity(n, n), 1e-13);
  CHECK_MATRIX_NEAR(A * V, U, 1e-13 * scale);
  // Ũ's columns are mutually orthogonal: ŨᵀŨ is diag(σ²).
  Eigen::MatrixXd gram = U.transpose() * U;
  for (int j = 0; j < n; ++j) {
    CHECK_NEAR(gram(j, j), svd.singular[static_cast<std::size_t>(j)] * svd.singular[static_cast<std::size_t>(j)],
               1e-13 * scale * scale);
    gram(j, j) = 0;
  }
  CHECK(gram.cwiseAbs().maxCoeff() <= 1e-13 * scale * scale);

  // The non-zero singular values against Eigen's.
  std::vector<double> ours = svd.singular;
  std::sort(ours.begin(), ours.end(), std::greater<>());
  const Eigen::VectorXd theirs = Eigen::JacobiSVD<Eigen::MatrixXd>(A).singularValues();
  for (int i = 0; i < theirs.size(); ++i) CHECK_NEAR(ours[static_cast<std::size_t>(i)], theirs(i), 1e-13 * scale);
  for (std::size_t i = static_cast<std::size_t>(theirs.size()); i < ours.size(); ++i)
    CHECK(ours[i] <= 1e-13 * scale);
  CHECK(svd.rank(1e-9) == expected_rank);

  // Least-norm least squares: the normal equations hold and x is orthogonal to
  // A's null space, so x equals Eigen's SVD solution.
  std::mt19937 rng(static_cast<unsigned>(m * 31 + n));
  const Eigen::VectorXd b = cotrack_test::random_normal_matrix(rng, m, 1);
  Eigen::VectorXd x(n);
  svd.solve(b.data(), x.data(), 1e-12);
  CHECK_MATRIX_NEAR(A.transpose() * (A * x - b), Eigen::VectorXd::Zero(n), 1e-12 * scale * scale * b.norm());
  Eigen::JacobiSVD<Eigen::MatrixXd> reference(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  reference.setThreshold(1e-12);
  CHECK_MATRIX_NEAR(x, reference.solve(b), 1e-11 * b.norm() / std::max(1e-300, theirs(theirs.size() - 1)));
}

}  // namespace

int main() {
  std::mt19937 rng(7);
  // Full rank, the shapes of W = [G_f; G_t] for 1 to 12 rotors, and their transposes.
  for (int n = 1; n <= 12; ++n) {
    const Eigen::MatrixXd A = cotrack_test::random_normal_matrix(rng, 6, n);
    check_decomposition(A, std::min(6, n));
    check_decomposition(A.transpose(), std::min(6, n));
  }
  // Rank deficient: a product of thin factors (rank 4 of 6 x 6 and 6 x 8, like a
  // planar hexarotor or octorotor), and one zero column.
  for (int n : {6, 8}) {
    const Eigen::MatrixXd A = cotrack_test::random_normal_matrix(rng, 6, 4) * cotrack_test::random_normal_matrix(rng, 4, n);
    check_decomposition(A, 4);
  }
  {
    Eigen::MatrixXd A = cotrack_test::random_normal_matrix(rng, 6, 5);
    A.col(2).setZero();
    check_decomposition(A, 4);
  }
  // Badly scaled columns: relative accuracy of the small singular value.
  {
    Eigen::MatrixXd A = cotrack_test::random_normal_matrix(rng, 6, 4);
    A.col(3) *= 1e-8;
    check_decomposition(A, 4);
  }
  // A zero matrix has rank 0 and solves to zero.
  {
    const Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(6, 4);
    const SmallSvd svd = small_svd(Z.data(), 6, 4, 6);
    CHECK(svd.rank(1e-9) == 0);
    const Eigen::VectorXd b = Eigen::VectorXd::Ones(6);
    Eigen::VectorXd x(4);
    svd.solve(b.data(), x.data(), 1e-12);
    CHECK(x.isZero(0.0));
  }
  return cotrack_test::report("small_svd");
}
