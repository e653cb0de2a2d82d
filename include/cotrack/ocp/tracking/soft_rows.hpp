#pragma once
// A block of the QP's rows softened by one slack variable s ≥ 0, row r being
// A(r, Δu) Δu + s ≥ lbA(r) (the hard distance rows, the hard field-of-view
// rows). What such blocks do alike: keep rows that ask more than the rate
// bounds can give within reach, drop them as the last resort, and find the
// least slack a step needs.

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

namespace cotrack::tracking {

/// Rows [first, first + count) of the QP, softened by the variable `slack`.
struct SoftRowBlock {
  int first = 0;  ///< first row in A
  int count = 0;  ///< number of rows (0: the block is off)
  int slack = 0;  ///< the slack's variable (column of A)

  /// The block's rows of A.
  auto rows(Eigen::MatrixXd& A) const { return A.middleRows(first, count); }

  /// Zeroes the block's rows and puts the slack in each of them.
  void clear(Eigen::MatrixXd& A) const {
    rows(A).setZero();
    rows(A).col(slack).setOnes();
  }

  /// Upper bounds +inf, and each finite lower bound that asks more than the
  /// first num_variables variables can give within lb ≤ Δu ≤ ub relaxed to half
  /// the most they can give, never below 0 ("no worse than the zero-input
  /// prediction"). Whatever remains infeasible goes into the slack. Returns
  /// whether a row was relaxed.
  bool relax_out_of_reach(int num_variables, const Eigen::MatrixXd& A, const Eigen::VectorXd& lb,
                          const Eigen::VectorXd& ub, Eigen::VectorXd& lbA, Eigen::VectorXd& ubA) const {
    bool relaxed = false;
    for (int r = first; r < first + count; ++r) {
      ubA(r) = std::numeric_limits<double>::infinity();
      if (!std::isfinite(lbA(r))) continue;
      const auto row = A.row(r).head(num_variables);
      const double reach_hi =
          row.cwiseMax(0.0).dot(ub.head(num_variables)) + row.cwiseMin(0.0).dot(lb.head(num_variables));
      if (lbA(r) > reach_hi) {
        lbA(r) = std::max(0.0, 0.5 * reach_hi);
        relaxed = true;
      }
    }
    return relaxed;
  }

  /// Drops every row of the block (lower bounds to -inf).
  void drop(Eigen::VectorXd& lbA) const {
    lbA.segment(first, count).setConstant(-std::numeric_limits<double>::infinity());
  }

  /// The least s ≥ 0 with which the step du (the first du.size() variables)
  /// meets every row of the block.
  double least_slack(const Eigen::MatrixXd& A, const Eigen::VectorXd& du, const Eigen::VectorXd& lbA) const {
    double s = 0;
    for (int r = first; r < first + count; ++r)
      if (std::isfinite(lbA(r))) s = std::max(s, lbA(r) - A.row(r).head(du.size()).dot(du));
    return s;
  }
};

}  // namespace cotrack::tracking
