// deploy_node: one Pioneer 3DX driven by its trained actor (one node per robot, namespace robotK).
//
//   subscribes  RosAria/pose               nav_msgs/Odometry (the robot's odometry)
//               <peer_prefix>J/formation/state   std_msgs/Float64MultiArray, every other robot J
//   publishes   RosAria/cmd_vel            geometry_msgs/Twist at ~rate Hz
//               formation/state            std_msgs/Float64MultiArray (layout below)
//
// formation/state layout: formation/deploy/messages.h (8 doubles: version, robot, pose, estimate).
//
// Zero Twist until the first valid pose, on stale odometry or peer data, on any non-finite value,
// and on SIGINT/SIGTERM (a zero is published before ros::shutdown()).
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <std_msgs/Float64MultiArray.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "formation/deploy/messages.h"
#include "formation/deploy/robot_controller.h"
#include "ros_params.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

namespace fd = formation::deploy;

struct NodeConfig {
  fd::ControllerOptions controller;
  double rate_hz = 0.0;    // 0: 1 / model Δt
  std::string odom_frame;  // empty: accept any frame_id
  std::string peer_prefix = "/robot";
  fd::Pose2D odom_origin;  // pose of the robot's odometry frame in the shared world frame
  bool rate_given = false;
};

NodeConfig read_config(const ros::NodeHandle& pnh) {
  namespace rp = fd::ros_params;
  NodeConfig c;
  c.controller.checkpoint = rp::get_string(pnh, "checkpoint", "", true);
  c.controller.robot = rp::get_int(pnh, "robot", 0, 1, 1024, true) - 1;
  c.controller.expected_robots = rp::get_int(pnh, "robots", 0, 2, 1024);
  bool present = false;
  const std::vector<int> neighbours = rp::get_int_list(pnh, "neighbours", present);
  if (present) {
    c.controller.neighbours_from_checkpoint = false;
    for (int j : neighbours) c.controller.neighbours.push_back(j - 1);  // 1-based on the wire
  }
  // The gate's speed and ramp limits: unset, they are the checkpoint's when its actor was trained
  // behind the gate, else GateLimits' defaults (RobotController, GateOverrides).
  fd::GateOverrides& o = c.controller.gate_overrides;
  o.v_max = rp::get_optional_double(pnh, "v_max", 1e-3, 2.2);
  o.omega_max = rp::get_optional_double(pnh, "omega_max", 1e-3, 8.7);
  o.accel_max = rp::get_optional_double(pnh, "accel_max", 1e-3, 10.0);
  o.alpha_max = rp::get_optional_double(pnh, "alpha_max", 1e-3, 20.0);
  fd::GateLimits& g = c.controller.limits;
  g.pose_timeout_s = rp::get_double(pnh, "pose_timeout", g.pose_timeout_s, 0.02, 10.0);
  c.controller.peer_timeout_s =
      rp::get_double(pnh, "peer_timeout", c.controller.peer_timeout_s, 0.02, 10.0);
  c.rate_given = pnh.hasParam("rate");
  // RosAria's watchdog stops the robot after 0.6 s without cmd_vel: at least 2 Hz.
  c.rate_hz = rp::get_double(pnh, "rate", 0.0, 2.0, 100.0);
  c.odom_frame = rp::get_string(pnh, "odom_frame", "");
  const std::string mode = rp::get_string(pnh, "controller", "learned");
  if (mode == "analytic") {
    c.controller.proportional_gain = rp::get_double(pnh, "analytic_gain", 2.0, 0.01, 20.0);
  } else if (mode != "learned") {
    throw std::invalid_argument("parameter ~controller = '" + mode +
                                "' is not one of learned, analytic");
  }
  c.peer_prefix = rp::get_string(pnh, "peer_prefix", c.peer_prefix);
  if (c.peer_prefix.empty()) throw std::invalid_argument("parameter ~peer_prefix is empty");
  const std::vector<double> origin = rp::get_double_list(pnh, "odom_origin", present);
  if (present) {
    if (origin.size() != 3) {
      throw std::invalid_argument("parameter ~odom_origin has " + std::to_string(origin.size()) +
                                  " values; it needs 3: x y theta");
    }
    c.odom_origin = {origin[0], origin[1], origin[2]};
  }
  return c;
}

