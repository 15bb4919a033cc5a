// fuzz_make_seeds OUT_DIR: the seed corpus of every fuzz target, written by the project's own
// writers into OUT_DIR/<target>/ (tests/fuzz/README.md). The checkpoints, actor.bin,
// config.toml and metrics.jsonl come from the tiny run of tiny_run.h, trained here for 6
// iterations; the learner checkpoint from the learner of tiny_learner.h. Fails (exit 1) when a
// seed does not load (check_seeds_load).
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "deploy_scenario.h"
#include "formation/core/actor_export.h"
#include "formation/deploy/robot_controller.h"
#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/replay.h"
#include "formation/trainer/config.h"
#include "formation/trainer/full_checkpoint.h"
#include "formation/trainer/metrics.h"
#include "formation/trainer/trainer_state.h"
#include "tiny_learner.h"
#include "tiny_run.h"

namespace {

namespace fs = std::filesystem;
using namespace formation;

void write_text(const fs::path& path, std::string_view text) {
  std::ofstream out(path, std::ios::binary);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

void write_bytes(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  write_text(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

void trainer_seeds(const fs::path& out) {
  trainer::TrainerState state(fuzz::tiny_run_config());
  std::string metrics;
  for (int iteration = 1; iteration <= 6; ++iteration) {
    if (!trainer::train_iteration(state).empty()) throw std::runtime_error("the tiny run diverged");
    if (iteration % 2 == 0) {
      metrics += trainer::to_json(trainer::close_window(state, 0.0)) + "\n";
    }
    if (iteration % 3 == 0) {
      const std::string name = "seed-checkpoint-" + std::to_string(iteration) + ".bin";
      trainer::save_full_checkpoint(out / "full_checkpoint" / name, state);
      // The learner and replay sections of the trainer's file are the lib's (tiny_learner.h).
      trainer::save_full_checkpoint(out / "maddpg_checkpoint" / name, state);
    }
  }
  save_actor_export(out / "actor_export" / "seed-actor.bin", trainer::make_actor_export(state));
  save_actor_export(out / "deploy_actor" / "seed-actor.bin", trainer::make_actor_export(state));
  write_text(out / "config_toml" / "seed-effective.toml", trainer::to_toml(state.config));
  write_text(out / "config_toml" / "seed-custom-graph.toml",
             "seed = 3\ngraph = \"custom\"\nedges = [0, 1, 1, 2, 2, 3, 3, 0]\nreference = "
             "\"circle\"\nactor-hidden = [8, 4]\n");
  write_text(out / "metrics" / "seed-metrics.jsonl", metrics);
  // Killed while appending: the torn last line is dropped.
  write_text(out / "metrics" / "seed-torn.jsonl", metrics + metrics.substr(0, 40));
}

void learner_seed(const fs::path& out) {
  const maddpg::MaddpgLearner learner = maddpg::make_learner(fuzz::tiny_learner_config());
  replay::ReplayBuffer buffer(fuzz::tiny_replay_layout());
  const replay::ReplayLayout layout = buffer.layout();
  constexpr std::int64_t batch = 3;
  const auto n = [&](int per_agent) {
    return static_cast<std::size_t>(layout.num_agents * per_agent * batch);
  };
  std::vector<float> obs(n(layout.obs_dim), 0.25F), act(n(layout.act_dim), -0.5F), rew(n(1), -1.0F),
      next_obs(n(layout.obs_dim), 0.5F);
  const std::vector<std::uint8_t> terminal{0, 1, 0}, episode_end{0, 1, 1};
  for (int round = 0; round < 3; ++round) {  // 9 transitions into 8 slots: wrapped around
    buffer.add_batch({obs, act, rew, next_obs, terminal, batch, episode_end});
  }
  maddpg::save_checkpoint(out / "maddpg_checkpoint" / "seed-learner.bin", learner, buffer);
}

void cli_seeds(const fs::path& out) {
  const std::vector<std::pair<std::string, std::string>> lines = {
      {"train", "train\n--print-config\n--iterations\n6\n--robots\n2\n--offsets\n1,0,-1,0"},
      {"train-keys",
       "train\n--algo\nmatd3\n--graph=custom\n--edges\n0,1,1,2,2,3,3,0\n--gate\ntrue"},
      {"resume", "train\n--resume\nno-such-run\n--iterations\n10"},
      {"eval", "eval\n--checkpoint\nactor.bin\n--episodes\n5\n--set\nr-safe=0.6\n--json"},
      {"sweep", "sweep\n--seeds\n1-4,9\n--out\nruns/sweep\n--eval-seed\n7"},
      {"inspect", "inspect\nactor.bin\n--json"},
      {"help", "train\n--help"},
      {"version", "--version"},
  };
  for (const auto& [name, line] : lines) write_text(out / "cli" / ("seed-" + name), line);
}

// A scenario for robot 1 of the test fleet (fuzz_deploy_messages.cpp): odometry and all three
// peers' broadcasts, then ticks 0.1 s apart; `fault` adds a NaN pose and a stale peer.
std::vector<std::uint8_t> scenario(bool fault) {
  using fuzz::ScenarioOp;
  fuzz::ScenarioWriter w;
  const auto odometry = [&](double x, double y) {
    w.op(ScenarioOp::odometry);
    for (const double v : {x, y, 0.0, 0.0, 0.0, 1.0, 12.5}) w.value(v);
    w.byte(0);  // frame "odom"
  };
  const auto peer = [&](int robot, double x, double y) {
    w.op(ScenarioOp::state);
    w.byte(static_cast<std::uint8_t>(robot));
    w.byte(8);
    for (const double v : {1.0, robot + 1.0, x, y, 0.0, 0.0, 0.0, 0.0}) w.value(v);
  };
  for (int step = 0; step < 6; ++step) {
    odometry(1.5, 1.5);
    peer(1, -1.5, 1.5);
    peer(2, 1.5, -1.5);
    if (!(fault && step == 3)) peer(3, -1.5, -1.5);
    if (fault && step == 2) odometry(std::numeric_limits<double>::quiet_NaN(), 0.0);
    w.op(ScenarioOp::tick);
    w.op(ScenarioOp::wait);
    w.byte(fault && step == 3 ? 120 : 20);  // 0.6 s: robot 4's broadcast goes stale
  }
  return w.bytes();
}

// Every checkpoint, actor.bin, config and metrics seed loads: a seed its target refuses would
// leave the target's accepting path unfuzzed (tiny_learner.h drifting from tiny_run.h, say).
void check_seeds_load(const fs::path& out) {
  for (const char* name : {"seed-checkpoint-3.bin", "seed-checkpoint-6.bin"}) {
    trainer::TrainerState state(fuzz::tiny_run_config());
    trainer::load_full_checkpoint(out / "full_checkpoint" / name, state);
  }
  for (const char* name : {"seed-checkpoint-3.bin", "seed-checkpoint-6.bin", "seed-learner.bin"}) {
    maddpg::MaddpgLearner learner = maddpg::make_learner(fuzz::tiny_learner_config());
    replay::ReplayBuffer buffer(fuzz::tiny_replay_layout());
    maddpg::load_checkpoint(out / "maddpg_checkpoint" / name, learner, buffer);
  }
  deploy::ControllerOptions options;
  options.checkpoint = (out / "deploy_actor" / "seed-actor.bin").string();
  const deploy::RobotController controller(options);
  (void)load_actor_export(out / "actor_export" / "seed-actor.bin");
  for (const char* name : {"seed-effective.toml", "seed-custom-graph.toml"}) {
    trainer::TrainConfig config;
    trainer::apply_toml_file(config, out / "config_toml" / name);
    trainer::validate(config);
  }
  for (const char* name : {"seed-metrics.jsonl", "seed-torn.jsonl"}) {
    if (trainer::metrics_lines_through(out / "metrics" / name, 4).empty()) {
      throw std::runtime_error(std::string(name) + ": no line kept up to iteration 4");
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  try {
    const fs::path out = argv[1];
    for (const char* target :
         {"full_checkpoint", "maddpg_checkpoint", "actor_export", "deploy_actor", "config_toml",
          "cli", "metrics", "deploy_messages"}) {
      fs::create_directories(out / target);
    }
    trainer_seeds(out);
    learner_seed(out);
    cli_seeds(out);
    write_bytes(out / "deploy_messages" / "seed-good", scenario(false));
    write_bytes(out / "deploy_messages" / "seed-faults", scenario(true));
    check_seeds_load(out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_make_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
