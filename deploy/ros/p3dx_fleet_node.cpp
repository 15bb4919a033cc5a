// p3dx_fleet: a simulated fleet of Pioneer 3DX robots standing in for RosAria in tests and demos.
// For robot K (1-based) it follows <prefix>K/RosAria/cmd_vel and publishes <prefix>K/RosAria/pose
// (nav_msgs/Odometry, frame <prefix>K/odom -> <prefix>K/base_link, like RosAria with per-robot
// frames). Time is wall time since start. Private parameters:
//   initial_poses  [x1, y1, θ1, x2, ...] (required; the fleet size is its length / 3)
//   rate (100 Hz integration), pose_rate (10 Hz, RosAria's SIP cycle), latency (s, 0),
//   noise_xy (m, 0), noise_theta (rad, 0), seed (1), drop_robot (1-based, 0 = none),
//   drop_after (s), v_max, omega_max, accel_max, alpha_max, cmd_timeout (0.6 s), prefix (/robot)
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <deque>
#include <string>
#include <vector>

#include "formation/deploy/fleet_sim.h"
#include "ros_params.h"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
namespace fd = formation::deploy;

struct Pending {
  double release_s;
  nav_msgs::Odometry msg;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "p3dx_fleet", ros::init_options::NoSigintHandler);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!fd::ros_params::wait_for_master(60.0, &g_stop)) {
    std::fprintf(stderr, "p3dx_fleet: no ROS master at %s\n", ros::master::getURI().c_str());
    return 1;
  }
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  fd::FleetSimConfig sim_config;
  double rate_hz = 100.0, pose_rate_hz = 10.0, latency_s = 0.0;
  std::string prefix;
  try {
    namespace rp = fd::ros_params;
    bool present = false;
    sim_config.initial_poses = rp::get_double_list(pnh, "initial_poses", present);
    if (!present) throw std::invalid_argument("parameter ~initial_poses is required");
    rate_hz = rp::get_double(pnh, "rate", rate_hz, 10.0, 1000.0);
    pose_rate_hz = rp::get_double(pnh, "pose_rate", pose_rate_hz, 1.0, rate_hz);
    latency_s = rp::get_double(pnh, "latency", latency_s, 0.0, 2.0);
    sim_config.noise_xy = rp::get_double(pnh, "noise_xy", 0.0, 0.0, 1.0);
    sim_config.noise_theta = rp::get_double(pnh, "noise_theta", 0.0, 0.0, 1.0);
    sim_config.seed = static_cast<std::uint64_t>(rp::get_int(pnh, "seed", 1, 0, 1 << 30));
    sim_config.drop_robot = rp::get_int(pnh, "drop_robot", 0, 0, 1024) - 1;
    sim_config.drop_after_s = rp::get_double(pnh, "drop_after", 1e9, 0.0, 1e9);
    sim_config.v_max = rp::get_double(pnh, "v_max", sim_config.v_max, 0.01, 5.0);
    sim_config.omega_max = rp::get_double(pnh, "omega_max", sim_config.omega_max, 0.01, 20.0);
    sim_config.accel_max = rp::get_double(pnh, "accel_max", sim_config.accel_max, 0.01, 50.0);
    sim_config.alpha_max = rp::get_double(pnh, "alpha_max", sim_config.alpha_max, 0.01, 50.0);
    sim_config.cmd_timeout_s = rp::get_double(pnh, "cmd_timeout", 0.6, 0.01, 10.0);
    sim_config.substep_s = std::min(0.01, 1.0 / rate_hz);
    prefix = rp::get_string(pnh, "prefix", "/robot");
    if (prefix.find_first_not_of('/') == std::string::npos) {
      throw std::invalid_argument("parameter ~prefix = '" + prefix + "' needs a name, e.g. /robot");
    }
    fd::validate(sim_config);
  } catch (const std::exception& e) {
    ROS_FATAL("p3dx_fleet: %s", e.what());
    std::fprintf(stderr, "p3dx_fleet: error: %s\n", e.what());
    return 2;
  }
  fd::FleetSim sim(sim_config);
  const int n = sim.size();
  const double start = ros::WallTime::now().toSec();
  auto sim_now = [start] { return ros::WallTime::now().toSec() - start; };

  std::vector<ros::Publisher> pose_pubs;
  std::vector<ros::Subscriber> cmd_subs;
  std::vector<std::deque<Pending>> pending(static_cast<std::size_t>(n));
  const std::string frame_prefix = prefix.substr(prefix.find_first_not_of('/'));
  for (int i = 0; i < n; ++i) {
    const std::string ns = prefix + std::to_string(i + 1) + "/RosAria/";
    pose_pubs.push_back(nh.advertise<nav_msgs::Odometry>(ns + "pose", 10));
    cmd_subs.push_back(nh.subscribe<geometry_msgs::Twist>(
        ns + "cmd_vel", 1,
        [&sim, &sim_now, i](const geometry_msgs::Twist::ConstPtr& msg) {
          const double now = sim_now();
          sim.advance(now);
          sim.command(i, msg->linear.x, msg->angular.z, now);
        },
        ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay()));
  }
  ROS_INFO(
      "p3dx_fleet: %d robots, rate %.1f Hz, pose_rate %.1f Hz, latency %.3f s, noise %.3f m "
      "%.3f rad, drop robot %d after %.1f s, prefix %s",
      n, rate_hz, pose_rate_hz, latency_s, sim_config.noise_xy, sim_config.noise_theta,
      sim_config.drop_robot + 1, sim_config.drop_after_s, prefix.c_str());

  ros::WallRate rate(rate_hz);
  double next_pose_s = 0.0;
  std::uint32_t seq = 0;
  while (!g_stop && ros::ok()) {
    ros::spinOnce();
    const double now = sim_now();
    sim.advance(now);
    if (now >= next_pose_s) {
      next_pose_s += 1.0 / pose_rate_hz;
      if (next_pose_s < now) next_pose_s = now + 1.0 / pose_rate_hz;
      ++seq;
      const ros::Time stamp = ros::Time::now();  // one stamp per cycle: the robots' poses pair up
      for (int i = 0; i < n; ++i) {
        if (!sim.reports(i)) continue;
        const fd::SimPose p = sim.measured(i);
        nav_msgs::Odometry m;
        m.header.seq = seq;
        m.header.stamp = stamp;
        m.header.frame_id = frame_prefix + std::to_string(i + 1) + "/odom";
        m.child_frame_id = frame_prefix + std::to_string(i + 1) + "/base_link";
        m.pose.pose.position.x = p.x;
        m.pose.pose.position.y = p.y;
        m.pose.pose.orientation.z = std::sin(0.5 * p.theta);
        m.pose.pose.orientation.w = std::cos(0.5 * p.theta);
        m.twist.twist.linear.x = p.v;
        m.twist.twist.angular.z = p.omega;
        pending[static_cast<std::size_t>(i)].push_back({now + latency_s, m});
      }
    }
    for (int i = 0; i < n; ++i) {
      auto& q = pending[static_cast<std::size_t>(i)];
      while (!q.empty() && q.front().release_s <= now) {
        pose_pubs[static_cast<std::size_t>(i)].publish(q.front().msg);
        q.pop_front();
      }
    }
    rate.sleep();
  }
  ros::shutdown();
  return 0;
}
