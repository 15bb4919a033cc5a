// Fuzz target: actor.bin as the deploy node loads it (RobotController: the actor export's
// loader, the env model of its parameters, the checks for robot 1 of the fleet), then a few
// control ticks with every robot at its slot. The input is the file, read as it is and repaired
// (checkpoint_repair.h). Expected for bad input: what the node reports as a bad file or
// parameter and exits 2 on: std::runtime_error (CheckpointError among them) and
// std::invalid_argument. Anything else is a finding, and so is a command beyond the gate's
// limits or a non-finite one.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <vector>

#include "checkpoint_repair.h"
#include "formation/deploy/robot_controller.h"

namespace {

using namespace formation;

void check_command(const deploy::TickResult& r, const deploy::GateLimits& limits) {
  if (!std::isfinite(r.v) || !std::isfinite(r.omega) || std::abs(r.v) > limits.v_max ||
      std::abs(r.omega) > limits.omega_max) {
    std::abort();
  }
}

void drive(std::vector<std::byte> bytes) {
  deploy::ControllerOptions options;
  options.checkpoint = "actor.bin";
  std::optional<deploy::RobotController> controller;
  try {
    controller.emplace(options, std::move(bytes));
  } catch (const std::runtime_error&) {
    return;
  } catch (const std::invalid_argument&) {
    return;
  }
  const deploy::ControllerInfo& info = controller->info();
  double now = 0.0;
  for (int tick = 0; tick < 3; ++tick, now += info.gate.period_s) {
    controller->on_own_pose(now, {0.0, 0.0, 0.0});
    for (int peer = 1; peer < info.robots; ++peer) {
      controller->on_peer(now, peer, {1.0 * peer, 0.0, 0.0}, {0.0, 0.0, 0.0});
    }
    check_command(controller->tick(now), info.gate);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  drive(fuzz::as_bytes(data, size));
  drive(fuzz::repaired_checkpoint(data, size));
  return 0;
}
