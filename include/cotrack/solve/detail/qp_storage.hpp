#pragma once
// Storage types for the dense QP solver: fixed-size Eigen matrices while they
// fit Eigen's stack-allocation limit, heap matrices sized once at construction
// otherwise (a 320 x 320 Hessian is 800 KiB).

#include <Eigen/Core>

#include <type_traits>

namespace cotrack::detail {

/// Matrix<double, R, C> when both sizes are known and positive and the object is
/// at most EIGEN_STACK_ALLOCATION_LIMIT bytes, else a dynamic matrix (zero-size
/// fixed matrices trip Eigen's static size checks in products).
template <int R, int C, bool RowMajor = false, class Scalar = double>
struct QpMatrixStorage {
  static constexpr bool kFixed = R > 0 && C > 0 &&
                                 static_cast<long>(R) * C * static_cast<long>(sizeof(Scalar)) <=
                                     static_cast<long>(EIGEN_STACK_ALLOCATION_LIMIT);
  static constexpr int kRows = kFixed ? R : Eigen::Dynamic, kCols = kFixed ? C : Eigen::Dynamic;
  // Eigen wants column vectors column-major
  static constexpr int kOptions = (RowMajor && kCols != 1) ? Eigen::RowMajor : Eigen::ColMajor;
  using type = Eigen::Matrix<Scalar, kRows, kCols, kOptions>;
};

template <int R, int C>
using QpMatrix = typename QpMatrixStorage<R, C>::type;

/// Row-major variant (rows contiguous), e.g. for the constraint matrix A.
template <int R, int C>
using QpRowMajorMatrix = typename QpMatrixStorage<R, C, true>::type;

/// Row-major int matrix, e.g. the column indices of A's packed non-zeros.
template <int R, int C>
using QpRowMajorIndexMatrix = typename QpMatrixStorage<R, C, true, int>::type;

/// Compile-time vector length: N, or Dynamic for N = 0 (see above).
constexpr int qp_vector_size(int n) { return n == 0 ? Eigen::Dynamic : n; }

/// Sum of two compile-time sizes, Dynamic if either is.
constexpr int qp_size_sum(int a, int b) {
  return (a == Eigen::Dynamic || b == Eigen::Dynamic) ? Eigen::Dynamic : a + b;
}

/// The storage types of the dense QP solver's parts for NV variables and NC
/// general rows (either may be Eigen::Dynamic); "total" vectors have one entry
/// per constraint, the NV simple bounds first, then the NC rows.
template <int NV, int NC>
struct QpSolverTypes {
  static constexpr int NT = qp_size_sum(NV, NC);
  using MatNN = QpMatrix<NV, NV>;
  using MatMN = QpRowMajorMatrix<NC, NV>;  // rows contiguous: dot products with a_k
  using MatNT = QpMatrix<NV, NT>;
  using IndexMatMN = QpRowMajorIndexMatrix<NC, NV>;
  using Vector = Eigen::Matrix<double, NV, 1>;
  using RowVector = Eigen::Matrix<double, qp_vector_size(NC), 1>;
  using RowInts = Eigen::Matrix<int, qp_vector_size(NC), 1>;
  using TotalVector = Eigen::Matrix<double, NT, 1>;
  using TotalInts = Eigen::Matrix<int, NT, 1>;
  using IndexVector = Eigen::Matrix<int, NV, 1>;
};

}  // namespace cotrack::detail
