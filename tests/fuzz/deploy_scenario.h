// The input format of the deploy messages target (fuzz_deploy_messages.cpp): a scenario of
// messages arriving at one robot's node and control ticks, one operation after another until
// the input ends. Every operation starts with a byte whose value modulo 4 is its kind:
//   state     topic byte (robot index modulo the fleet size), length byte (modulo 10), then
//             that many values: a formation/state message on that robot's topic
//   odometry  x, y, qx, qy, qz, qw, stamp (7 values), a frame byte: modulo 4, 0 "odom" (the
//             node's ~odom_frame), 1 "", 2 "map", 3 a name of (next byte modulo 8) raw bytes
//   wait      byte b: the clock moves on b * 5 ms
//   tick      one control tick
// A value is one byte below 32, an index into value_table (the layout version, robot indices,
// slots, the edges of float and double range, NaN, infinities), or any other byte followed by
// the value's 8 raw bytes. A fuzzer finds the few exact values a message needs in the table; a
// plain byte mutation of a double rarely lands on 1.0. A missing byte reads as 0.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace formation::fuzz {

enum class ScenarioOp : std::uint8_t { state = 0, odometry = 1, wait = 2, tick = 3 };

inline constexpr double nan_value = std::numeric_limits<double>::quiet_NaN();
inline constexpr double inf_value = std::numeric_limits<double>::infinity();
// 3.5e38 is a finite double beyond float's range.
inline constexpr double value_table[] = {0.0,       1.0,       2.0,        3.0,   4.0,    -1.0,
                                         0.5,       -0.5,      1.5,        -1.5,  M_PI,   -M_PI,
                                         100.0,     -0.0,      1e-300,     1e300, -1e300, 3.5e38,
                                         nan_value, inf_value, -inf_value, 1e308, 5e-324, 0.1};
inline constexpr std::size_t value_table_size = sizeof value_table / sizeof value_table[0];
inline constexpr std::uint8_t raw_value_byte = 0xFF;

class ScenarioReader {
 public:
  ScenarioReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool done() const { return pos_ >= size_; }
  std::uint8_t byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  double value() {
    const std::uint8_t b = byte();
    if (b < 32) return value_table[b % value_table_size];
    unsigned char raw[8] = {};
    for (unsigned char& c : raw) c = byte();
    double x = 0.0;
    std::memcpy(&x, raw, sizeof x);
    return x;
  }
  std::string name(std::size_t length) {
    std::string s;
    for (std::size_t i = 0; i < length; ++i) s.push_back(static_cast<char>(byte()));
    return s;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

// Builds scenarios (the seeds of tests/fuzz/make_seeds.cpp).
class ScenarioWriter {
 public:
  void op(ScenarioOp kind) { bytes_.push_back(static_cast<std::uint8_t>(kind)); }
  void byte(std::uint8_t b) { bytes_.push_back(b); }
  void value(double x) {
    for (std::size_t i = 0; i < value_table_size; ++i) {
      if (std::memcmp(&value_table[i], &x, sizeof x) == 0) {
        bytes_.push_back(static_cast<std::uint8_t>(i));
        return;
      }
    }
    bytes_.push_back(raw_value_byte);
    unsigned char raw[8];
    std::memcpy(raw, &x, sizeof x);
    bytes_.insert(bytes_.end(), raw, raw + 8);
  }
  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

}  // namespace formation::fuzz
