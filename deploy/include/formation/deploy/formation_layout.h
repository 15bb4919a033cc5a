// The formation's geometry as an actor checkpoint stores it: the robot count, the hand-point
// offset d and the slot offsets f_i. What a viewer needs to draw the formation the deploy nodes
// drive, without loading the actors. C++17-clean (the ROS nodes include it).
#pragma once

#include <string>
#include <vector>

namespace formation::deploy {

struct SlotOffset {
  double x = 0.0, y = 0.0;  // m, f_i in the formation's frame
};

struct FormationLayout {
  int robots = 0;
  double hand_offset = 0.0;         // m, d
  std::vector<SlotOffset> offsets;  // one per robot
};

// Reads and validates actor.bin's environment section (formation_params_from_export, the one the
// controller runs). Throws with one line naming the file and what is wrong.
FormationLayout load_formation_layout(const std::string& checkpoint);

}  // namespace formation::deploy
