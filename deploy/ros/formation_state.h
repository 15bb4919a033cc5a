// The formation/state broadcast (std_msgs/Float64MultiArray; layout in deploy_node.cpp's header
// comment): the deploy nodes exchange it, formation_viz draws it. C++17 (ROS translation units).
#pragma once

#include <cstddef>
#include <vector>

namespace formation::deploy::state_message {

inline constexpr double kLayoutVersion = 1.0;
inline constexpr std::size_t kSize = 8;

// True when `data` is a well-formed broadcast of robot `robot` (0-based).
inline bool is_from(const std::vector<double>& data, int robot) {
  return data.size() == kSize && data[0] == kLayoutVersion && data[1] == robot + 1;
}

}  // namespace formation::deploy::state_message
