// Specification of solve/qp_io.hpp: the QP exchange file (docs/decisions.md, "Contracts") round-trips
// exactly, matches the byte layout written by hand here, reads the reference
// QPs, and reports bad files with a message instead of throwing or crashing.
#include <cotrack/solve/qp_io.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <limits>
#include <random>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

#include "check.hpp"

using cotrack::QpProblem;

namespace {

std::string temp_path(const char* name) {
  return "/tmp/cotrack_qp_io_" + std::to_string(static_cast<long>(getpid())) + "_" + name;
}

QpProblem random_problem(int n, int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  QpProblem p;
  Eigen::MatrixXd M = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });
  p.H = M.transpose() * M;
  p.g = Eigen::VectorXd::NullaryExpr(n, [&] { return u(rng); });
  p.A = Eigen::MatrixXd::NullaryExpr(m, n, [&] { return u(rng); });
  p.lb = Eigen::VectorXd::Constant(n, -1.0);
  p.ub = Eigen::VectorXd::Constant(n, 1.0);
  p.lbA = Eigen::VectorXd::Constant(m, -2.0);
  p.ubA = Eigen::VectorXd::Constant(m, 2.0);
  return p;
}

void write_bytes(const std::string& path, const std::vector<unsigned char>& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
}

std::vector<unsigned char> read_bytes(const std::string& path) {
  std::vector<unsigned char> bytes;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return bytes;
  int c;
  while ((c = std::fgetc(f)) != EOF) bytes.push_back(static_cast<unsigned char>(c));
  std::fclose(f);
  return bytes;
}

// Hand-made encoding of the format, independent of qp_io.hpp's.
void put_i32(std::vector<unsigned char>& b, std::int32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<unsigned char>((static_cast<std::uint32_t>(v) >> (8 * i)) & 0xff));
}
void put_f64(std::vector<unsigned char>& b, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, 8);
  for (int i = 0; i < 8; ++i) b.push_back(static_cast<unsigned char>((bits >> (8 * i)) & 0xff));
}

void test_round_trip() {
  QpProblem p = random_problem(7, 5, 3);
  p.lb(2) = -std::numeric_limits<double>::infinity();
  p.ubA(4) = 1e30;  // beyond ±1e20 means "no bound"; written as 1e20
  const std::string path = temp_path("rt.qp");
  CHECK(cotrack::write_qp_file(path, p).ok());
  QpProblem q;
  const auto r = cotrack::read_qp_file(path, q);
  CHECK(r.ok());
  CHECK(q.num_variables() == 7 && q.num_constraints() == 5);
  CHECK(q.H == p.H);
  CHECK(q.g == p.g);
  CHECK(q.A == p.A);
  CHECK(q.ub == p.ub);
  CHECK(q.lbA == p.lbA);
  CHECK(q.lb(2) == -1e20);
  CHECK(q.ubA(4) == 1e20);
  CHECK(q.lb(0) == -1.0);
  // byte layout: n, m, H row-major, g, A row-major, lb, ub, lbA, ubA
  std::vector<unsigned char> expected;
  put_i32(expected, 7);
  put_i32(expected, 5);
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j) put_f64(expected, p.H(i, j));
  for (int i = 0; i < 7; ++i) put_f64(expected, p.g(i));
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 7; ++j) put_f64(expected, p.A(i, j));
  for (int i = 0; i < 7; ++i) put_f64(expected, i == 2 ? -1e20 : p.lb(i));
  for (int i = 0; i < 7; ++i) put_f64(expected, p.ub(i));
  for (int i = 0; i < 5; ++i) put_f64(expected, p.lbA(i));
  for (int i = 0; i < 5; ++i) put_f64(expected, i == 4 ? 1e20 : p.ubA(i));
  CHECK(read_bytes(path) == expected);
  // and a hand-written file reads back
  write_bytes(path, expected);
  QpProblem h;
  CHECK(cotrack::read_qp_file(path, h).ok());
  CHECK(h.A == p.A);
  // no general rows
  QpProblem box = random_problem(4, 0, 9);
  CHECK(cotrack::write_qp_file(path, box).ok());
  QpProblem b2;
  CHECK(cotrack::read_qp_file(path, b2).ok());
  CHECK(b2.num_constraints() == 0 && b2.H == box.H);
  std::remove(path.c_str());
}

