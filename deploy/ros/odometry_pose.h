// A robot's odometry as a pose in the shared world frame: `origin` is the pose of the robot's
// odometry frame in that frame (the nodes' odom_origin). C++17 (ROS translation units).
#pragma once

#include <geometry_msgs/Quaternion.h>
#include <nav_msgs/Odometry.h>

#include <cmath>

#include "formation/deploy/message_checks.h"
#include "formation/deploy/robot_controller.h"

namespace formation::deploy::odometry {

inline double yaw_of(const geometry_msgs::Quaternion& q) {
  return formation::deploy::yaw_of(q.x, q.y, q.z, q.w);
}

inline Pose2D world_pose(const nav_msgs::Odometry& msg, const Pose2D& origin) {
  const double c0 = std::cos(origin.theta), s0 = std::sin(origin.theta);
  const double x = msg.pose.pose.position.x, y = msg.pose.pose.position.y;
  const double yaw = yaw_of(msg.pose.pose.orientation);
  Pose2D world{origin.x + c0 * x - s0 * y, origin.y + s0 * x + c0 * y,
               std::remainder(origin.theta + yaw, 2.0 * M_PI)};
  if (!std::isfinite(yaw)) world.theta = yaw;  // keep the NaN: the gate must see it
  return world;
}

}  // namespace formation::deploy::odometry
