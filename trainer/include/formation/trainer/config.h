// The effective configuration of a training run: the trainer's own settings (RunSettings), the
// environment's FormationParams and the learner's MaddpgConfig. Each part has its schema, owned by
// its layer (envs/formation_params_schema.h, lib/maddpg/config_schema.h, run_settings below);
// for_each_train_param() walks all three, and every flag, config.toml key, --help line, the
// written config and the resume comparison come from that walk. The resolution order is
// defaults < --config file < command line.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/kernel_isa.h"
#include "formation/core/param_schema.h"
#include "formation/envs/formation_params.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/lib/maddpg/config.h"
#include "formation/lib/maddpg/config_schema.h"
#include "formation/lib/replay.h"
#include "formation/par/parallel.h"
#include "formation/trainer/seed_list.h"

namespace formation::trainer {

// Defaults tuned for the main job on 2 cores (docs/trainer.md records the tuning runs).
struct RunSettings {
  std::uint64_t seed = 1;
  int threads = 2;
  par::Backend backend = par::Backend::openmp;
  KernelIsa kernel_isa = KernelIsa::automatic;
  std::int64_t iterations = 40000;  // may grow on --resume
  int formations = 64;
  int updates_per_iteration = 2;
  std::int64_t warmup_iterations = 20;
  std::int64_t replay_capacity = 1000000;
  int env_block_size = 256;
  std::int64_t log_every = 100;
  std::int64_t checkpoint_every = 4000;
  int keep_checkpoints = 2;
  int eval_episodes = 100;
  bool plot = true;
  // actor.bin holds the Polyak-averaged target actors by default: more precise at the slots
  // than the online actors of the same run (docs/trainer.md).
  maddpg::ExportWeights export_actor = maddpg::ExportWeights::target;
};

inline constexpr std::pair<std::string_view, par::Backend> backend_names[] = {
    {"omp", par::Backend::openmp}, {"tbb", par::Backend::tbb}};
inline constexpr std::pair<std::string_view, maddpg::ExportWeights> export_weights_names[] = {
    {"target", maddpg::ExportWeights::target}, {"online", maddpg::ExportWeights::online}};

// The schema of RunSettings (formation/core/param_schema.h).
template <class R, class Visit>  // R: RunSettings or const RunSettings
void for_each_param(R& r, Visit&& visit) {
  using schema::Int;
  constexpr long long count_max = 1000000000;
  visit(Int{"seed", "master seed of every random stream", "", 0, static_cast<long long>(kMaxSeed)},
        r.seed);
  visit(Int{"threads", "worker threads (results do not depend on it)", "", 1, 256}, r.threads);
  visit(schema::Choice<par::Backend>{"backend", "threading runtime (results do not depend on it)",
                                     backend_names},
        r.backend);
  visit(schema::Choice<KernelIsa>{"kernel-isa", "vector kernels (results do not depend on it)",
                                  kernel_isa_names},
        r.kernel_isa);
  visit(
      schema::Choice<maddpg::ExportWeights>{
          "export-actor", "actor.bin holds the online actors or their Polyak-averaged targets",
          export_weights_names},
      r.export_actor);
  visit(Int{"iterations", "iterations to train (one batch step + U updates)", "", 1, count_max},
        r.iterations);
  visit(Int{"formations", "formations stepped per iteration (B)", "", 1, 1 << 22}, r.formations);
  visit(Int{"updates-per-iteration", "gradient updates per iteration (U)", "", 0, 1000},
        r.updates_per_iteration);
  visit(Int{"warmup-iterations", "iterations before the first update", "", 0, count_max},
        r.warmup_iterations);
  visit(Int{"replay-capacity", "replay buffer size", "transitions", 1, replay::max_replay_capacity},
        r.replay_capacity);
  visit(Int{"env-block-size", "formations per parallel block of the env step", "", 1, 65536},
        r.env_block_size);
  visit(Int{"log-every", "iterations per metrics line", "", 1, count_max}, r.log_every);
  visit(Int{"checkpoint-every", "iterations per full checkpoint", "", 1, count_max},
        r.checkpoint_every);
  visit(Int{"keep-checkpoints", "full checkpoints kept", "", 1, 1000}, r.keep_checkpoints);
  visit(Int{"eval-episodes", "held-out episodes evaluated at the end (0 = none)", "", 0, 100000},
        r.eval_episodes);
  visit(schema::Flag{"plot", "draw the learning curve at the end"}, r.plot);
}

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

enum class ParamGroup : std::uint8_t { run, env, learner };
// The section comments of config.toml.
inline constexpr std::pair<std::string_view, ParamGroup> param_group_names[] = {
    {"run", ParamGroup::run}, {"env", ParamGroup::env}, {"learner", ParamGroup::learner}};
std::string_view to_string(ParamGroup group);

// Every key of the three schemas, in config.toml order: visit(group, spec, field).
template <class C, class Visit>  // C: TrainConfig or const TrainConfig
void for_each_train_param(C& config, Visit&& visit) {
  for_each_param(config.run,
                 [&](const auto& spec, auto& field) { visit(ParamGroup::run, spec, field); });
  envs::for_each_param(config.env,
                       [&](const auto& spec, auto& field) { visit(ParamGroup::env, spec, field); });
  maddpg::for_each_param(config.learner, [&](const auto& spec, auto& field) {
    visit(ParamGroup::learner, spec, field);
  });
}

// One key as --help and the written config describe it.
struct KeyDescription {
  std::string key;
  ParamGroup group;
  std::string help;   // with the unit
  std::string range;  // the valid values
  std::string value;  // TOML literal of the value in the described config
};
std::vector<KeyDescription> describe_keys(const TrainConfig& config);

// key -> TOML literal of every key: the resume comparison, the sweep's config comparison.
std::map<std::string, std::string> value_texts(const TrainConfig& config);

// The learner config of a run: the schema's learner keys plus the values derived from the
// environment (agents, observation size, action scale = v_max) and the run (seed, B).
maddpg::MaddpgConfig learner_config(const TrainConfig& config);

// Keys whose value may differ between a run and its --resume (they change no trained bit).
bool may_change_on_resume(std::string_view key);

// Sets one key from text (a flag's value, a TOML value); an unknown key or a bad value throws
// UsageError "<where>: <key> = '<text>' is invalid; valid: <range>".
void apply_value(TrainConfig& config, std::string_view key, std::string_view text,
                 const std::string& where);

// Reads a TOML config file (toml++) into `config`: only the schemas' keys, flat (no tables);
// errors throw UsageError "<file>:<line>: <key>: <message>".
void apply_toml_file(TrainConfig& config, const std::filesystem::path& path);
void apply_toml_text(TrainConfig& config, std::string_view text, const std::string& file_name);

// Cross-field checks (the env's and the learner's own validate); throws UsageError.
void validate(const TrainConfig& config);

// The effective config as TOML, grouped by comments; loads back to the same config.
std::string to_toml(const TrainConfig& config);
// A config the trainer wrote (a checkpoint's, an actor export's): to_toml's text over the
// defaults, except for the keys of set_keys_older_configs_lack (below) it lacks.
TrainConfig config_from_toml_text(std::string_view text, const std::string& file_name);

// What a config the trainer wrote before a key existed was trained with, whatever the trainer's
// defaults are now: every deploy effect and the optional observation fields off (as actor.bin's env
// section reads them, envs::params_from_texts) and no smoothness term. The run's own config.toml on
// --resume and the config stored in a checkpoint start from these before their text is applied.
inline void set_keys_older_configs_lack(TrainConfig& config) {
  config.env.deploy = envs::DeployEffects{};
  config.env.near_error_gain = 0.0F;
  config.env.peer_headings = false;
  config.learner.smoothness_weight = 0.0F;
}

}  // namespace formation::trainer
