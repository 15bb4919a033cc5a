// Fuzz target: the deploy node's decoding of formation/state and odometry messages
// (formation/deploy/messages.h) and what robot 1's controller does with them: a scenario of
// messages, clock steps and control ticks (deploy_scenario.h) against a RobotController of a
// 4-robot fleet with seeded test actors. Nothing is expected to throw. Findings, besides crashes
// and sanitizer reports:
//   - a decoder that accepts a message it must refuse or changes a value it passes on;
//   - an odometry pose with a non-finite field that decodes to a finite heading, or a heading
//     outside [-pi, pi];
//   - a command that is not finite, beyond the gate's speed limits or ramps, not zero when the
//     gate is not running, or non-zero while the robot's own pose or a peer's broadcast is
//     stale or non-finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "../deploy/test_actor.h"
#include "deploy_scenario.h"
#include "formation/deploy/messages.h"
#include "formation/deploy/robot_controller.h"

namespace {

using namespace formation;
using namespace formation::deploy;
using fuzz::ScenarioOp;
using fuzz::ScenarioReader;

constexpr int self = 0;
const OdometryFrame odometry_frame{"odom", {0.5, -0.25, 0.3}};

void check(bool ok) {
  if (!ok) std::abort();
}

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool finite(const Pose2D& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

// What the harness knows independently of the controller: when the inputs were last good.
struct Inputs {
  bool own_seen = false, own_bad = false;
  double own_time = 0.0;
  std::vector<unsigned char> peer_seen, peer_bad;
  std::vector<double> peer_time;
};

const std::vector<std::byte>& actor_bin() {
  static const std::vector<std::byte> bytes =
      actor_export_bytes(deploy::testing::random_actor_export(envs::FormationParams{}, 7, 4));
  return bytes;
}

void state_message(ScenarioReader& in, RobotController& controller, Inputs& seen, double now) {
  const int robots = controller.info().robots;
  const int topic = in.byte() % robots;
  std::vector<double> data(in.byte() % 10);
  for (double& x : data) x = in.value();
  const std::optional<PeerState> state = read_state(data, topic);
  const bool valid = data.size() == state_message_size && data[0] == state_layout_version &&
                     data[1] == topic + 1.0;
  check(state.has_value() == valid);
  if (!state) return;
  const PeerState& s = *state;
  check(same(s.pose.x, data[2]) && same(s.pose.y, data[3]) && same(s.pose.theta, data[4]) &&
        same(s.estimate.x, data[5]) && same(s.estimate.y, data[6]) &&
        same(s.estimate.theta, data[7]));
  if (topic == self) return;  // the node subscribes to its peers' topics only
  check(controller.on_peer(now, topic, s.pose, s.estimate));
  const auto j = static_cast<std::size_t>(topic);
  seen.peer_seen[j] = 1;
  seen.peer_time[j] = now;
  bool bad = false;
  for (std::size_t k = 2; k < data.size(); ++k) bad = bad || !std::isfinite(data[k]);
  seen.peer_bad[j] = bad ? 1 : 0;
}

void odometry(ScenarioReader& in, RobotController& controller, Inputs& seen, double now) {
  OdometryMessage m;
  m.x = in.value();
  m.y = in.value();
  m.qx = in.value();
  m.qy = in.value();
  m.qz = in.value();
  m.qw = in.value();
  m.stamp_s = in.value();
  switch (in.byte() % 4) {
    case 0:
      m.frame_id = "odom";
      break;
    case 1:
      break;
    case 2:
      m.frame_id = "map";
      break;
    default:
      m.frame_id = in.name(in.byte() % 8);
  }
  const std::optional<Pose2D> pose = odometry_pose(m, odometry_frame);
  check(pose.has_value() == (m.frame_id == odometry_frame.frame_id));
  if (!pose) return;
  const bool fields_finite = std::isfinite(m.x) && std::isfinite(m.y) && std::isfinite(m.qx) &&
                             std::isfinite(m.qy) && std::isfinite(m.qz) && std::isfinite(m.qw);
  check(fields_finite || std::isnan(pose->theta));
  check(std::isnan(pose->theta) || std::abs(pose->theta) <= M_PI);
  controller.on_own_pose(now, *pose);
  seen.own_seen = true;
  seen.own_bad = !finite(*pose);
  if (!seen.own_bad) seen.own_time = now;
}

void tick(RobotController& controller, const Inputs& seen, double now, double peer_timeout_s,
          TickResult& last) {
  const ControllerInfo& info = controller.info();
  const GateLimits& g = info.gate;
  const TickResult r = controller.tick(now);
  check(std::isfinite(r.v) && std::isfinite(r.omega));
  check(std::abs(r.v) <= g.v_max && std::abs(r.omega) <= g.omega_max);
  if (r.state != GateState::running) {
    check(r.v == 0.0 && r.omega == 0.0);
  } else {
    // Running on good, fresh inputs only ...
    check(seen.own_seen && !seen.own_bad && now - seen.own_time <= g.pose_timeout_s);
    for (int j = 0; j < info.robots; ++j) {
      if (j == self) continue;
      const auto k = static_cast<std::size_t>(j);
      check(seen.peer_seen[k] && !seen.peer_bad[k] && now - seen.peer_time[k] <= peer_timeout_s);
    }
    // ... and never faster than one period's ramp from the last command.
    const double slack = 1e-9;
    check(std::abs(r.v - last.v) <= g.accel_max * g.period_s + slack);
    check(std::abs(r.omega - last.omega) <= g.alpha_max * g.period_s + slack);
  }
  last = r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ControllerOptions options;
  options.checkpoint = "test actor";
  options.robot = self;
  RobotController controller(options, actor_bin());
  const int robots = controller.info().robots;
  Inputs seen;
  seen.peer_seen.assign(static_cast<std::size_t>(robots), 0);
  seen.peer_bad.assign(static_cast<std::size_t>(robots), 0);
  seen.peer_time.assign(static_cast<std::size_t>(robots), 0.0);
  ScenarioReader in(data, size);
  double now = 0.0;
  TickResult last;
  // A bound on the work per input: at most 512 operations.
  for (int op = 0; op < 512 && !in.done(); ++op) {
    switch (static_cast<ScenarioOp>(in.byte() % 4)) {
      case ScenarioOp::state:
        state_message(in, controller, seen, now);
        break;
      case ScenarioOp::odometry:
        odometry(in, controller, seen, now);
        break;
      case ScenarioOp::wait:
        now += in.byte() * 0.005;
        break;
      case ScenarioOp::tick:
        tick(controller, seen, now, options.peer_timeout_s, last);
        break;
    }
  }
  const TickResult stopped = controller.stop();
  check(stopped.v == 0.0 && stopped.omega == 0.0);
  return 0;
}
