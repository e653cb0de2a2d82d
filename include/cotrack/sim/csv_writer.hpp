#pragma once
// Minimal CSV time-series writer for the examples' logs: one header row of
// column names, then rows of numbers ("%.10g", so a row reads back to ~1e-10).
// Uses <cstdio>, not iostreams (STYLE.md: no <iostream> in library headers).

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "cotrack/math/types.hpp"

namespace cotrack::sim {

/// Column names "prefix_x", "prefix_y", ... for a vector of `n` entries (x, y, z,
/// w for n ≤ 4 with `xyzw` naming, else prefix_0, prefix_1, ...).
inline std::vector<std::string> vector_columns(const std::string& prefix, int n, const char* names = "xyz") {
  std::vector<std::string> c;
  const std::string letters(names);
  for (int i = 0; i < n; ++i)
    c.push_back(prefix + "_" +
                (n <= static_cast<int>(letters.size()) ? std::string(1, letters[static_cast<std::size_t>(i)])
                                                       : std::to_string(i)));
  return c;
}

/// Writes one CSV file: header at open(), then add(...) cells and end_row().
class CsvWriter {
 public:
  CsvWriter() = default;
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  CsvWriter(CsvWriter&& o) noexcept { *this = std::move(o); }
  CsvWriter& operator=(CsvWriter&& o) noexcept {
    if (this != &o) {
      close();
      file_ = std::exchange(o.file_, nullptr);
      columns_ = o.columns_;
      cells_ = o.cells_;
      rows_ = o.rows_;
      ok_ = o.ok_;
    }
    return *this;
  }
  ~CsvWriter() { close(); }

  /// Creates (truncates) `path` and writes the header row; false if the file
  /// cannot be opened or `columns` is empty.
  bool open(const std::string& path, const std::vector<std::string>& columns) {
    close();
    if (columns.empty()) return false;
    file_ = std::fopen(path.c_str(), "w");
    if (!file_) return false;
    for (std::size_t i = 0; i < columns.size(); ++i)
      std::fprintf(file_, "%s%s", i ? "," : "", columns[i].c_str());
    std::fputc('\n', file_);
    columns_ = static_cast<int>(columns.size());
    cells_ = 0;
    rows_ = 0;
    ok_ = true;
    return true;
  }

  /// Appends one number to the current row.
  CsvWriter& add(double value) {
    if (file_) std::fprintf(file_, "%s%.10g", cells_ ? "," : "", value);
    ++cells_;
    return *this;
  }

  /// Appends every coefficient of a vector or matrix expression (column-major).
  template <class Derived>
  CsvWriter& add(const Eigen::DenseBase<Derived>& values) {
    const auto v = values.derived().eval();
    for (Eigen::Index j = 0; j < v.cols(); ++j)
      for (Eigen::Index i = 0; i < v.rows(); ++i) add(static_cast<double>(v(i, j)));
    return *this;
  }

  /// Ends the row; false (and the file marked bad) if it had the wrong number of cells.
  bool end_row() {
    if (file_) std::fputc('\n', file_);
    const bool right = cells_ == columns_;
    ok_ = ok_ && right;
    cells_ = 0;
    ++rows_;
    return right;
  }

  /// True while the file is open and every row had as many cells as the header.
  bool ok() const { return file_ != nullptr && ok_; }
  /// Rows written so far (header excluded).
  int rows() const { return rows_; }

  /// Flushes and closes; safe to call twice.
  void close() {
    if (file_) std::fclose(file_);
    file_ = nullptr;
  }

 private:
  std::FILE* file_ = nullptr;
  int columns_ = 0;
  int cells_ = 0;
  int rows_ = 0;
  bool ok_ = false;
};

}  // namespace cotrack::sim
