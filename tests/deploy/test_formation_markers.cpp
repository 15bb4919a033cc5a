// The rviz markers' geometry (formation_markers.h) and the layout they take from a checkpoint
// (formation_layout.h): positions against hand-computed values, which parts need which data, the
// trail's spacing, bound and fading.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>

#include "formation/deploy/formation_layout.h"
#include "formation/deploy/formation_markers.h"
#include "test_actor.h"

namespace fd = formation::deploy;
namespace fe = formation::envs;

namespace {

constexpr double kFloatTolerance = 1e-5;  // the model's float formulas at metre scale

std::string error_of(const std::string& checkpoint) {
  try {
    fd::load_formation_layout(checkpoint);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

fd::FormationLayout two_robots() {
  fd::FormationLayout layout;
  layout.robots = 2;
  layout.hand_offset = 0.5;
  layout.offsets = {{1.5, 0.5}, {-1.0, 0.0}};
  return layout;
}

std::map<std::string, const fd::Marker*> by_namespace(const std::vector<fd::Marker>& markers,
                                                      int robot) {
  std::map<std::string, const fd::Marker*> out;
  for (const fd::Marker& m : markers) {
    if (m.id == robot) out[m.ns] = &m;
  }
  return out;
}

}  // namespace

TEST(FormationLayout, ReadsRobotsHandOffsetAndOffsetsFromTheCheckpoint) {
  fe::FormationParams params;
  params.num_robots = 3;
  params.hand_offset = 0.45F;
  params.offsets = {{2.0F, 0.0F}, {-1.0F, 1.5F}, {-1.0F, -1.5F}};
  const auto file = fd::testing::temp_path("layout3.bin");
  formation::save_actor_export(file, fd::testing::random_actor_export(params, 3));
  const fd::FormationLayout layout = fd::load_formation_layout(file.string());
  std::filesystem::remove(file);
  EXPECT_EQ(layout.robots, 3);
  EXPECT_EQ(layout.hand_offset, static_cast<double>(0.45F));
  ASSERT_EQ(layout.offsets.size(), 3U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(layout.offsets[i].x, static_cast<double>(params.offsets[i].x)) << i;
    EXPECT_EQ(layout.offsets[i].y, static_cast<double>(params.offsets[i].y)) << i;
  }
}

TEST(FormationLayout, ClearErrorsForBadCheckpoints) {
  EXPECT_NE(error_of("/nonexistent/actor.bin").find("/nonexistent/actor.bin"), std::string::npos)
      << error_of("/nonexistent/actor.bin");
  EXPECT_NE(error_of("").find("checkpoint: no file given"), std::string::npos) << error_of("");
  formation::ActorExport actors = fd::testing::random_actor_export(fe::FormationParams{}, 1);
  actors.env_params.erase("offsets");
  const auto file = fd::testing::temp_path("no_offsets.bin");
  formation::save_actor_export(file, actors);
  const std::string message = error_of(file.string());
  std::filesystem::remove(file);
  EXPECT_NE(message.find("offsets"), std::string::npos) << message;
}

TEST(FormationMarkers, HandPointAndSlotByTheModelsFormulas) {
  const fd::MarkerPoint h = fd::hand_point({1.0, 2.0, M_PI / 2}, 0.6);
  EXPECT_NEAR(h.x, 1.0, kFloatTolerance);
  EXPECT_NEAR(h.y, 2.6, kFloatTolerance);
  // Whole turns away: the same point as the wrapped heading.
  const fd::MarkerPoint turned = fd::hand_point({1.0, 2.0, M_PI / 2 + 2000.0 * M_PI}, 0.6);
  EXPECT_NEAR(turned.x, h.x, kFloatTolerance);
  EXPECT_NEAR(turned.y, h.y, kFloatTolerance);
  // p^d = c + R(θ_c) f: f = (1.5, 0.5) turned by 90° is (-0.5, 1.5).
  const fd::MarkerPoint slot = fd::slot_position({1.0, -1.0, M_PI / 2}, {1.5, 0.5});
  EXPECT_NEAR(slot.x, 0.5, kFloatTolerance);
  EXPECT_NEAR(slot.y, 0.5, kFloatTolerance);
}

TEST(FormationMarkers, EachPartWhereItsDataIs) {
  const fd::FormationLayout layout = two_robots();
  fd::MarkerStyle style;
  std::vector<fd::RobotView> views(2);
  std::vector<fd::HandTrail> trails(2);
  EXPECT_TRUE(fd::formation_markers(layout, views, trails, style).empty());

  views[0].pose = fd::Pose2D{1.0, 2.0, M_PI};
  views[1].estimate = fd::ReferenceEstimate{0.5, -0.5, 0.0};
  const std::vector<fd::Marker> markers = fd::formation_markers(layout, views, trails, style);
  ASSERT_EQ(markers.size(), 5U);
  auto first = by_namespace(markers, 0);
  ASSERT_EQ(first.size(), 3U);
  const fd::Marker& body = *first.at(fd::kBodyNamespace);
  EXPECT_EQ(body.shape, fd::MarkerShape::cylinder);
  EXPECT_EQ(body.position.x, 1.0);
  EXPECT_EQ(body.position.y, 2.0);
  EXPECT_EQ(body.yaw, M_PI);
  EXPECT_EQ(body.scale.x, style.body_diameter);
  const fd::Marker& heading = *first.at(fd::kHeadingNamespace);
  EXPECT_EQ(heading.shape, fd::MarkerShape::arrow);
  EXPECT_EQ(heading.scale.x, 0.5);  // from the axle to the hand point
  const fd::Marker& hand = *first.at(fd::kHandNamespace);
  EXPECT_NEAR(hand.position.x, 0.5, kFloatTolerance);
  EXPECT_NEAR(hand.position.y, 2.0, kFloatTolerance);

  auto second = by_namespace(markers, 1);
  ASSERT_EQ(second.size(), 2U);
  const fd::Marker& slot = *second.at(fd::kSlotNamespace);
  EXPECT_NEAR(slot.position.x, -0.5, kFloatTolerance);
  EXPECT_NEAR(slot.position.y, -0.5, kFloatTolerance);
  const fd::Marker& estimate = *second.at(fd::kEstimateNamespace);
  EXPECT_EQ(estimate.position.x, 0.5);
  EXPECT_EQ(estimate.position.y, -0.5);
  EXPECT_EQ(estimate.yaw, 0.0);
  // Robots keep their colours in every namespace, and differ from each other.
  EXPECT_EQ(body.color.r, fd::robot_color(0).r);
  EXPECT_EQ(slot.color.g, fd::robot_color(1).g);
  EXPECT_NE(fd::robot_color(0).r, fd::robot_color(1).r);
}

TEST(FormationMarkers, TrailKeepsItsSpacingAndBoundAndFades) {
  const fd::FormationLayout layout = two_robots();
  fd::MarkerStyle style;
  style.trail_length = 5;
  style.trail_spacing = 0.1;
  fd::HandTrail trail;
  fd::extend_trail(trail, {0.0, 0.0, 0.0}, layout.hand_offset, style);
  fd::extend_trail(trail, {0.05, 0.0, 0.0}, layout.hand_offset, style);  // closer than 0.1 m
  ASSERT_EQ(trail.points.size(), 1U);
  EXPECT_NEAR(trail.points[0].x, 0.5, kFloatTolerance);
  fd::extend_trail(trail, {0.0, 0.0, std::nan("")}, layout.hand_offset, style);
  EXPECT_EQ(trail.points.size(), 1U);
  for (int k = 1; k <= 9; ++k)
    fd::extend_trail(trail, {0.2 * k, 0.0, 0.0}, layout.hand_offset, style);
  ASSERT_EQ(trail.points.size(), 5U);
  EXPECT_NEAR(trail.points.front().x, 0.5 + 0.2 * 5, kFloatTolerance);  // the oldest were dropped
  EXPECT_NEAR(trail.points.back().x, 0.5 + 0.2 * 9, kFloatTolerance);

  std::vector<fd::RobotView> views(2);
  std::vector<fd::HandTrail> trails(2);
  trails[1] = trail;
  const std::vector<fd::Marker> markers = fd::formation_markers(layout, views, trails, style);
  ASSERT_EQ(markers.size(), 1U);
  const fd::Marker& line = markers[0];
  EXPECT_EQ(line.ns, fd::kTrailNamespace);
  EXPECT_EQ(line.id, 1);
  EXPECT_EQ(line.shape, fd::MarkerShape::line_strip);
  ASSERT_EQ(line.points.size(), 5U);
  ASSERT_EQ(line.colors.size(), 5U);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(line.points[k].x, trail.points[k].x) << k;
    EXPECT_FLOAT_EQ(line.colors[k].a, static_cast<float>(k + 1) / 5.0F) << k;
  }

  trails[1].points.resize(1);  // a single point is no line
  EXPECT_TRUE(fd::formation_markers(layout, views, trails, style).empty());
}

TEST(FormationMarkers, RefusesViewsOfAnotherFleetSize) {
  const fd::FormationLayout layout = two_robots();
  std::vector<fd::RobotView> views(3);
  std::vector<fd::HandTrail> trails(2);
  try {
    fd::formation_markers(layout, views, trails, fd::MarkerStyle{});
    FAIL() << "no error for 3 views of 2 robots";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("3 robot views, 2 trails and 2 offsets for 2 robots"),
              std::string::npos)
        << e.what();
  }
}
