#include "formation/trainer/config.h"

#include <set>

namespace formation::trainer {
namespace {

std::vector<TrainParam> make_table() {
  using C = TrainConfig;
  std::vector<TrainParam> t;
  const std::string run = "run";
  t.push_back(u64_param<C>("seed", run, "master seed of every random stream",
                           [](C& c) -> auto& { return c.run.seed; }));
  t.push_back(int_param<C>("threads", run, "worker threads (results do not depend on it)", 1, 256,
                           [](C& c) -> auto& { return c.run.threads; }));
  t.push_back(choice_param<C, par::Backend>(
      "backend", run, "threading runtime (results do not depend on it)",
      {{"omp", par::Backend::openmp}, {"tbb", par::Backend::tbb}},
      [](C& c) -> auto& { return c.run.backend; }));
  t.push_back(int_param<C>("iterations", run, "iterations to train (one batch step + U updates)", 1,
                           1000000000, [](C& c) -> auto& { return c.run.iterations; }));
  t.push_back(int_param<C>("updates-per-iteration", run, "gradient updates per iteration (U)", 0,
                           1000, [](C& c) -> auto& { return c.run.updates_per_iteration; }));
  t.push_back(int_param<C>("warmup-iterations", run, "iterations before the first update", 0,
                           1000000000, [](C& c) -> auto& { return c.run.warmup_iterations; }));
  t.push_back(int_param<C>("log-every", run, "iterations per metrics line", 1, 1000000000,
                           [](C& c) -> auto& { return c.run.log_every; }));
  t.push_back(int_param<C>("checkpoint-every", run, "iterations per full checkpoint", 1,
                           1000000000, [](C& c) -> auto& { return c.run.checkpoint_every; }));
  t.push_back(int_param<C>("keep-checkpoints", run, "full checkpoints kept", 1, 1000,
                           [](C& c) -> auto& { return c.run.keep_checkpoints; }));
  t.push_back(int_param<C>("eval-episodes", run, "held-out episodes evaluated at the end", 0,
                           1000000, [](C& c) -> auto& { return c.run.eval_episodes; }));
  t.push_back(bool_param<C>("plot", run, "draw the learning curve at the end",
                            [](C& c) -> auto& { return c.run.plot; }));
  return t;
}

}  // namespace

const std::vector<TrainParam>& train_params() {
  static const std::vector<TrainParam> table = make_table();
  return table;
}

bool may_change_on_resume(const std::string& key) {
  static const std::set<std::string> keys = {"iterations", "threads",     "backend",
                                             "plot",       "eval-episodes"};
  return keys.count(key) > 0;
}

void apply_value(TrainConfig& config, const std::string& key, const std::string& value,
                 const std::string& where) {
  for (const TrainParam& p : train_params()) {
    if (p.key == key) {
      p.set(config, value, where);
      return;
    }
  }
  throw UsageError(where + ": unknown key '" + key + "' (formation train --help lists the keys)");
}

void apply_entries(TrainConfig& config, const std::vector<FlatTomlEntry>& entries,
                   const std::string& where) {
  for (const FlatTomlEntry& e : entries) {
    apply_value(config, e.key, e.value, where + ":" + std::to_string(e.line));
  }
}

void validate(const TrainConfig& config) {
  if (config.run.warmup_iterations >= config.run.iterations && config.run.updates_per_iteration > 0) {
    // Allowed (a pure data-collection run), but worth no error.
  }
}

std::string to_toml(const TrainConfig& config) {
  std::string out = "# formation train: effective configuration (loads back with --config)\n";
  std::string group;
  for (const TrainParam& p : train_params()) {
    if (p.group != group) {
      group = p.group;
      out += "\n# ---- " + group + "\n";
    }
    out += p.key + " = " + p.toml(config) + "  # " + p.range + "\n";
  }
  return out;
}

TrainConfig config_from_toml_text(const std::string& text, const std::string& where) {
  TrainConfig config;
  apply_entries(config, parse_flat_toml(text, where), where);
  validate(config);
  return config;
}

}  // namespace formation::trainer
