#pragma once
// Vectorised vector kernels of the dense QP solver on raw column-major storage.
// Eigen's dynamic-size triangular solves and short products spend more time in
// dispatch and blocking than in arithmetic at the sizes of the condensed MPC QP
// (n ≤ a few hundred, one right-hand side); these kernels fuse four columns per
// pass so that each load of the vector serves four multiply-adds. They use
// Eigen's packet primitives, so they follow the build's SIMD flags.

#include <Eigen/Core>

namespace cotrack::detail {

using QpPacket = Eigen::internal::packet_traits<double>::type;
inline constexpr int kQpPacket = Eigen::internal::packet_traits<double>::size;

/// x[0:len) += a0 c0 + a1 c1 + a2 c2 + a3 c3.
inline void fused_axpy4(double* x, const double* c0, const double* c1, const double* c2, const double* c3,
                        double a0, double a1, double a2, double a3, int len) noexcept {
  using namespace Eigen::internal;
  const QpPacket p0 = pset1<QpPacket>(a0), p1 = pset1<QpPacket>(a1), p2 = pset1<QpPacket>(a2),
                 p3 = pset1<QpPacket>(a3);
  int i = 0;
  for (; i + kQpPacket <= len; i += kQpPacket) {
    QpPacket v = ploadu<QpPacket>(x + i);
    v = pmadd(ploadu<QpPacket>(c0 + i), p0, v);
    v = pmadd(ploadu<QpPacket>(c1 + i), p1, v);
    v = pmadd(ploadu<QpPacket>(c2 + i), p2, v);
    v = pmadd(ploadu<QpPacket>(c3 + i), p3, v);
    pstoreu(x + i, v);
  }
  for (; i < len; ++i) x[i] += a0 * c0[i] + a1 * c1[i] + a2 * c2[i] + a3 * c3[i];
}

/// x[0:len) += a c.
inline void axpy1(double* x, const double* c, double a, int len) noexcept {
  using namespace Eigen::internal;
  const QpPacket p = pset1<QpPacket>(a);
  int i = 0;
  for (; i + kQpPacket <= len; i += kQpPacket) pstoreu(x + i, pmadd(ploadu<QpPacket>(c + i), p, ploadu<QpPacket>(x + i)));
  for (; i < len; ++i) x[i] += a * c[i];
}

/// out[k] = c_kᵀ x over [0, len) for k = 0..3.
inline void fused_dot4(const double* x, const double* c0, const double* c1, const double* c2, const double* c3,
                       int len, double* out) noexcept {
  using namespace Eigen::internal;
  QpPacket s0 = pset1<QpPacket>(0.0), s1 = s0, s2 = s0, s3 = s0;
  int i = 0;
  for (; i + kQpPacket <= len; i += kQpPacket) {
    const QpPacket v = ploadu<QpPacket>(x + i);
    s0 = pmadd(ploadu<QpPacket>(c0 + i), v, s0);
    s1 = pmadd(ploadu<QpPacket>(c1 + i), v, s1);
    s2 = pmadd(ploadu<QpPacket>(c2 + i), v, s2);
    s3 = pmadd(ploadu<QpPacket>(c3 + i), v, s3);
  }
  double r0 = predux(s0), r1 = predux(s1), r2 = predux(s2), r3 = predux(s3);
  for (; i < len; ++i) {
    r0 += c0[i] * x[i];
    r1 += c1[i] * x[i];
    r2 += c2[i] * x[i];
    r3 += c3[i] * x[i];
  }
  out[0] = r0;
  out[1] = r1;
  out[2] = r2;
  out[3] = r3;
}

/// cᵀ x over [0, len), two accumulators.
inline double dot1(const double* x, const double* c, int len) noexcept {
  using namespace Eigen::internal;
  QpPacket s0 = pset1<QpPacket>(0.0), s1 = s0;
  int i = 0;
  for (; i + 2 * kQpPacket <= len; i += 2 * kQpPacket) {
    s0 = pmadd(ploadu<QpPacket>(c + i), ploadu<QpPacket>(x + i), s0);
    s1 = pmadd(ploadu<QpPacket>(c + i + kQpPacket), ploadu<QpPacket>(x + i + kQpPacket), s1);
  }
  double r = predux(padd(s0, s1));
  for (; i < len; ++i) r += c[i] * x[i];
  return r;
}

/// Solves L x = x in place on rows [s, n) for lower-triangular L (column-major,
/// leading dimension ld; the entries of x before s must be zero, as for L⁻¹e_s).
/// inv_diag holds 1/L_jj, or is nullptr for a unit diagonal.
inline void forward_solve(const double* l, long ld, const double* inv_diag, double* x, int s, int n) noexcept {
  int j = s;
  for (; j + 4 <= n; j += 4) {
    const double* c0 = l + j * ld;
    const double* c1 = c0 + ld;
    const double* c2 = c1 + ld;
    const double* c3 = c2 + ld;
    double x0 = x[j];
    if (inv_diag) x0 *= inv_diag[j];
    double x1 = x[j + 1] - c0[j + 1] * x0;
    if (inv_diag) x1 *= inv_diag[j + 1];
    double x2 = x[j + 2] - c0[j + 2] * x0 - c1[j + 2] * x1;
    if (inv_diag) x2 *= inv_diag[j + 2];
    double x3 = x[j + 3] - c0[j + 3] * x0 - c1[j + 3] * x1 - c2[j + 3] * x2;
    if (inv_diag) x3 *= inv_diag[j + 3];
    x[j] = x0;
    x[j + 1] = x1;
    x[j + 2] = x2;
    x[j + 3] = x3;
    const int r = j + 4;
    if (r < n) fused_axpy4(x + r, c0 + r, c1 + r, c2 + r, c3 + r, -x0, -x1, -x2, -x3, n - r);
  }
  for (; j < n; ++j) {
    const double* c = l + j * ld;
    if (inv_diag) x[j] *= inv_diag[j];
    for (int i = j + 1; i < n; ++i) x[i] -= c[i] * x[j];
  }
}

/// Solves Lᵀ x = x in place for lower-triangular L (layout as in forward_solve).
inline void backward_solve(const double* l, long ld, const double* inv_diag, double* x, int n) noexcept {
  const int top = n % 4;  // rows [0, top) are done one by one at the end
  double d[4];
  for (int j = n - 4; j >= top; j -= 4) {
    const double* c0 = l + j * ld;
    const double* c1 = c0 + ld;
    const double* c2 = c1 + ld;
    const double* c3 = c2 + ld;
    const int r = j + 4;
    if (r < n) {
      fused_dot4(x + r, c0 + r, c1 + r, c2 + r, c3 + r, n - r, d);
    } else {
      d[0] = d[1] = d[2] = d[3] = 0.0;
    }
    double x3 = x[j + 3] - d[3];
    if (inv_diag) x3 *= inv_diag[j + 3];
    double x2 = x[j + 2] - d[2] - c2[j + 3] * x3;
    if (inv_diag) x2 *= inv_diag[j + 2];
    double x1 = x[j + 1] - d[1] - c1[j + 2] * x2 - c1[j + 3] * x3;
    if (inv_diag) x1 *= inv_diag[j + 1];
    double x0 = x[j] - d[0] - c0[j + 1] * x1 - c0[j + 2] * x2 - c0[j + 3] * x3;
    if (inv_diag) x0 *= inv_diag[j];
    x[j] = x0;
    x[j + 1] = x1;
    x[j + 2] = x2;
    x[j + 3] = x3;
  }
  for (int j = top - 1; j >= 0; --j) {
    const double* c = l + j * ld;
    x[j] -= dot1(x + j + 1, c + j + 1, n - j - 1);
    if (inv_diag) x[j] *= inv_diag[j];
  }
}

/// Writes L⁻¹ (zero above the diagonal) into `inv` (leading dimension ldi),
/// one column per forward substitution from its diagonal: n³/6 multiply-adds.
inline void lower_inverse(const double* l, long ld, const double* inv_diag, double* inv, long ldi, int n) noexcept {
  for (int k = 0; k < n; ++k) {
    double* c = inv + k * ldi;
    for (int i = 0; i < n; ++i) c[i] = 0.0;
    c[k] = 1.0;
    forward_solve(l, ld, inv_diag, c, k, n);
  }
}

/// x[0:n) = Σ_t coef[t] · T.col(col[t]) for lower-triangular T (column j is zero
/// above row j) and ascending column indices; x must be zero on entry.
/// Groups of four columns share one pass over the rows below the last of them.
inline void lower_columns_combination(const double* t, long ld, const int* col, const double* coef, int count,
                                      double* x, int n) noexcept {
  int k = 0;
  for (; k + 4 <= count; k += 4) {
    const int j0 = col[k], j1 = col[k + 1], j2 = col[k + 2], j3 = col[k + 3];
    const double* c0 = t + j0 * ld;
    const double* c1 = t + j1 * ld;
    const double* c2 = t + j2 * ld;
    const double* c3 = t + j3 * ld;
    axpy1(x + j0, c0 + j0, coef[k], j3 - j0);
    axpy1(x + j1, c1 + j1, coef[k + 1], j3 - j1);
    axpy1(x + j2, c2 + j2, coef[k + 2], j3 - j2);
    fused_axpy4(x + j3, c0 + j3, c1 + j3, c2 + j3, c3 + j3, coef[k], coef[k + 1], coef[k + 2], coef[k + 3], n - j3);
  }
  for (; k < count; ++k) axpy1(x + col[k], t + col[k] * ld + col[k], coef[k], n - col[k]);
}

}  // namespace cotrack::detail
