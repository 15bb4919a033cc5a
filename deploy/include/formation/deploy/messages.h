// The deploy node's messages as plain values, decoded and checked without ROS: the
// formation/state broadcast of every robot and the odometry it drives with. The node copies the
// ROS message fields in and out; everything that decides what a message means lives here, where
// the tests and fuzz targets reach it.
//
// C++17-clean: the ROS node includes it.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "formation/deploy/robot_controller.h"

namespace formation::deploy {

// formation/state (std_msgs/Float64MultiArray: data, 8 doubles, layout.dim empty):
//   [0] layout version (1)  [1] robot (1-based)  [2..4] x, y, θ of the robot in the world frame
//   [5..7] the robot's consensus estimate of the reference: x_c, y_c, θ_c
inline constexpr double state_layout_version = 1.0;
inline constexpr std::size_t state_message_size = 8;

struct PeerState {
  Pose2D pose;
  ReferenceEstimate estimate;
};

// Writes robot `robot`'s (0-based) broadcast into `data` (resized to state_message_size).
void write_state(std::vector<double>& data, int robot, const Pose2D& pose,
                 const ReferenceEstimate& estimate);
// The broadcast of robot `robot` (0-based: the robot whose topic it came on), or nullopt when
// the message is not one: a length other than 8, another layout version, another robot index.
// Non-finite poses and estimates pass: RobotController::on_peer turns them into a zero command.
std::optional<PeerState> read_state(const std::vector<double>& data, int robot);

// nav_msgs/Odometry, the fields the node uses.
struct OdometryMessage {
  double x = 0.0, y = 0.0;                        // pose.pose.position (m, odometry frame)
  double qx = 0.0, qy = 0.0, qz = 0.0, qw = 1.0;  // pose.pose.orientation
  // header.stamp (s): carried for checks of the sender's clock; the gate times a pose by its
  // arrival (the now_s of RobotController::on_own_pose), which a wrong clock cannot move.
  double stamp_s = 0.0;
  std::string frame_id;  // header.frame_id
};

// How the robot's odometry maps into the shared world frame.
struct OdometryFrame {
  std::string frame_id;  // the frame_id odometry must carry; empty: any
  Pose2D origin;         // pose of the odometry frame's origin in the world frame
};

// Yaw of a quaternion (rad, in [-π, π]; non-finite for a non-finite quaternion).
double yaw_of(double qx, double qy, double qz, double qw);

// The robot's pose in the world frame, its heading wrapped to [-π, π]; nullopt when the message
// carries another frame_id than frame.frame_id. A message with a non-finite position or
// quaternion field yields a NaN heading (RobotController::on_own_pose turns it into a zero
// command), never a finite guess.
std::optional<Pose2D> odometry_pose(const OdometryMessage& message, const OdometryFrame& frame);

}  // namespace formation::deploy
