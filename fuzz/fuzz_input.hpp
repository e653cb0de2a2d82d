#pragma once
// Decodes a fuzzer's byte string into numbers for the fuzz targets, so that
// short inputs reach deep paths: most numbers are a 16-bit fraction of a
// plausible range, some are raw IEEE doubles (any bit pattern), some are the
// special values that break arithmetic. Reads past the end give zeros, so every
// byte string decodes.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

namespace cotrack::fuzz {

/// A cursor over the fuzzer's bytes.
class FuzzInput {
 public:
  FuzzInput(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  /// The next byte, 0 past the end.
  std::uint8_t byte() { return pos_ < size_ ? data_[pos_++] : 0; }

  /// A number for a quantity whose sensible values lie in [lo, hi]. Tag byte
  /// 0-191: lo + (hi - lo)·v/65535 with the next two bytes as v; 192-239: the
  /// next eight bytes as a raw double; 240-255: one of special_values().
  double number(double lo, double hi) {
    const std::uint8_t tag = byte();
    if (tag < 192) {
      const unsigned v = byte() | (static_cast<unsigned>(byte()) << 8);
      return lo + (hi - lo) * (v / 65535.0);
    }
    if (tag < 240) {
      std::uint64_t bits = 0;
      for (int i = 0; i < 8; ++i) bits |= static_cast<std::uint64_t>(byte()) << (8 * i);
      double v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
    return special_values()[tag - 240];
  }

 private:
  static const double* special_values() {
    constexpr double inf = std::numeric_limits<double>::infinity();
    static const double values[16] = {std::numeric_limits<double>::quiet_NaN(),
                                      inf,
                                      -inf,
                                      0.0,
                                      -0.0,
                                      std::numeric_limits<double>::max(),
                                      -std::numeric_limits<double>::max(),
                                      std::numeric_limits<double>::min(),
                                      std::numeric_limits<double>::denorm_min(),
                                      1e-300,
                                      -1e-300,
                                      1e300,
                                      -1e300,
                                      1.0,
                                      -1.0,
                                      1e20};
    return values;
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

}  // namespace cotrack::fuzz
