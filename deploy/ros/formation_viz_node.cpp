// formation_viz: the fleet as rviz markers, from the topics the deploy nodes already use.
//
//   subscribes  <prefix>K/RosAria/pose        nav_msgs/Odometry, every robot K of the checkpoint
//               <prefix>K/formation/state     std_msgs/Float64MultiArray (deploy_node.cpp's layout)
//   publishes   formation/markers             visualization_msgs/MarkerArray at ~rate Hz
//
// Per robot (formation_markers.h): body, heading and hand point from its odometry, its slot and
// its estimate of the formation centre from its broadcast, a fading trail of its hand point.
// Everything is in one frame (~frame_id): the odometry is moved there by ~odom_origins, as each
// deploy node moves its own by its odom_origin. A robot's body, heading and hand (slot and
// estimate) stop when its odometry (broadcast) is older than ~timeout s; their lifetime then lets
// rviz drop them. Its trail stays.
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>
#include <visualization_msgs/MarkerArray.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "formation/deploy/formation_layout.h"
#include "formation/deploy/formation_markers.h"
#include "formation/deploy/message_checks.h"
#include "odometry_pose.h"
#include "ros_params.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

namespace fd = formation::deploy;

struct VizConfig {
  std::string checkpoint;
  std::string frame_id = "world";
  std::string prefix = "/robot";
  double rate_hz = 10.0;
  double timeout_s = 1.0;
  std::optional<double> hand_offset;  // unset: the checkpoint's d
  fd::MarkerStyle style;
  std::vector<double> odom_origins;  // x, y, θ per robot; empty: all zero
};

VizConfig read_config(const ros::NodeHandle& pnh) {
  namespace rp = fd::ros_params;
  VizConfig c;
  c.checkpoint = rp::get_string(pnh, "checkpoint", "", true);
  c.frame_id = rp::get_string(pnh, "frame_id", c.frame_id);
  if (c.frame_id.empty()) throw std::invalid_argument("parameter ~frame_id is empty");
  c.prefix = rp::get_string(pnh, "prefix", c.prefix);
  if (c.prefix.find_first_not_of('/') == std::string::npos) {
    throw std::invalid_argument("parameter ~prefix = '" + c.prefix + "' needs a name, e.g. /robot");
  }
  c.rate_hz = rp::get_double(pnh, "rate", c.rate_hz, 1.0, 100.0);
  c.timeout_s = rp::get_double(pnh, "timeout", c.timeout_s, 0.05, 3600.0);
  c.hand_offset = rp::get_optional_double(pnh, "hand_offset", 0.0, 5.0);
  c.style.trail_length = static_cast<std::size_t>(
      rp::get_int(pnh, "trail_length", static_cast<int>(c.style.trail_length), 2, 100000));
  c.style.trail_spacing = rp::get_double(pnh, "trail_spacing", c.style.trail_spacing, 0.0, 10.0);
  bool present = false;
  c.odom_origins = rp::get_flattened_double_list(pnh, "odom_origins", present);
  return c;
}

geometry_msgs::Point point(const fd::MarkerPoint& p) {
  geometry_msgs::Point out;
  out.x = p.x;
  out.y = p.y;
  out.z = p.z;
  return out;
}

std_msgs::ColorRGBA color(const fd::MarkerColor& c) {
  std_msgs::ColorRGBA out;
  out.r = c.r;
  out.g = c.g;
  out.b = c.b;
  out.a = c.a;
  return out;
}

int marker_type(fd::MarkerShape shape) {
  switch (shape) {
    case fd::MarkerShape::arrow:
      return visualization_msgs::Marker::ARROW;
    case fd::MarkerShape::cylinder:
      return visualization_msgs::Marker::CYLINDER;
    case fd::MarkerShape::sphere:
      return visualization_msgs::Marker::SPHERE;
    case fd::MarkerShape::line_strip:
      return visualization_msgs::Marker::LINE_STRIP;
  }
  return visualization_msgs::Marker::SPHERE;
}

visualization_msgs::Marker to_message(const fd::Marker& m, const std_msgs::Header& header,
                                      double lifetime_s) {
  visualization_msgs::Marker out;
  out.header = header;
  out.ns = m.ns;
  out.id = m.id;
  out.type = marker_type(m.shape);
  out.action = visualization_msgs::Marker::ADD;
  out.pose.position = point(m.position);
  out.pose.orientation.z = std::sin(0.5 * m.yaw);
  out.pose.orientation.w = std::cos(0.5 * m.yaw);
  out.scale.x = m.scale.x;
  out.scale.y = m.scale.y;
  out.scale.z = m.scale.z;
  out.color = color(m.color);
  out.lifetime = ros::Duration(lifetime_s);
  for (const fd::MarkerPoint& p : m.points) out.points.push_back(point(p));
  for (const fd::MarkerColor& c : m.colors) out.colors.push_back(color(c));
  return out;
}

std::string describe(const std::vector<fd::Pose2D>& origins) {
  std::ostringstream s;
  s << "[";
  for (std::size_t i = 0; i < origins.size(); ++i) {
    s << (i ? ", " : "") << "(" << origins[i].x << ", " << origins[i].y << ", " << origins[i].theta
      << ")";
  }
  s << "]";
  return s.str();
}

