#include "formation/deploy/messages.h"

#include <cmath>
#include <limits>

namespace formation::deploy {

void write_state(std::vector<double>& data, int robot, const Pose2D& pose,
                 const ReferenceEstimate& estimate) {
  data = {state_layout_version,
          static_cast<double>(robot + 1),
          pose.x,
          pose.y,
          pose.theta,
          estimate.x,
          estimate.y,
          estimate.theta};
}

std::optional<PeerState> read_state(const std::vector<double>& data, int robot) {
  // The robot index is compared as a double: a fractional or huge value matches no robot.
  if (data.size() != state_message_size || data[0] != state_layout_version ||
      data[1] != static_cast<double>(robot + 1)) {
    return std::nullopt;
  }
  return PeerState{{data[2], data[3], data[4]}, {data[5], data[6], data[7]}};
}

double yaw_of(double qx, double qy, double qz, double qw) {
  return std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
}

std::optional<Pose2D> odometry_pose(const OdometryMessage& m, const OdometryFrame& frame) {
  if (!frame.frame_id.empty() && m.frame_id != frame.frame_id) return std::nullopt;
  const Pose2D& origin = frame.origin;
  const double c0 = std::cos(origin.theta), s0 = std::sin(origin.theta);
  const double yaw = yaw_of(m.qx, m.qy, m.qz, m.qw);
  Pose2D world{origin.x + c0 * m.x - s0 * m.y, origin.y + s0 * m.x + c0 * m.y,
               std::remainder(origin.theta + yaw, 2.0 * M_PI)};
  // atan2 turns some infinities into a finite angle (qw = inf, qz = 1 gives pi/2): a message
  // with any non-finite field must not pass as a pose, so its heading is NaN, which the gate sees.
  const bool finite = std::isfinite(m.x) && std::isfinite(m.y) && std::isfinite(m.qx) &&
                      std::isfinite(m.qy) && std::isfinite(m.qz) && std::isfinite(m.qw) &&
                      std::isfinite(yaw);
  if (!finite) world.theta = std::numeric_limits<double>::quiet_NaN();
  return world;
}

}  // namespace formation::deploy
