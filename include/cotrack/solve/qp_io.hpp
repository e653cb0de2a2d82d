#pragma once
// Reading and writing the QP exchange file (docs/decisions.md, "Contracts"), so the QP of a failing
// control step can be dumped and replayed, and solvers compared on one file:
//
//   little-endian binary: int32 n, int32 m, then float64 arrays
//   H (n·n, row-major), g (n), A (m·n, row-major), lb (n), ub (n), lbA (m), ubA (m);
//   an infinite bound is written as ±1e20. The QP is
//   min ½xᵀHx + gᵀx  s.t.  lb ≤ x ≤ ub,  lbA ≤ A x ≤ ubA.
//
// File I/O is not on the control path: these functions allocate, and report bad
// files through their return value instead of throwing.

#include <Eigen/Core>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace cotrack {

/// One QP in the exchange format's terms.
struct QpProblem {
  Eigen::MatrixXd H;    ///< n x n, symmetric
  Eigen::VectorXd g;    ///< n
  Eigen::MatrixXd A;    ///< m x n
  Eigen::VectorXd lb;   ///< n, -1e20 (or -inf) = none
  Eigen::VectorXd ub;   ///< n, +1e20 (or +inf) = none
  Eigen::VectorXd lbA;  ///< m
  Eigen::VectorXd ubA;  ///< m

  int num_variables() const { return static_cast<int>(g.size()); }
  int num_constraints() const { return static_cast<int>(A.rows()); }
};

/// Result of a file operation: ok() or a message saying what went wrong.
struct QpIoResult {
  std::string error;  ///< empty on success
  bool ok() const { return error.empty(); }
};

namespace detail {

inline constexpr double kQpFileInfinity = 1e20;
inline constexpr std::int32_t kQpFileMaxSize = 1 << 16;  // sanity cap on n and m

struct QpFileCloser {
  std::FILE* f;
  ~QpFileCloser() {
    if (f) std::fclose(f);
  }
};

// Little-endian decode/encode independent of the host byte order.
inline std::uint64_t load_le64(const unsigned char* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline void store_le64(unsigned char* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}
inline std::int32_t load_le32(const unsigned char* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return static_cast<std::int32_t>(v);
}
inline void store_le32(unsigned char* p, std::int32_t value) {
  const auto v = static_cast<std::uint32_t>(value);
  for (int i = 0; i < 4; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}

}  // namespace detail

/// Reads `path` into `qp`. On failure `qp` is left unchanged and the message
/// names the problem (missing file, truncated data, bad sizes, NaN, H not symmetric).
inline QpIoResult read_qp_file(const std::string& path, QpProblem& qp) {
  detail::QpFileCloser file{std::fopen(path.c_str(), "rb")};
  if (!file.f) return {"cannot open '" + path + "' for reading"};
  unsigned char header[8];
  if (std::fread(header, 1, 8, file.f) != 8) return {"'" + path + "': file shorter than its 8-byte header"};
  const std::int32_t n = detail::load_le32(header), m = detail::load_le32(header + 4);
  if (n < 1 || m < 0 || n > detail::kQpFileMaxSize || m > detail::kQpFileMaxSize)
    return {"'" + path + "': implausible sizes n = " + std::to_string(n) + ", m = " + std::to_string(m)};
  const std::size_t count = static_cast<std::size_t>(n) * n + static_cast<std::size_t>(m) * n +
                            3 * static_cast<std::size_t>(n) + 2 * static_cast<std::size_t>(m);
  // The header alone must not decide the allocation (a corrupt 8-byte file may
  // claim n = 65536, 32 GiB): the data are read in chunks, so memory follows
  // the bytes actually present, and the matrices are sized only once all are.
  const std::size_t expected = count * 8;
  std::vector<unsigned char> bytes;
  constexpr std::size_t kChunk = std::size_t{1} << 20;
  while (bytes.size() < expected) {
    const std::size_t have = bytes.size(), want = std::min(kChunk, expected - have);
    bytes.resize(have + want);
    const std::size_t got = std::fread(bytes.data() + have, 1, want, file.f);
    if (got != want)
      return {"'" + path + "': truncated: expected " + std::to_string(expected + 8) + " bytes for n = " +
              std::to_string(n) + ", m = " + std::to_string(m) + ", found " + std::to_string(have + got + 8)};
  }
  unsigned char extra;
  if (std::fread(&extra, 1, 1, file.f) != 0)
    return {"'" + path + "': trailing bytes after the data for n = " + std::to_string(n) + ", m = " + std::to_string(m)};

  std::size_t pos = 0;
  auto next = [&]() {
    const double v = std::bit_cast<double>(detail::load_le64(bytes.data() + 8 * pos));
    ++pos;
    return v;
  };
  QpProblem in;
  in.H.resize(n, n);
  in.g.resize(n);
  in.A.resize(m, n);
  in.lb.resize(n);
  in.ub.resize(n);
  in.lbA.resize(m);
  in.ubA.resize(m);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) in.H(i, j) = next();
  for (int i = 0; i < n; ++i) in.g(i) = next();
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) in.A(i, j) = next();
  for (int i = 0; i < n; ++i) in.lb(i) = next();
  for (int i = 0; i < n; ++i) in.ub(i) = next();
  for (int i = 0; i < m; ++i) in.lbA(i) = next();
  for (int i = 0; i < m; ++i) in.ubA(i) = next();