std::string join(const std::vector<int>& v, int base) {
  std::ostringstream s;
  for (std::size_t k = 0; k < v.size(); ++k) s << (k ? "," : "") << v[k] + base;
  return s.str();
}

geometry_msgs::Twist twist(double v, double omega) {
  geometry_msgs::Twist t;  // all zero
  t.linear.x = v;
  t.angular.z = omega;
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "deploy", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!fd::ros_params::wait_for_master(60.0, &g_stop)) {
    std::fprintf(stderr, "deploy_node: no ROS master at %s (waited 60 s)\n",
                 ros::master::getURI().c_str());
    return 1;
  }
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");

  NodeConfig config;
  std::unique_ptr<fd::RobotController> controller;
  try {
    config = read_config(pnh);
    // The rate is the gate's ramp period, so read the checkpoint's Δt first when no rate is set.
    fd::ControllerOptions probe = config.controller;
    if (config.rate_hz > 0.0) probe.limits.period_s = 1.0 / config.rate_hz;
    controller = std::make_unique<fd::RobotController>(probe);
    if (config.rate_hz <= 0.0) {
      config.rate_hz = 1.0 / controller->info().model_dt;
      probe.limits.period_s = controller->info().model_dt;
      controller = std::make_unique<fd::RobotController>(probe);
    }
    config.controller = probe;
  } catch (const std::exception& e) {
    ROS_FATAL("deploy_node %s: %s", ros::this_node::getName().c_str(), e.what());
    std::fprintf(stderr, "deploy_node: error: %s\n", e.what());
    return 2;
  }
  const fd::ControllerInfo& info = controller->info();
  const int self = config.controller.robot;
  if (std::abs(config.rate_hz * info.model_dt - 1.0) > 1e-6) {
    ROS_WARN(
        "deploy_node: rate %.3f Hz differs from the trained 1/dt = %.3f Hz; the consensus "
        "still steps dt = %.3f s per tick",
        config.rate_hz, 1.0 / info.model_dt, info.model_dt);
  }
  ROS_INFO(
      "deploy_node %s: checkpoint=%s robot=%d of %d neighbours=[%s] (graph default [%s]) "
      "rate=%.3f Hz v_max=%.3f m/s omega_max=%.3f rad/s accel_max=%.3f m/s^2 "
      "alpha_max=%.3f rad/s^2 pose_timeout=%.3f s peer_timeout=%.3f s odom_frame='%s' "
      "odom_origin=(%.3f, %.3f, %.3f) peer_prefix=%s obs_dim=%d model dt=%.3f d=%.3f "
      "model v_max=%.3f omega_max=%.3f trained by '%s' with deploy effects: %s controller=%s",
      ros::this_node::getName().c_str(), config.controller.checkpoint.c_str(), self + 1,
      info.robots, join(info.neighbours, 1).c_str(), join(info.default_neighbours, 1).c_str(),
      config.rate_hz, info.gate.v_max, info.gate.omega_max, info.gate.accel_max,
      info.gate.alpha_max, info.gate.pose_timeout_s, config.controller.peer_timeout_s,
      config.odom_frame.c_str(), config.odom_origin.x, config.odom_origin.y,
      config.odom_origin.theta, config.peer_prefix.c_str(), info.observation_dim, info.model_dt,
      info.hand_offset, info.model_v_max, info.model_omega_max, info.build_fingerprint.c_str(),
      info.trained_effects.c_str(),
      config.controller.proportional_gain > 0.0
          ? ("analytic (gain " + std::to_string(config.controller.proportional_gain) + ")").c_str()
          : "learned");

  // Where this robot and training disagree, once.
  for (const std::string& warning : info.warnings) {
    ROS_WARN("deploy_node robot%d: %s", self + 1, warning.c_str());
  }

  ros::Publisher cmd_pub = nh.advertise<geometry_msgs::Twist>("RosAria/cmd_vel", 1);
  ros::Publisher state_pub = nh.advertise<std_msgs::Float64MultiArray>("formation/state", 1);

  // Callbacks run on their own spinner thread so that a message's arrival time is the time it
  // arrived (the watchdog measures from it), not the next tick; one mutex guards the controller.
  std::mutex mutex;
  const fd::OdometryFrame odometry_frame{config.odom_frame, config.odom_origin};
  fd::OdometryMessage odometry;  // guarded by the mutex
  ros::Subscriber pose_sub = nh.subscribe<nav_msgs::Odometry>(
      "RosAria/pose", 1,
      [&](const nav_msgs::Odometry::ConstPtr& msg) {
        const double now = ros::WallTime::now().toSec();
        std::lock_guard<std::mutex> lock(mutex);
        const geometry_msgs::Pose& pose = msg->pose.pose;
        odometry.x = pose.position.x;
        odometry.y = pose.position.y;
        odometry.qx = pose.orientation.x;
        odometry.qy = pose.orientation.y;
        odometry.qz = pose.orientation.z;
        odometry.qw = pose.orientation.w;
        odometry.stamp_s = msg->header.stamp.toSec();
        odometry.frame_id = msg->header.frame_id;
        const std::optional<fd::Pose2D> world = fd::odometry_pose(odometry, odometry_frame);
        if (!world) {
          ROS_ERROR_THROTTLE(2.0,
                             "deploy_node: odometry frame '%s' is not ~odom_frame '%s'; ignored",
                             msg->header.frame_id.c_str(), config.odom_frame.c_str());
          return;
        }
        controller->on_own_pose(now, *world);
      },
      ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());

  std::vector<ros::Subscriber> peer_subs;
  for (int j = 0; j < info.robots; ++j) {
    if (j == self) continue;
    const std::string topic = config.peer_prefix + std::to_string(j + 1) + "/formation/state";
    peer_subs.push_back(nh.subscribe<std_msgs::Float64MultiArray>(
        topic, 1,
        [&, j](const std_msgs::Float64MultiArray::ConstPtr& msg) {
          const double now = ros::WallTime::now().toSec();
          std::lock_guard<std::mutex> lock(mutex);
          const std::optional<fd::PeerState> state = fd::read_state(msg->data, j);
          if (!state) {
            ROS_ERROR_THROTTLE(2.0,
                               "deploy_node: malformed state from robot %d (%zu values); ignored",
                               j + 1, msg->data.size());
            return;
          }
          controller->on_peer(now, j, state->pose, state->estimate);
        },
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
  }

  std_msgs::Float64MultiArray state_msg;
  state_msg.data.assign(fd::state_message_size, 0.0);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  ros::WallRate rate(config.rate_hz);
  fd::GateState last_state = fd::GateState::stopped;
  while (!g_stop && ros::ok()) {
    fd::TickResult r;
    bool broadcast = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      r = controller->tick(ros::WallTime::now().toSec());
      if (controller->has_own_pose()) {
        fd::write_state(state_msg.data, self, controller->own_pose(), controller->estimate());
        broadcast = true;
      }
    }
    cmd_pub.publish(twist(r.v, r.omega));
    if (broadcast) state_pub.publish(state_msg);
    if (r.state != fd::GateState::running) {
      ROS_WARN_THROTTLE(2.0, "deploy_node robot%d: zero command: %s", self + 1,
                        fd::to_string(r.state));
    } else if (last_state != fd::GateState::running) {
      ROS_INFO_THROTTLE(2.0, "deploy_node robot%d: running", self + 1);
    }
    last_state = r.state;
    ROS_DEBUG_THROTTLE(1.0, "robot%d v=%.3f omega=%.3f error=%.3f", self + 1, r.v, r.omega,
                       r.formation_error);
    rate.sleep();
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    controller->stop();
  }
  cmd_pub.publish(twist(0.0, 0.0));
  ros::WallDuration(0.2).sleep();
  spinner.stop();
  ROS_INFO("deploy_node robot%d: stopped, zero command sent", self + 1);
  ros::shutdown();
  return 0;
}