// What arrived from one robot, and when (wall seconds).
struct RobotInbox {
  std::optional<fd::Pose2D> pose;
  double pose_time = 0.0;
  std::optional<fd::ReferenceEstimate> estimate;
  double estimate_time = 0.0;
  fd::HandTrail trail;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "formation_viz", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!fd::ros_params::wait_for_master(60.0, &g_stop)) {
    std::fprintf(stderr, "formation_viz: no ROS master at %s (waited 60 s)\n",
                 ros::master::getURI().c_str());
    return 1;
  }
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  VizConfig config;
  fd::FormationLayout layout;
  std::vector<fd::Pose2D> origins;
  try {
    config = read_config(pnh);
    layout = fd::load_formation_layout(config.checkpoint);
    if (config.hand_offset) layout.hand_offset = *config.hand_offset;
    const std::size_t wanted = 3 * static_cast<std::size_t>(layout.robots);
    if (!config.odom_origins.empty() && config.odom_origins.size() != wanted) {
      throw std::invalid_argument(
          "parameter ~odom_origins has " + std::to_string(config.odom_origins.size()) +
          " values; it needs " + std::to_string(wanted) + ": x y theta for each of the " +
          std::to_string(layout.robots) + " robots of " + config.checkpoint);
    }
    origins.resize(static_cast<std::size_t>(layout.robots));
    for (std::size_t i = 0; i < origins.size() && !config.odom_origins.empty(); ++i) {
      origins[i] = {config.odom_origins[3 * i], config.odom_origins[3 * i + 1],
                    config.odom_origins[3 * i + 2]};
    }
  } catch (const std::exception& e) {
    ROS_FATAL("formation_viz: %s", e.what());
    std::fprintf(stderr, "formation_viz: error: %s\n", e.what());
    return 2;
  }
  ROS_INFO(
      "formation_viz: checkpoint=%s robots=%d d=%.3f m frame_id=%s rate=%.1f Hz timeout=%.2f s "
      "trail_length=%zu trail_spacing=%.3f m prefix=%s odom_origins=%s",
      config.checkpoint.c_str(), layout.robots, layout.hand_offset, config.frame_id.c_str(),
      config.rate_hz, config.timeout_s, config.style.trail_length, config.style.trail_spacing,
      config.prefix.c_str(), describe(origins).c_str());

  ros::Publisher markers_pub =
      nh.advertise<visualization_msgs::MarkerArray>("formation/markers", 1);
  std::mutex mutex;
  std::vector<RobotInbox> inbox(static_cast<std::size_t>(layout.robots));
  std::vector<ros::Subscriber> subs;
  for (int i = 0; i < layout.robots; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const std::string ns = config.prefix + std::to_string(i + 1) + "/";
    subs.push_back(nh.subscribe<nav_msgs::Odometry>(
        ns + "RosAria/pose", 1, [&, k](const nav_msgs::Odometry::ConstPtr& msg) {
          const fd::Pose2D pose = fd::odometry::world_pose(*msg, origins[k]);
          if (!std::isfinite(pose.x) || !std::isfinite(pose.y) || !std::isfinite(pose.theta)) {
            return;
          }
          std::lock_guard<std::mutex> lock(mutex);
          inbox[k].pose = pose;
          inbox[k].pose_time = ros::WallTime::now().toSec();
          fd::extend_trail(inbox[k].trail, pose, layout.hand_offset, config.style);
        }));
    subs.push_back(nh.subscribe<std_msgs::Float64MultiArray>(
        ns + "formation/state", 1, [&, i, k](const std_msgs::Float64MultiArray::ConstPtr& msg) {
          const std::vector<double>& d = msg->data;
          fd::PeerState state;
          const fd::MessageFault fault =
              fd::decode_formation_state(d.data(), d.size(), i, fd::MessageLimits{}, state);
          if (fault != fd::MessageFault::none) {
            ROS_ERROR_THROTTLE(2.0, "formation_viz: state from robot %d refused: %s; ignored",
                               i + 1, fd::to_string(fault));
            return;
          }
          std::lock_guard<std::mutex> lock(mutex);
          inbox[k].estimate = state.estimate;
          inbox[k].estimate_time = ros::WallTime::now().toSec();
        }));
  }

  ros::AsyncSpinner spinner(1);
  spinner.start();
  ros::WallRate rate(config.rate_hz);
  // Three periods: a marker outlives one late publication, not a stopped node.
  const double lifetime_s = 3.0 / config.rate_hz;
  std::vector<fd::RobotView> views(inbox.size());
  std::vector<fd::HandTrail> trails(inbox.size());
  while (!g_stop && ros::ok()) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      const double now = ros::WallTime::now().toSec();
      for (std::size_t k = 0; k < inbox.size(); ++k) {
        const RobotInbox& r = inbox[k];
        views[k].pose = r.pose && now - r.pose_time <= config.timeout_s ? r.pose : std::nullopt;
        views[k].estimate =
            r.estimate && now - r.estimate_time <= config.timeout_s ? r.estimate : std::nullopt;
        trails[k] = r.trail;
      }
    }
    visualization_msgs::MarkerArray array;
    std_msgs::Header header;
    header.frame_id = config.frame_id;
    header.stamp = ros::Time::now();
    for (const fd::Marker& m : fd::formation_markers(layout, views, trails, config.style)) {
      array.markers.push_back(to_message(m, header, lifetime_s));
    }
    if (!array.markers.empty()) markers_pub.publish(array);
    rate.sleep();
  }
  spinner.stop();
  ros::shutdown();
  return 0;
}
