// The effective configuration of a training run: the trainer's own settings, the environment's
// FormationParams and the learner's MaddpgConfig. Every field has a flag and a config.toml key
// (train_params()); the resolution order is defaults < --config file < command line.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "formation/envs/formation_params.h"
#include "formation/lib/maddpg/config.h"
#include "formation/par/parallel.h"
#include "formation/trainer/param_table.h"

namespace formation::trainer {

// Defaults tuned for the main job on 2 cores (docs/trainer.md records the tuning runs).
struct RunSettings {
  std::uint64_t seed = 1;
  int threads = 2;
  par::Backend backend = par::Backend::openmp;
  std::int64_t iterations = 24000;         // stop after this many iterations (may grow on --resume)
  int formations = 64;                     // B: formations stepped per iteration
  int updates_per_iteration = 2;           // U: gradient updates after each batch step
  std::int64_t warmup_iterations = 20;     // iterations of stepping before the first update
  std::int64_t replay_capacity = 1000000;  // transitions
  int env_block_size = 256;                // formations per parallel block of the env step
  std::int64_t log_every = 100;            // iterations per metrics.jsonl line
  std::int64_t checkpoint_every = 4000;    // iterations per full checkpoint
  int keep_checkpoints = 2;                // full checkpoints kept in checkpoints/
  int eval_episodes = 100;                 // held-out episodes of the final evaluation in the log
  bool plot = true;                        // call tools/plot_run.py at the end
  // actor.bin holds the Polyak-averaged target actors by default: measured more precise at the
  // slots than the online actors of the same run (docs/trainer.md).
  maddpg::ExportWeights export_actor = maddpg::ExportWeights::target;
};

// The trainer's defaults: design.md's environment and learner, with the learner's settings
// tuned for the main job (docs/trainer.md records the tuning runs).
struct TrainConfig {
  RunSettings run;
  envs::FormationParams env = default_env();
  maddpg::MaddpgConfig learner = default_learner();

  // design.md's environment, with the training reward's safety zone widened (r-safe 1.5 m,
  // collision-weight 5): with the design's 0.6 m / 1 the learned policy collides as often as
  // the analytic controller (docs/trainer.md). Collisions are still counted at r-col = 0.4 m.
  // Starts keep pairs initial-min-distance = 1.5 m apart (design.md: 0.6 m).
  static envs::FormationParams default_env();
  static maddpg::MaddpgConfig default_learner();
};

// The learner config of a run: the table's learner keys plus the values derived from the
// environment (agents, observation size, action scale = v_max) and the run (seed, B).
maddpg::MaddpgConfig learner_config(const TrainConfig& config);

// The environment keys as ("train.<key>", TOML literal) pairs: what actor.bin carries in
// env_params for `formation eval` (every env field), beside deploy's own keys.
inline constexpr const char* kEnvKeyPrefix = "train.";
std::map<std::string, std::string> env_param_texts(const TrainConfig& config);
// The inverse, for eval: a config whose env part is read from those pairs (other parts default).
// Throws UsageError naming `where` and the key.
envs::FormationParams env_params_from_texts(const std::map<std::string, std::string>& texts,
                                            const std::string& where);

using TrainParam = ParamSpec<TrainConfig>;

// The table of every configurable value, in config.toml order.
const std::vector<TrainParam>& train_params();

// Keys whose value may differ between a run and its --resume (they change no trained bit).
bool may_change_on_resume(const std::string& key);

// Applies `key = value` pairs; unknown keys and bad values throw UsageError naming `where`.
void apply_entries(TrainConfig& config, const std::vector<FlatTomlEntry>& entries,
                   const std::string& where);
void apply_value(TrainConfig& config, const std::string& key, const std::string& value,
                 const std::string& where);

// Cross-field checks (the env's and the learner's own validate); throws UsageError.
void validate(const TrainConfig& config);

// The effective config as flat TOML, grouped by comments; loads back to the same config.
std::string to_toml(const TrainConfig& config);
TrainConfig config_from_toml_text(const std::string& text, const std::string& where);

}  // namespace formation::trainer
