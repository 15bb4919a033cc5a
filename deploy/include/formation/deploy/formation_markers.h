// What rviz draws of the formation, as plain data: per robot its body, heading and hand point,
// its slot p_i^d, its consensus estimate of the formation centre and a fading trail of its hand
// point. formation_viz_node turns each Marker into a visualization_msgs/Marker; the geometry is
// here, ROS-free, so it is unit-tested without a master. C++17-clean (the ROS node includes it).
#pragma once

#include <cstddef>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "formation/deploy/formation_layout.h"
#include "formation/deploy/robot_controller.h"

namespace formation::deploy {

struct MarkerColor {
  float r = 0.0F, g = 0.0F, b = 0.0F, a = 1.0F;
};

struct MarkerPoint {
  double x = 0.0, y = 0.0, z = 0.0;  // m, in the markers' frame (the shared world frame)
};

// The visualization_msgs/Marker types used, with that message's meaning of position and scale.
enum class MarkerShape {
  arrow,       // from `position` along `yaw`; scale: length, shaft diameter, head diameter
  cylinder,    // centred on `position`; scale: diameter x, diameter y, height
  sphere,      // centred on `position`; scale: diameters
  line_strip,  // through `points`, one colour per point; scale.x: line width
};

// Marker namespaces: rviz shows or hides each on its own. A robot's markers carry id = its
// 0-based index in every namespace.
inline constexpr const char* kBodyNamespace = "body";
inline constexpr const char* kHeadingNamespace = "heading";  // axle centre to hand point
inline constexpr const char* kHandNamespace = "hand";
inline constexpr const char* kSlotNamespace = "slot";
inline constexpr const char* kEstimateNamespace = "estimate";
inline constexpr const char* kTrailNamespace = "trail";

struct Marker {
  std::string ns;
  int id = 0;
  MarkerShape shape = MarkerShape::sphere;
  MarkerPoint position;
  double yaw = 0.0;  // rad
  MarkerPoint scale;
  MarkerColor color;
  std::vector<MarkerPoint> points;  // line_strip only
  std::vector<MarkerColor> colors;  // line_strip only: one per point
};

struct MarkerStyle {
  std::size_t trail_length = 300;  // points kept per robot (the oldest is dropped)
  double trail_spacing = 0.02;     // m: a hand point joins the trail once this far from the last
  double body_diameter = 0.45;     // m (a Pioneer 3DX is 0.45 x 0.38 m)
  double body_height = 0.25;       // m
};

// A robot's hand-point path, oldest point first.
struct HandTrail {
  std::deque<MarkerPoint> points;
};

// What the viewer currently knows of one robot: each part is absent until its topic has been
// heard (and again once it is stale).
struct RobotView {
  std::optional<Pose2D> pose;                 // axle pose, world frame (odometry)
  std::optional<ReferenceEstimate> estimate;  // from its formation/state broadcast
};

// The hand point h = p + d (cos θ, sin θ) of `pose`, by the model's formula (robot_model.h).
MarkerPoint hand_point(const Pose2D& pose, double hand_offset);
// The slot p_i^d = (x_c, y_c) + R(θ_c) f_i robot i aims at by its own estimate, by the model's
// formula (robot_model.h, desired_position): what its controller computes.
MarkerPoint slot_position(const ReferenceEstimate& estimate, const SlotOffset& offset);

// Appends the hand point of `pose` unless it lies within style.trail_spacing of the newest point;
// keeps at most style.trail_length points.
void extend_trail(HandTrail& trail, const Pose2D& pose, double hand_offset,
                  const MarkerStyle& style);

// Robot i's colour (the palette of tools/plot_run.py, so rviz and the figures agree).
MarkerColor robot_color(int robot);

// Every marker for the robots' current views (robots.size() == trails.size() ==
// layout.robots): body, heading and hand need a pose, slot and estimate an estimate, the trail
// two points. The trail fades: point k of n has alpha (k + 1) / n.
std::vector<Marker> formation_markers(const FormationLayout& layout,
                                      const std::vector<RobotView>& robots,
                                      const std::vector<HandTrail>& trails,
                                      const MarkerStyle& style);

}  // namespace formation::deploy
