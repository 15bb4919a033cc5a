// A double as a JSON number with `digits` significant digits. JSON has no NaN or infinity, so a
// non-finite value (a diverged run's figure) is written as null.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

namespace formation::trainer {

inline std::string json_number(double v, int digits = 6) {
  if (!std::isfinite(v)) return "null";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*g", digits, v);
  return buffer;
}

}  // namespace formation::trainer
