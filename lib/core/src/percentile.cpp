#include "formation/core/percentile.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

namespace formation {

std::optional<double> percentile(std::vector<double> values, double q) {
  if (!(q >= 0.0 && q <= 1.0)) {
    throw std::invalid_argument("percentile: q = " + std::to_string(q) + " (valid: [0, 1])");
  }
  if (values.empty()) return std::nullopt;
  // NaN has no place in the order (and would break std::sort's strict weak ordering).
  if (std::any_of(values.begin(), values.end(), [](double v) { return std::isnan(v); })) {
    return std::nan("");
  }
  std::sort(values.begin(), values.end());
  const double h = static_cast<double>(values.size() - 1) * q;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  const double t = h - static_cast<double>(lo);
  const double a = values[lo];
  const double b = values[hi];
  if (t == 0.0 || a == b) return a;  // on a rank: exact, also for an infinite value
  const double d = b - a;
  return t < 0.5 ? a + d * t : b - d * (1.0 - t);
}

}  // namespace formation
