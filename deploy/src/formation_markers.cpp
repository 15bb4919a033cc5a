#include "formation/deploy/formation_markers.h"

#include <cmath>
#include <stdexcept>

#include "formation/core/fastmath.h"
#include "formation/envs/robot_model.h"

namespace formation::deploy {
namespace {

// Angles from outside (odometry, a broadcast) reduced in double before the float model, as
// RobotController does: sincos is exact only within a few turns.
float model_angle(double theta) { return static_cast<float>(std::remainder(theta, 2.0 * M_PI)); }

MarkerColor with_alpha(MarkerColor c, float a) {
  c.a = a;
  return c;
}

Marker make(const char* ns, int id, MarkerShape shape, MarkerPoint position, double yaw,
            MarkerPoint scale, MarkerColor color) {
  Marker m;
  m.ns = ns;
  m.id = id;
  m.shape = shape;
  m.position = position;
  m.yaw = yaw;
  m.scale = scale;
  m.color = color;
  return m;
}

}  // namespace

MarkerPoint hand_point(const Pose2D& pose, double hand_offset) {
  const fastmath::SinCos r = fastmath::sincos(model_angle(pose.theta));
  const envs::Vec2 h = envs::hand_point(static_cast<float>(pose.x), static_cast<float>(pose.y),
                                        r.cos, r.sin, static_cast<float>(hand_offset));
  return {h.x, h.y, 0.0};
}

MarkerPoint slot_position(const ReferenceEstimate& estimate, const SlotOffset& offset) {
  const envs::Vec2 p = envs::desired_position(
      {static_cast<float>(estimate.x), static_cast<float>(estimate.y), model_angle(estimate.theta)},
      {static_cast<float>(offset.x), static_cast<float>(offset.y)});
  return {p.x, p.y, 0.0};
}

void extend_trail(HandTrail& trail, const Pose2D& pose, double hand_offset,
                  const MarkerStyle& style) {
  if (!std::isfinite(pose.x) || !std::isfinite(pose.y) || !std::isfinite(pose.theta)) return;
  const MarkerPoint h = hand_point(pose, hand_offset);
  if (!trail.points.empty()) {
    const MarkerPoint& last = trail.points.back();
    if (std::hypot(h.x - last.x, h.y - last.y) < style.trail_spacing) return;
  }
  trail.points.push_back(h);
  while (trail.points.size() > style.trail_length) trail.points.pop_front();
}

MarkerColor robot_color(int robot) {
  // matplotlib's tab10, in the order of plot_run.py's COLORS.
  static constexpr MarkerColor palette[] = {
      {0.122F, 0.467F, 0.706F, 1.0F}, {1.000F, 0.498F, 0.055F, 1.0F},
      {0.173F, 0.627F, 0.173F, 1.0F}, {0.839F, 0.153F, 0.157F, 1.0F},
      {0.580F, 0.404F, 0.741F, 1.0F}, {0.549F, 0.337F, 0.294F, 1.0F},
      {0.890F, 0.467F, 0.761F, 1.0F}, {0.498F, 0.498F, 0.498F, 1.0F}};
  constexpr int size = static_cast<int>(sizeof(palette) / sizeof(palette[0]));
  return palette[((robot % size) + size) % size];
}

std::vector<Marker> formation_markers(const FormationLayout& layout,
                                      const std::vector<RobotView>& robots,
                                      const std::vector<HandTrail>& trails,
                                      const MarkerStyle& style) {
  const auto n = static_cast<std::size_t>(layout.robots);
  if (robots.size() != n || trails.size() != n || layout.offsets.size() != n) {
    throw std::invalid_argument("formation_markers: " + std::to_string(robots.size()) +
                                " robot views, " + std::to_string(trails.size()) + " trails and " +
                                std::to_string(layout.offsets.size()) + " offsets for " +
                                std::to_string(layout.robots) + " robots");
  }
  const double top = style.body_height;
  std::vector<Marker> out;
  for (int i = 0; i < layout.robots; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const MarkerColor c = robot_color(i);
    if (robots[k].pose) {
      const Pose2D& p = *robots[k].pose;
      const double d = style.body_diameter;
      out.push_back(make(kBodyNamespace, i, MarkerShape::cylinder, {p.x, p.y, 0.5 * top}, p.theta,
                         {d, d, top}, with_alpha(c, 0.8F)));
      out.push_back(make(kHeadingNamespace, i, MarkerShape::arrow, {p.x, p.y, top}, p.theta,
                         {layout.hand_offset, 0.04, 0.08}, c));
      MarkerPoint h = hand_point(p, layout.hand_offset);
      h.z = top;
      out.push_back(make(kHandNamespace, i, MarkerShape::sphere, h, 0.0, {0.12, 0.12, 0.12}, c));
    }
    if (robots[k].estimate) {
      const ReferenceEstimate& e = *robots[k].estimate;
      const MarkerPoint slot = slot_position(e, layout.offsets[k]);
      out.push_back(make(kSlotNamespace, i, MarkerShape::cylinder, {slot.x, slot.y, 0.005}, 0.0,
                         {0.3, 0.3, 0.01}, with_alpha(c, 0.4F)));
      out.push_back(make(kEstimateNamespace, i, MarkerShape::arrow, {e.x, e.y, 0.02}, e.theta,
                         {0.4, 0.03, 0.06}, with_alpha(c, 0.6F)));
    }
    const std::deque<MarkerPoint>& trail = trails[k].points;
    if (trail.size() >= 2) {
      Marker m = make(kTrailNamespace, i, MarkerShape::line_strip, {}, 0.0, {0.03, 0.0, 0.0}, c);
      const float count = static_cast<float>(trail.size());
      for (std::size_t j = 0; j < trail.size(); ++j) {
        m.points.push_back({trail[j].x, trail[j].y, 0.01});
        m.colors.push_back(with_alpha(c, static_cast<float>(j + 1) / count));
      }
      out.push_back(std::move(m));
    }
  }
  return out;
}

}  // namespace formation::deploy
