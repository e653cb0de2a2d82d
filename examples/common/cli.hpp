#pragma once
// Command line, output folder, statistics and the summary line shared by the
// example programs (docs/decisions.md "Contracts": --out DIR, CSV files with a header
// row, one final line "summary: key=value ...").

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "experiment.hpp"

namespace cotrack_examples {

/// Options every example understands, plus its own `--name value` extras.
struct Options {
  std::string out = "out";  ///< --out DIR: where CSVs go (created if missing)
  unsigned long long seed = 1;  ///< --seed S: changes every random stream
  bool short_run = false;   ///< --short: a few seconds of simulated time (CTest)
  bool check = false;       ///< --check: exit 1 unless the qualitative claim holds
  PlantKind plant = PlantKind::Cvode;  ///< --plant cvode|rk4
  std::map<std::string, std::string> extra;  ///< any other --name value

  /// Extra numeric option, or `fallback` when absent.
  double number(const std::string& name, double fallback) const {
    const auto it = extra.find(name);
    return it == extra.end() ? fallback : std::strtod(it->second.c_str(), nullptr);
  }
  /// Path of a file inside the output folder.
  std::string path(const std::string& file) const { return (std::filesystem::path(out) / file).string(); }
};

/// Parses argv; prints usage and exits on --help or a malformed option.
/// `extras` lists the example's own options with a one-line description.
inline Options parse_options(int argc, char** argv, const char* what,
                             const std::vector<std::pair<std::string, std::string>>& extras = {}) {
  Options o;
  auto usage = [&](int code) {
    std::printf("%s\n\nusage: %s [--out DIR] [--seed S] [--short] [--check] [--plant cvode|rk4]", what, argv[0]);
    for (const auto& e : extras) std::printf(" [--%s V]", e.first.c_str());
    std::printf("\n  --out DIR      output folder for CSV files (default out/)\n"
                "  --seed S       random seed (default 1)\n"
                "  --short        shortened run (a few seconds of simulated time)\n"
                "  --check        exit with status 1 unless the expected qualitative result holds\n"
                "  --plant P      plant integrator: cvode (default, needs SUNDIALS) or rk4\n");
    for (const auto& e : extras) std::printf("  --%-12s %s\n", e.first.c_str(), e.second.c_str());
    std::exit(code);
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(2);
      return argv[++i];
    };
    if (a == "--help" || a == "-h") usage(0);
    else if (a == "--out") o.out = value();
    else if (a == "--seed") o.seed = std::strtoull(value().c_str(), nullptr, 10);
    else if (a == "--short") o.short_run = true;
    else if (a == "--check") o.check = true;
    else if (a == "--plant") {
      const std::string p = value();
      if (p == "cvode") o.plant = PlantKind::Cvode;
      else if (p == "rk4") o.plant = PlantKind::Rk4;
      else usage(2);
    } else if (a.rfind("--", 0) == 0 &&
               std::any_of(extras.begin(), extras.end(), [&](const auto& e) { return "--" + e.first == a; })) {
      o.extra[a.substr(2)] = value();
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      usage(2);
    }
  }
  std::filesystem::create_directories(o.out);
  return o;
}

/// Mean of a sample (0 for an empty one).
inline double mean(const std::vector<double>& v) {
  if (v.empty()) return 0;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

/// Sample standard deviation (0 below two values).
inline double stddev(const std::vector<double>& v) {
  if (v.size() < 2) return 0;
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

/// The q-quantile (0..1) by linear interpolation between order statistics.
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

/// Accumulates `key=value` pairs and the outcome of --check.
class Summary {
 public:
  /// Adds key=value (printed with %.6g, integers exactly).
  void add(const std::string& key, double value) {
    char buf[64];
    if (value == std::floor(value) && std::abs(value) < 1e15) std::snprintf(buf, sizeof buf, "%.0f", value);
    else std::snprintf(buf, sizeof buf, "%.6g", value);
    pairs_.emplace_back(key, buf);
  }
  /// Records a qualitative claim; a failed one is printed and fails --check.
  void expect(bool holds, const std::string& claim) {
    if (!holds) {
      failures_.push_back(claim);
      std::printf("CHECK FAILED: %s\n", claim.c_str());
    } else {
      std::printf("check ok: %s\n", claim.c_str());
    }
  }
  /// Prints the summary line (last line of output) and returns the exit code.
  int finish(const Options& o) const {
    std::printf("summary:");
    for (const auto& [k, v] : pairs_) std::printf(" %s=%s", k.c_str(), v.c_str());
    std::printf("\n");
    std::fflush(stdout);
    return (o.check && !failures_.empty()) ? 1 : 0;
  }

 private:
  std::vector<std::pair<std::string, std::string>> pairs_;
  std::vector<std::string> failures_;
};

}  // namespace cotrack_examples
