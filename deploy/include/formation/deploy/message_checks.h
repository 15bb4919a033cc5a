// What a deploy node checks in every message it receives before any of it reaches the controller:
// the robot's odometry (frame, stamp, finite and plausible position, unit quaternion) and a peer's
// formation/state (length, layout version, robot index, finite and plausible values). A message
// that fails is refused whole, and the node tells the controller so (it then forces zero; see
// RobotController::on_rejected_pose). ROS-free: the node copies the fields it reads into plain
// structs. C++17-clean (the ROS node includes it).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "formation/deploy/robot_controller.h"

namespace formation::deploy {

// formation/state, a std_msgs/Float64MultiArray with layout.dim empty and data =
// [layout version, robot (1-based), x, y, θ (world frame), x_c, y_c, θ_c (reference estimate)].
inline constexpr std::size_t kFormationStateSize = 8;
inline constexpr double kFormationStateVersion = 1.0;

enum class MessageFault : std::uint8_t {
  none = 0,
  wrong_frame,      // odometry header.frame_id is not the node's ~odom_frame
  stamp_not_newer,  // odometry stamp at or before the last accepted one (out of order, repeated)
  stamp_ahead,      // odometry stamp ahead of this node's clock by more than the tolerance
  stamp_stale,      // odometry stamp older than the pose timeout when it arrived
  non_finite,       // a NaN or infinite position, orientation or state value
  bad_quaternion,   // the orientation is not a unit quaternion
  out_of_range,     // |x| or |y| of a position or reference estimate beyond max_position
  wrong_length,     // formation/state with another number of values than 8
  wrong_version,    // formation/state layout version is not 1
  wrong_robot,      // formation/state robot index is not the robot whose topic it came on
};

const char* to_string(MessageFault fault);

struct MessageLimits {
  std::string odom_frame;          // required odometry frame_id; empty: any
  double stamp_tolerance_s = 0.1;  // s, how far an odometry stamp may lead this node's clock
  double max_stamp_age_s = 0.5;    // s, an odometry message older than this on arrival is stale
  double max_position = 1000.0;    // m, bound on |x| and |y| (odometry, a peer's pose and estimate)
};

// Throws std::invalid_argument naming the field, its value and the valid range.
void validate(const MessageLimits& limits);

// The fields of a nav_msgs/Odometry the node uses.
struct OdometryFields {
  std::string_view frame_id;
  std::int64_t stamp_ns = 0;                      // header.stamp
  double x = 0.0, y = 0.0, z = 0.0;               // pose.pose.position, m
  double qx = 0.0, qy = 0.0, qz = 0.0, qw = 1.0;  // pose.pose.orientation
};

// The newest odometry stamp accepted so far.
struct StampHistory {
  bool any = false;
  std::int64_t newest_ns = 0;
};

// The fault of odometry `m` that arrived when this node's ROS clock read `clock_ns`, or none.
// An accepted message's stamp becomes `history`'s newest; a refused one changes nothing, so a
// stamp far in the future cannot shut out the good messages after it.
MessageFault check_odometry(const OdometryFields& m, std::int64_t clock_ns,
                            const MessageLimits& limits, StampHistory& history);

// Yaw (rad) of the unit quaternion (qx, qy, qz, qw); the deploy and viz nodes' one formula.
double yaw_of(double qx, double qy, double qz, double qw);
// Yaw (rad) of the orientation of odometry that passed check_odometry.
double yaw_of(const OdometryFields& m);

struct PeerState {
  Pose2D pose;
  ReferenceEstimate estimate;
};

// Decodes the formation/state `data[0..size)` that arrived on robot `peer`'s topic (0-based).
// Returns its fault, or none and the decoded state in `out` (untouched on a fault). Headings may
// be any finite angle (the controller reduces them).
MessageFault decode_formation_state(const double* data, std::size_t size, int peer,
                                    const MessageLimits& limits, PeerState& out);

// The formation/state robot `robot` (0-based) broadcasts.
std::array<double, kFormationStateSize> encode_formation_state(int robot, const Pose2D& pose,
                                                               const ReferenceEstimate& estimate);

}  // namespace formation::deploy