  if (!in.H.allFinite()) return {"'" + path + "': H contains NaN or inf"};
  if (!in.g.allFinite()) return {"'" + path + "': g contains NaN or inf"};
  if (!in.A.allFinite()) return {"'" + path + "': A contains NaN or inf"};
  if (in.lb.hasNaN() || in.ub.hasNaN() || in.lbA.hasNaN() || in.ubA.hasNaN())
    return {"'" + path + "': a bound is NaN"};
  const double asym = (in.H - in.H.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-12 * std::max(1.0, in.H.cwiseAbs().maxCoeff()))
    return {"'" + path + "': H is not symmetric (max |H - Hᵀ| = " + std::to_string(asym) + ")"};
  qp = std::move(in);
  return {};
}

/// Writes `qp` to `path` (infinite bounds as ±1e20). Fails with a message if
/// the sizes are inconsistent or the file cannot be written.
inline QpIoResult write_qp_file(const std::string& path, const QpProblem& qp) {
  const Eigen::Index n = qp.g.size(), m = qp.A.rows();
  if (n < 1 || qp.H.rows() != n || qp.H.cols() != n || (m > 0 && qp.A.cols() != n) || qp.lb.size() != n ||
      qp.ub.size() != n || qp.lbA.size() != m || qp.ubA.size() != m)
    return {"write_qp_file: inconsistent sizes (need H n x n, g/lb/ub n, A m x n, lbA/ubA m)"};
  if (n > detail::kQpFileMaxSize || m > detail::kQpFileMaxSize) return {"write_qp_file: problem too large"};
  std::vector<unsigned char> bytes(8 + 8 * static_cast<std::size_t>(n * n + m * n + 3 * n + 2 * m));
  detail::store_le32(bytes.data(), static_cast<std::int32_t>(n));
  detail::store_le32(bytes.data() + 4, static_cast<std::int32_t>(m));
  std::size_t pos = 8;
  auto put = [&](double v) {
    detail::store_le64(bytes.data() + pos, std::bit_cast<std::uint64_t>(v));
    pos += 8;
  };
  auto bound = [](double v) {
    if (v >= detail::kQpFileInfinity) return detail::kQpFileInfinity;
    if (v <= -detail::kQpFileInfinity) return -detail::kQpFileInfinity;
    return v;
  };
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) put(qp.H(i, j));
  for (Eigen::Index i = 0; i < n; ++i) put(qp.g(i));
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j < n; ++j) put(qp.A(i, j));
  for (Eigen::Index i = 0; i < n; ++i) put(bound(qp.lb(i)));
  for (Eigen::Index i = 0; i < n; ++i) put(bound(qp.ub(i)));
  for (Eigen::Index i = 0; i < m; ++i) put(bound(qp.lbA(i)));
  for (Eigen::Index i = 0; i < m; ++i) put(bound(qp.ubA(i)));
  detail::QpFileCloser file{std::fopen(path.c_str(), "wb")};
  if (!file.f) return {"cannot open '" + path + "' for writing"};
  if (std::fwrite(bytes.data(), 1, bytes.size(), file.f) != bytes.size()) return {"'" + path + "': write failed"};
  if (std::fclose(file.f) != 0) {
    file.f = nullptr;
    return {"'" + path + "': write failed on close"};
  }
  file.f = nullptr;
  return {};
}

}  // namespace cotrack
