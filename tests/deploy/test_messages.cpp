// The deploy node's message decoding (formation/deploy/messages.h), ROS-free: formation/state
// accepted only with the right length, layout version and robot index, and passed on bit for
// bit; odometry mapped into the world frame, refused in another frame, and never a finite
// heading from a non-finite field. tests/fuzz/fuzz_deploy_messages.cpp checks the same rules
// on fuzzed messages.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "formation/deploy/messages.h"

namespace formation::deploy {
namespace {

constexpr double inf = std::numeric_limits<double>::infinity();
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

TEST(StateMessage, WrittenStateReadsBackOnItsRobotsTopicOnly) {
  std::vector<double> data;
  write_state(data, 2, {1.25, -2.5, 0.75}, {0.5, 0.25, -3.0});
  ASSERT_EQ(data.size(), state_message_size);
  EXPECT_EQ(data[0], state_layout_version);
  EXPECT_EQ(data[1], 3.0);  // 1-based on the wire
  const std::optional<PeerState> s = read_state(data, 2);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->pose.x, 1.25);
  EXPECT_EQ(s->pose.y, -2.5);
  EXPECT_EQ(s->pose.theta, 0.75);
  EXPECT_EQ(s->estimate.x, 0.5);
  EXPECT_EQ(s->estimate.y, 0.25);
  EXPECT_EQ(s->estimate.theta, -3.0);
  EXPECT_FALSE(read_state(data, 1).has_value());  // robot 3's message on robot 2's topic
}

TEST(StateMessage, WrongLengthVersionOrIndexIsRefused) {
  std::vector<double> good;
  write_state(good, 0, {}, {});
  ASSERT_TRUE(read_state(good, 0).has_value());
  for (std::size_t n : {0, 1, 7, 9, 16}) {
    std::vector<double> d = good;
    d.resize(n, 0.0);
    EXPECT_FALSE(read_state(d, 0).has_value()) << n << " values";
  }
  for (double version : {0.0, 2.0, 1.0000001, nan, inf}) {
    std::vector<double> d = good;
    d[0] = version;
    EXPECT_FALSE(read_state(d, 0).has_value()) << "version " << version;
  }
  for (double index : {0.0, 2.0, 1.5, nan, -1.0, 1e300}) {
    std::vector<double> d = good;
    d[1] = index;
    EXPECT_FALSE(read_state(d, 0).has_value()) << "index " << index;
  }
}

TEST(StateMessage, NonFiniteValuesPassToTheController) {
  std::vector<double> d;
  write_state(d, 1, {nan, 0.0, 0.0}, {0.0, inf, 0.0});
  const std::optional<PeerState> s = read_state(d, 1);
  ASSERT_TRUE(s.has_value());  // RobotController::on_peer turns them into a zero command
  EXPECT_TRUE(std::isnan(s->pose.x));
  EXPECT_TRUE(std::isinf(s->estimate.y));
}

TEST(Odometry, PoseGoesIntoTheWorldFrame) {
  const OdometryFrame frame{"odom", {1.0, 2.0, M_PI / 2}};
  OdometryMessage m;
  m.x = 3.0;
  m.y = 0.0;
  m.qz = std::sin(M_PI / 8);  // yaw pi/4
  m.qw = std::cos(M_PI / 8);
  m.frame_id = "odom";
  const std::optional<Pose2D> p = odometry_pose(m, frame);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x, 1.0, 1e-12);  // (3, 0) turned by pi/2 is (0, 3)
  EXPECT_NEAR(p->y, 5.0, 1e-12);
  EXPECT_NEAR(p->theta, 3 * M_PI / 4, 1e-12);
  EXPECT_NEAR(yaw_of(0.0, 0.0, std::sin(M_PI / 8), std::cos(M_PI / 8)), M_PI / 4, 1e-12);
}

TEST(Odometry, HeadingIsWrapped) {
  const OdometryFrame frame{"", {0.0, 0.0, 3.0}};
  OdometryMessage m;
  m.qz = std::sin(1.0);  // yaw 2
  m.qw = std::cos(1.0);
  const std::optional<Pose2D> p = odometry_pose(m, frame);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->theta, 5.0 - 2 * M_PI, 1e-12);
}

TEST(Odometry, AnotherFrameIsRefusedAndAnEmptyExpectedFrameAcceptsAny) {
  OdometryMessage m;
  m.frame_id = "map";
  EXPECT_FALSE(odometry_pose(m, {"odom", {}}).has_value());
  EXPECT_TRUE(odometry_pose(m, {"", {}}).has_value());
  m.frame_id = "";
  EXPECT_FALSE(odometry_pose(m, {"odom", {}}).has_value());
}

TEST(Odometry, ANonFiniteFieldNeverGivesAFiniteHeading) {
  // qw = inf with qz = 1: atan2(inf, -1) is a finite pi/2 for a message that is garbage.
  OdometryMessage m;
  m.qz = 1.0;
  m.qw = inf;
  ASSERT_TRUE(std::isfinite(yaw_of(m.qx, m.qy, m.qz, m.qw)));
  const std::optional<Pose2D> p = odometry_pose(m, {"", {}});
  ASSERT_TRUE(p.has_value());
  EXPECT_TRUE(std::isnan(p->theta));
  for (double OdometryMessage::*field :
       {&OdometryMessage::x, &OdometryMessage::y, &OdometryMessage::qx, &OdometryMessage::qy,
        &OdometryMessage::qz, &OdometryMessage::qw}) {
    for (double bad : {nan, inf, -inf}) {
      OdometryMessage q;
      q.*field = bad;
      EXPECT_TRUE(std::isnan(odometry_pose(q, {"", {}})->theta));
    }
  }
}

}  // namespace
}  // namespace formation::deploy
