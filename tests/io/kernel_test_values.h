// Inputs of the kernel equality tests: normal values with signed zeros and values near the float
// limit mixed in, so that every path meets the cases where rounding and overflow differ first.
#pragma once

#include <cstdint>
#include <vector>

#include "formation/core/rng.h"

namespace formation::testing {

inline std::vector<float> edge_case_values(std::size_t n, std::uint64_t seed, std::uint32_t index) {
  rng::Lane lane(seed, rng::Stream::test, index);
  std::vector<float> v(n);
  for (float& x : v) {
    const float u = lane.next_uniform01();
    if (u < 0.03F) {
      x = -0.0F;
    } else if (u < 0.06F) {
      x = 0.0F;
    } else if (u < 0.065F) {
      x = lane.next_uniform01() < 0.5F ? 3e38F : -3e38F;
    } else {
      x = lane.next_normal();
    }
  }
  return v;
}

}  // namespace formation::testing
