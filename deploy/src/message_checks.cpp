#include "formation/deploy/message_checks.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace formation::deploy {
namespace {

// RosAria and tf write unit quaternions to double precision; float-built ones are off by ~1e-7.
// 1 % of |q|^2 accepts every honest producer and refuses a zero or scaled quaternion, for which
// the yaw formula below (valid for unit quaternions) would be wrong.
constexpr double kQuaternionNormTolerance = 0.01;

bool within(double value, double bound) { return std::abs(value) <= bound; }

void require_range(const char* key, double value, double lo, double hi) {
  if (!std::isfinite(value) || value < lo || value > hi) {
    std::ostringstream s;
    s << "message limits: " << key << " = " << value << " is outside the valid range [" << lo
      << ", " << hi << "]";
    throw std::invalid_argument(s.str());
  }
}

}  // namespace

const char* to_string(MessageFault fault) {
  switch (fault) {
    case MessageFault::none:
      return "none";
    case MessageFault::wrong_frame:
      return "frame_id is not ~odom_frame";
    case MessageFault::stamp_not_newer:
      return "stamp not newer than the last accepted one (out of order or repeated)";
    case MessageFault::stamp_ahead:
      return "stamp ahead of this node's clock by more than ~stamp_tolerance";
    case MessageFault::stamp_stale:
      return "stamp older than ~pose_timeout on arrival";
    case MessageFault::non_finite:
      return "non-finite value";
    case MessageFault::bad_quaternion:
      return "orientation is not a unit quaternion";
    case MessageFault::out_of_range:
      return "position or estimate beyond ~max_position";
    case MessageFault::wrong_length:
      return "not 8 values";
    case MessageFault::wrong_version:
      return "layout version is not 1";
    case MessageFault::wrong_robot:
      return "robot index is not the topic's robot";
  }
  return "unknown";
}

void validate(const MessageLimits& limits) {
  require_range("stamp_tolerance_s", limits.stamp_tolerance_s, 0.0, 10.0);
  require_range("max_stamp_age_s", limits.max_stamp_age_s, 0.0, 10.0);
  require_range("max_position", limits.max_position, 1.0, 1e6);
}

MessageFault check_odometry(const OdometryFields& m, std::int64_t clock_ns,
                            const MessageLimits& limits, StampHistory& history) {
  if (!limits.odom_frame.empty() && m.frame_id != limits.odom_frame) {
    return MessageFault::wrong_frame;
  }
  if (!std::isfinite(m.x) || !std::isfinite(m.y) || !std::isfinite(m.z) || !std::isfinite(m.qx) ||
      !std::isfinite(m.qy) || !std::isfinite(m.qz) || !std::isfinite(m.qw)) {
    return MessageFault::non_finite;
  }
  const double norm2 = m.qx * m.qx + m.qy * m.qy + m.qz * m.qz + m.qw * m.qw;
  if (!(std::abs(norm2 - 1.0) <= kQuaternionNormTolerance)) return MessageFault::bad_quaternion;
  if (!within(m.x, limits.max_position) || !within(m.y, limits.max_position)) {
    return MessageFault::out_of_range;
  }
  // The windows in double (no integer overflow for any input; ~0.3 µs of rounding at today's
  // epoch), the order exactly, in integer nanoseconds.
  const double lead_s = (static_cast<double>(m.stamp_ns) - static_cast<double>(clock_ns)) * 1e-9;
  if (lead_s > limits.stamp_tolerance_s) return MessageFault::stamp_ahead;
  if (-lead_s > limits.max_stamp_age_s) return MessageFault::stamp_stale;
  if (history.any && m.stamp_ns <= history.newest_ns) return MessageFault::stamp_not_newer;
  history.any = true;
  history.newest_ns = m.stamp_ns;
  return MessageFault::none;
}

double yaw_of(double qx, double qy, double qz, double qw) {
  return std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
}

double yaw_of(const OdometryFields& m) { return yaw_of(m.qx, m.qy, m.qz, m.qw); }

MessageFault decode_formation_state(const double* data, std::size_t size, int peer,
                                    const MessageLimits& limits, PeerState& out) {
  if (size != kFormationStateSize) return MessageFault::wrong_length;
  if (!(data[0] == kFormationStateVersion)) return MessageFault::wrong_version;
  if (!(data[1] == static_cast<double>(peer + 1))) return MessageFault::wrong_robot;
  for (std::size_t k = 2; k < kFormationStateSize; ++k) {
    if (!std::isfinite(data[k])) return MessageFault::non_finite;
  }
  for (const std::size_t k : {2U, 3U, 5U, 6U}) {
    if (!within(data[k], limits.max_position)) return MessageFault::out_of_range;
  }
  out.pose = {data[2], data[3], data[4]};
  out.estimate = {data[5], data[6], data[7]};
  return MessageFault::none;
}

std::array<double, kFormationStateSize> encode_formation_state(int robot, const Pose2D& pose,
                                                               const ReferenceEstimate& estimate) {
  return {kFormationStateVersion,
          static_cast<double>(robot + 1),
          pose.x,
          pose.y,
          pose.theta,
          estimate.x,
          estimate.y,
          estimate.theta};
}

}  // namespace formation::deploy
