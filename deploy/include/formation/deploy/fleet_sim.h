// A simulated fleet of Pioneer 3DX robots: unicycle kinematics with the chassis' own speed and
// acceleration limits, RosAria's 0.6 s command watchdog, optional pose noise, and the option to
// stop reporting one robot's pose (for watchdog tests). ROS-free and C++17-clean: the ROS fleet
// node wraps it, and tests drive it directly.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace formation::deploy {

struct FleetSimConfig {
  std::vector<double> initial_poses;  // x, y, θ (m, m, rad) per robot, world frame
  // The plant's limits are the chassis' (p2os nav defaults and the vendor's 1.2 m/s), not the
  // controller's: the gate in front of it must be the one that keeps the robot slow.
  double v_max = 1.2;          // m/s
  double omega_max = 5.2;      // rad/s (300 deg/s)
  double accel_max = 2.5;      // m/s^2
  double alpha_max = 3.2;      // rad/s^2
  double cmd_timeout_s = 0.6;  // RosAria: no cmd_vel for this long => stop
  double substep_s = 0.01;     // integration step
  double noise_xy = 0.0;       // std dev of reported x, y (m)
  double noise_theta = 0.0;    // std dev of reported θ (rad)
  std::uint64_t seed = 1;      // noise stream
  int drop_robot = -1;         // 0-based robot whose pose stops being reported, -1 none
  double drop_after_s = std::numeric_limits<double>::infinity();  // sim time of the drop
};

// Throws std::invalid_argument naming the field, the value and the valid range.
void validate(const FleetSimConfig& config);

struct SimPose {
  double x = 0.0, y = 0.0, theta = 0.0;  // m, m, rad
  double v = 0.0, omega = 0.0;           // actual speeds, m/s and rad/s
};

class FleetSim {
 public:
  explicit FleetSim(const FleetSimConfig& config);  // validates; time starts at 0

  int size() const { return static_cast<int>(robots_.size()); }
  double time() const { return time_s_; }

  // A cmd_vel for robot i arrived at sim time `now_s` (applied from then on). Non-finite
  // commands are ignored, as a driver would have to.
  void command(int robot, double v, double omega, double now_s);
  // Integrates every robot up to sim time `now_s` in substeps.
  void advance(double now_s);

  const SimPose& truth(int robot) const { return robots_[static_cast<std::size_t>(robot)].pose; }
  // The pose as odometry reports it (truth plus noise); each call draws new noise.
  SimPose measured(int robot);
  // False once robot `drop_robot` has passed `drop_after_s`.
  bool reports(int robot) const;

 private:
  struct Robot {
    SimPose pose;
    double v_cmd = 0.0, omega_cmd = 0.0;
    double last_cmd_s = -1.0e9;
  };
  void step_robot(Robot& robot, double dt) const;

  FleetSimConfig config_;
  std::vector<Robot> robots_;
  double time_s_ = 0.0;
  std::uint64_t noise_counter_ = 0;
};

}  // namespace formation::deploy
