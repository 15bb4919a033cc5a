// Fuzz target: the deploy node's checks and decoding of formation/state and odometry messages
// (formation/deploy/message_checks.h) and what robot 1's controller does with them, as the node
// calls them: a scenario of
// messages, clock steps and control ticks (deploy_scenario.h) against a RobotController of a
// 4-robot fleet with seeded test actors. Nothing is expected to throw. Findings, besides crashes
// and sanitizer reports:
//   - a check that accepts a message it must refuse or refuses one it must accept, or a decoder
//     that changes a value it passes on;
//   - accepted odometry whose heading is not finite or outside [-pi, pi];
//   - a command that is not finite, beyond the gate's speed limits or ramps, not zero when the
//     gate is not running, or non-zero while the robot's own pose or a peer's broadcast is
//     stale or non-finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "../deploy/test_actor.h"
#include "deploy_scenario.h"
#include "formation/deploy/message_checks.h"
#include "formation/deploy/robot_controller.h"

namespace {

using namespace formation;
using namespace formation::deploy;
using fuzz::ScenarioOp;
using fuzz::ScenarioReader;

constexpr int self = 0;
const MessageLimits limits{"odom", 0.1, 0.5, 1000.0};

void check(bool ok) {
  if (!ok) std::abort();
}

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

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

bool within(double v) { return std::isfinite(v) && std::abs(v) <= limits.max_position; }

void state_message(ScenarioReader& in, RobotController& controller, Inputs& seen, double now) {
  const int robots = controller.info().robots;
  const int topic = in.byte() % robots;
  std::vector<double> data(in.byte() % 10);
  for (double& x : data) x = in.value();
  PeerState state;
  const MessageFault fault = decode_formation_state(data.data(), data.size(), topic, limits, state);
  const bool valid = data.size() == kFormationStateSize && data[0] == kFormationStateVersion &&
                     data[1] == topic + 1.0 && within(data[2]) && within(data[3]) &&
                     std::isfinite(data[4]) && within(data[5]) && within(data[6]) &&
                     std::isfinite(data[7]);
  check((fault == MessageFault::none) == valid);
  if (topic == self) return;  // the node subscribes to its peers' topics only
  const auto j = static_cast<std::size_t>(topic);
  if (fault != MessageFault::none) {
    controller.on_rejected_peer(topic);
    seen.peer_bad[j] = 1;
    return;
  }
  check(same(state.pose.x, data[2]) && same(state.pose.y, data[3]) &&
        same(state.pose.theta, data[4]) && same(state.estimate.x, data[5]) &&
        same(state.estimate.y, data[6]) && same(state.estimate.theta, data[7]));
  check(controller.on_peer(now, topic, state.pose, state.estimate));
  seen.peer_seen[j] = 1;
  seen.peer_time[j] = now;
  seen.peer_bad[j] = 0;
}

void odometry(ScenarioReader& in, RobotController& controller, Inputs& seen, double now,
              StampHistory& stamps) {
  OdometryFields m;
  m.x = in.value();
  m.y = in.value();
  m.z = in.byte() % 8 == 0 ? in.value() : 0.0;
  m.qx = in.value();
  m.qy = in.value();
  m.qz = in.value();
  m.qw = in.value();
  const auto clock_ns = static_cast<std::int64_t>(std::llround(now * 1e9));
  // Stamps around the clock, in and out of order: -1.27 s to +1.28 s in steps of 10 ms.
  m.stamp_ns = clock_ns + (static_cast<std::int64_t>(in.byte()) - 127) * 10'000'000;
  std::string name;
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
      name = in.name(in.byte() % 8);
      m.frame_id = name;
  }
  const StampHistory before = stamps;
  const MessageFault fault = check_odometry(m, clock_ns, limits, stamps);
  if (fault != MessageFault::none) {
    check(stamps.any == before.any && stamps.newest_ns == before.newest_ns);
    controller.on_rejected_pose();
    seen.own_bad = true;
    return;
  }
  check(m.frame_id == limits.odom_frame && within(m.x) && within(m.y) && std::isfinite(m.z));
  check(!before.any || m.stamp_ns > before.newest_ns);
  check(stamps.any && stamps.newest_ns == m.stamp_ns);
  const Pose2D pose{m.x, m.y, yaw_of(m)};
  check(std::isfinite(pose.theta) && std::abs(pose.theta) <= M_PI);
  controller.on_own_pose(now, pose);
  seen.own_seen = true;
  seen.own_bad = false;
  seen.own_time = now;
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
  StampHistory stamps;
  // A bound on the work per input: at most 512 operations.
  for (int op = 0; op < 512 && !in.done(); ++op) {
    switch (static_cast<ScenarioOp>(in.byte() % 4)) {
      case ScenarioOp::state:
        state_message(in, controller, seen, now);
        break;
      case ScenarioOp::odometry:
        odometry(in, controller, seen, now, stamps);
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
