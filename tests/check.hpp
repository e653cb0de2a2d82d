#pragma once
// The test harness: CHECK macros that print file, line, the expression and the
// values on failure and count it; main returns cotrack_test::report(), which is
// non-zero when anything failed. No framework, nothing fetched.

#include <Eigen/Core>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>

namespace cotrack_test {

inline int& failures() {
  static int count = 0;
  return count;
}
inline int& checks() {
  static int count = 0;
  return count;
}

inline void fail(const char* file, int line, const std::string& what) {
  ++failures();
  std::fprintf(stderr, "%s:%d: FAILED %s\n", file, line, what.c_str());
}

template <class A, class B>
std::string describe(const char* ea, const char* eb, const A& a, const B& b, const char* extra = "") {
  std::ostringstream s;
  s.precision(17);
  s << ea << " vs " << eb << extra << "\n  lhs = " << a << "\n  rhs = " << b;
  return s.str();
}

/// Prints a summary line and returns the process exit code.
inline int report(const char* component) {
  std::printf("%s: %d checks, %d failed\n", component, checks(), failures());
  return failures() == 0 ? 0 : 1;
}

/// Frobenius-norm closeness of two Eigen expressions, relative where large.
template <class A, class B>
bool matrix_near(const A& a, const B& b, double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  const double diff = (a - b).norm();
  return std::isfinite(diff) && diff <= tol;
}

}  // namespace cotrack_test

#define CHECK(cond)                                                           \
  do {                                                                        \
    ++cotrack_test::checks();                                                 \
    if (!(cond)) cotrack_test::fail(__FILE__, __LINE__, "CHECK(" #cond ")");  \
  } while (0)

#define CHECK_NEAR(a, b, tol)                                                          \
  do {                                                                                 \
    ++cotrack_test::checks();                                                          \
    const double ct_a_ = static_cast<double>(a), ct_b_ = static_cast<double>(b);        \
    if (!(std::abs(ct_a_ - ct_b_) <= (tol)))                                          \
      cotrack_test::fail(__FILE__, __LINE__,                                           \
                         cotrack_test::describe(#a, #b, ct_a_, ct_b_, " within " #tol)); \
  } while (0)

#define CHECK_MATRIX_NEAR(A, B, tol)                                                   \
  do {                                                                                 \
    ++cotrack_test::checks();                                                          \
    const auto ct_A_ = (A).eval();                                                     \
    const auto ct_B_ = (B).eval();                                                     \
    if (!cotrack_test::matrix_near(ct_A_, ct_B_, (tol))) {                             \
      std::ostringstream ct_s_;                                                        \
      ct_s_.precision(12);                                                             \
      ct_s_ << #A << " vs " << #B << " within " #tol << "\n  lhs =\n"                  \
            << ct_A_ << "\n  rhs =\n" << ct_B_;                                        \
      cotrack_test::fail(__FILE__, __LINE__, ct_s_.str());                             \
    }                                                                                  \
  } while (0)