void test_bad_files() {
  QpProblem keep = random_problem(3, 2, 1);
  const QpProblem before = keep;
  const std::string path = temp_path("bad.qp");
  auto expect_error = [&](const char* what, const char* fragment) {
    const auto r = cotrack::read_qp_file(path, keep);
    CHECK(!r.ok());
    CHECK(r.error.find(fragment) != std::string::npos);
    if (r.error.find(fragment) == std::string::npos) std::printf("%s: unexpected message '%s'\n", what, r.error.c_str());
    CHECK(keep.H == before.H);  // untouched on failure
  };
  std::remove(path.c_str());
  expect_error("missing", "cannot open");
  write_bytes(path, {1, 0, 0});
  expect_error("short header", "header");
  std::vector<unsigned char> b;
  put_i32(b, -3);
  put_i32(b, 2);
  write_bytes(path, b);
  expect_error("negative n", "implausible");
  b.clear();
  put_i32(b, 3);
  put_i32(b, 2);
  for (int i = 0; i < 10; ++i) put_f64(b, 1.0);
  write_bytes(path, b);
  expect_error("truncated", "truncated");
  // a header that claims far more than the file holds (n = 65536: 32 GiB of
  // doubles with m = 0, 64 GiB with m = 65536, beyond a test machine's memory,
  // so that sizing a buffer from the claim throws) is reported as truncated
  // from the bytes present
  for (const std::int32_t claimed_m : {0, 65536}) {
    b.clear();
    put_i32(b, 65536);
    put_i32(b, claimed_m);
    put_f64(b, 1.0);
    write_bytes(path, b);
    bool threw = false;
    try {
      expect_error("header claims too much", "found 16");
    } catch (const std::exception& e) {
      threw = true;
      std::printf("read_qp_file threw on a header claiming more than the file holds: %s\n", e.what());
    }
    CHECK(!threw);
  }
  // a complete file plus trailing junk
  CHECK(cotrack::write_qp_file(path, before).ok());
  std::vector<unsigned char> full = read_bytes(path);
  full.push_back(0);
  write_bytes(path, full);
  expect_error("trailing", "trailing");
  // NaN in g, asymmetric H
  QpProblem nan = before;
  nan.g(1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(cotrack::write_qp_file(path, nan).ok());
  expect_error("nan", "NaN");
  QpProblem asym = before;
  asym.H(0, 1) += 1.0;
  CHECK(cotrack::write_qp_file(path, asym).ok());
  expect_error("asymmetric", "symmetric");
  // inconsistent sizes are refused on write
  QpProblem wrong = before;
  wrong.lbA.resize(5);
  CHECK(!cotrack::write_qp_file(path, wrong).ok());
  CHECK(!cotrack::write_qp_file("/nonexistent-dir/x.qp", before).ok());
  std::remove(path.c_str());
}

void test_reference_files() {
  std::string file = __FILE__;
  const std::string dir = file.substr(0, file.find_last_of('/')) + "/data/qp/";
  struct stat st;
  CHECK(stat(dir.c_str(), &st) == 0);  // kept in the repository: missing files are a failure, not a skip
  const char* names[] = {"quad_nu4.qp", "quad_nu8.qp", "di_nu4.qp", "di_nu8.qp"};
  const int sizes[] = {80, 160, 80, 160};
  for (int i = 0; i < 4; ++i) {
    QpProblem p;
    const auto r = cotrack::read_qp_file(dir + names[i], p);
    CHECK(r.ok());
    CHECK(p.num_variables() == sizes[i] && p.num_constraints() == sizes[i]);
    CHECK((p.H - p.H.transpose()).cwiseAbs().maxCoeff() == 0.0);
    CHECK((p.lb.array() < p.ub.array()).all());
    // writing it back gives the identical bytes
    const std::string path = temp_path("ref.qp");
    CHECK(cotrack::write_qp_file(path, p).ok());
    CHECK(read_bytes(path) == read_bytes(dir + names[i]));
    std::remove(path.c_str());
  }
}

}  // namespace

int main() {
  test_round_trip();
  test_bad_files();
  test_reference_files();
  return cotrack_test::report("qp_io");
}
