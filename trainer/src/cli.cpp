#include "formation/trainer/cli.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "formation/trainer/commands.h"
#include "formation/trainer/errors.h"
#include "formation/trainer/mpi_ranks.h"
#include "formation/trainer/run_dir.h"
#include "formation/trainer/seed_list.h"
#include "formation/trainer/sweep.h"

namespace formation::trainer {
namespace {

// The values given on the command line, by key, as text (parsed by the param table).
struct TrainFlags {
  std::map<std::string, std::string> values;
  std::map<std::string, CLI::Option*> options;
  std::string config_file;
  std::string out = "runs/default";
  std::string resume_dir;
  bool force = false;
  bool print_config = false;
};

TrainConfig resolve_train_config(const TrainFlags& flags, const CLI::App& train) {
  TrainConfig config;
  if (!flags.resume_dir.empty()) {
    if (!flags.config_file.empty()) {
      throw UsageError(
          "--config: cannot be combined with --resume (the run's config.toml is used)");
    }
    const RunPaths paths{flags.resume_dir};
    std::error_code ec;
    if (!std::filesystem::is_regular_file(paths.config(), ec)) {
      throw UsageError(paths.config().string() +
                       ": missing or unreadable (--resume needs a run directory)");
    }
    set_keys_older_configs_lack(config);
    apply_toml_file(config, paths.config());
    for (const auto& [key, option] : flags.options) {
      if (option->count() == 0) continue;
      if (!may_change_on_resume(key)) {
        throw UsageError("--" + key +
                         ": cannot change on --resume (only iterations, threads, backend, "
                         "kernel-isa, plot, eval-episodes may)");
      }
      apply_value(config, key, flags.values.at(key), "--" + key);
    }
  } else {
    if (!flags.config_file.empty()) {
      apply_toml_file(config, flags.config_file);
    }
    for (const auto& [key, option] : flags.options) {
      if (option->count() > 0) apply_value(config, key, flags.values.at(key), "--" + key);
    }
  }
  (void)train;
  validate(config);
  return config;
}

// One flag per config key (the same names as config.toml), with its range and default.
void add_key_options(CLI::App& command, TrainFlags& flags) {
  for (const KeyDescription& k : describe_keys(TrainConfig{})) {
    flags.values[k.key] = "";
    CLI::Option* option = command.add_option(
        "--" + k.key, flags.values[k.key], k.help + "; valid: " + k.range + "; default " + k.value);
    option->group(k.group == ParamGroup::run   ? "Run"
                  : k.group == ParamGroup::env ? "Environment"
                                               : "Learner");
    flags.options[k.key] = option;
  }
}

// Under mpirun every rank parses the same command line: only rank 0 prints its errors.
bool prints_errors() { return launcher_rank() <= 0; }

std::string one_line(std::string text) {
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

}  // namespace

// The CLI11 app and every variable its options write to. Built once; parse() puts every
// variable back to its default first, so each parse sees only its own command line.
struct CommandLineParser::Impl {
  CLI::App app{
      "formation: train, evaluate, sweep and inspect multi-robot formation controllers (MADDPG)"};
  TrainFlags flags;
  EvalRequest eval;
  std::string eval_checkpoint, eval_trajectories, eval_controller, eval_backend, eval_seed;
  TrainFlags sweep_flags;
  std::string sweep_seeds, sweep_eval_seed;
  std::string inspect_file;
  bool inspect_json = false;
  CLI::App* train = nullptr;
  CLI::App* eval_cmd = nullptr;
  CLI::App* sweep = nullptr;
  CLI::App* inspect = nullptr;

  Impl();
  void reset();
  CommandLine parse(int argc, char** argv);
};

void CommandLineParser::Impl::reset() {
  const auto reset_flags = [](TrainFlags& f, const char* out) {
    // Assigned in place: the options write through references to these very strings.
    for (auto& entry : f.values) entry.second.clear();
    f.config_file.clear();
    f.out = out;
    f.resume_dir.clear();
    f.force = false;
    f.print_config = false;
  };
  reset_flags(flags, "runs/default");
  reset_flags(sweep_flags, "runs/sweep");
  const EvalRequest fresh;
  eval.episodes = fresh.episodes;
  eval.trajectory_episodes = fresh.trajectory_episodes;
  eval.env_overrides.clear();
  eval.json = fresh.json;
  eval.threads = fresh.threads;
  eval_checkpoint.clear();
  eval_trajectories.clear();
  eval_controller = "learned";
  eval_backend = "omp";
  eval_seed = std::to_string(fresh.seed);
  sweep_seeds.clear();
  sweep_eval_seed = "12345";
  inspect_file.clear();
  inspect_json = false;
}

CommandLineParser::Impl::Impl() {
  reset();
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("formation ") + "0.1.0");

  // ---- train
  train = app.add_subcommand("train", "train a formation controller");
  train->add_option("--config", flags.config_file, "TOML file of keys (the flags' names, every key flat)");
  train->add_option("--out", flags.out, "run directory (must be empty unless --force)")
      ->capture_default_str();
  train->add_option("--resume", flags.resume_dir, "continue the run in this directory");
  train->add_flag("--force", flags.force, "replace the run files of a non-empty --out");
  train->add_flag("--print-config", flags.print_config,
                  "print the effective config.toml and exit (nothing is written)");
  add_key_options(*train, flags);

  // ---- eval
  eval_cmd = app.add_subcommand("eval", "evaluate a policy on held-out initial states");
  eval_cmd->add_option("--checkpoint", eval_checkpoint, "actor.bin or a full checkpoint")
      ->required();
  eval_cmd->add_option("--episodes", eval.episodes, "held-out episodes [1, 1000000]")
      ->capture_default_str();
  eval_cmd->add_option("--seed", eval_seed, "seed of the held-out initial states")
      ->capture_default_str();
  eval_cmd->add_option("--controller", eval_controller, "learned|analytic")->capture_default_str();
  eval_cmd->add_option("--trajectories", eval_trajectories,
                       "write per-step poses, hand and desired points, v, omega (CSV)");
  eval_cmd
      ->add_option("--trajectory-episodes", eval.trajectory_episodes,
                   "episodes written to --trajectories [1, episodes]")
      ->capture_default_str();
  eval_cmd->add_option("--set", eval.env_overrides,
                       "KEY=VALUE: override an environment key of the checkpoint (repeatable)");
  eval_cmd->add_flag("--json", eval.json, "print the figures as JSON (stable keys)");
  eval_cmd->add_option("--threads", eval.threads, "worker threads [1, 256]")->capture_default_str();
  eval_cmd->add_option("--backend", eval_backend, "omp|tbb")->capture_default_str();

  // ---- sweep
  sweep = app.add_subcommand(
      "sweep",
      "train and evaluate one run per seed; the spread over the seeds (mpirun spreads "
      "the seeds over ranks)");
  sweep
      ->add_option(
          "--seeds", sweep_seeds,
          "seeds and ranges, e.g. 1-8 or 1,4,9 (at most " + std::to_string(kMaxSweepSeeds) + ")")
      ->required();
  sweep->add_option("--config", sweep_flags.config_file,
                    "TOML file of keys (its seed is replaced by --seeds)");
  sweep->add_option("--out", sweep_flags.out, "sweep directory: seed-<S>/ runs, sweep.json")
      ->capture_default_str();
  sweep->add_flag("--force", sweep_flags.force,
                  "retrain seeds whose directory holds another config");
  sweep
      ->add_option("--eval-seed", sweep_eval_seed,
                   "seed of the held-out starts every seed is evaluated on")
      ->capture_default_str();
  add_key_options(*sweep, sweep_flags);

  // ---- inspect
  inspect = app.add_subcommand("inspect", "describe a checkpoint or actor.bin");
  inspect->add_option("file", inspect_file, "actor.bin or a full checkpoint")->required();
  inspect->add_flag("--json", inspect_json, "print as JSON");
}

CommandLine CommandLineParser::Impl::parse(int argc, char** argv) {
  reset();
  CommandLine line;
  try {
    app.parse(argc, argv);  // CLI11 clears the results of an earlier parse first
  } catch (const CLI::CallForHelp& e) {
    line.exit_code = app.exit(e);
    return line;
  } catch (const CLI::CallForAllHelp& e) {
    line.exit_code = app.exit(e);
    return line;
  } catch (const CLI::Success& e) {
    line.exit_code = app.exit(e);
    return line;
  } catch (const CLI::ParseError& e) {
    if (prints_errors()) {
      std::fprintf(stderr, "formation: %s (see formation --help)\n", one_line(e.what()).c_str());
    }
    line.exit_code = 2;
    return line;
  }

  if (train->parsed()) {
    line.command = CommandLine::Command::train;
    TrainRequest& request = line.train;
    request.config = resolve_train_config(flags, *train);
    line.print_config = flags.print_config;
    request.resume = !flags.resume_dir.empty();
    request.out = request.resume ? flags.resume_dir : flags.out;
    request.force = flags.force;
    return line;
  }
  if (eval_cmd->parsed()) {
    line.command = CommandLine::Command::eval;
    line.eval = eval;
    EvalRequest& request = line.eval;
    request.checkpoint = eval_checkpoint;
    request.seed = parse_seed_flag("--seed", eval_seed);
    if (request.episodes < 1 || request.episodes > 1000000) {
      throw UsageError("--episodes = " + std::to_string(request.episodes) +
                       " is invalid; valid: [1, 1000000]");
    }
    if (eval_controller == "learned") {
      request.controller = ControllerChoice::learned;
    } else if (eval_controller == "analytic") {
      request.controller = ControllerChoice::analytic;
    } else {
      throw UsageError("--controller = '" + eval_controller +
                       "' is invalid; valid: learned|analytic");
    }
    if (request.threads < 1 || request.threads > 256) {
      throw UsageError("--threads = " + std::to_string(request.threads) +
                       " is invalid; valid: [1, 256]");
    }
    if (eval_backend == "omp") {
      request.backend = par::Backend::openmp;
    } else if (eval_backend == "tbb") {
      request.backend = par::Backend::tbb;
    } else {
      throw UsageError("--backend = '" + eval_backend + "' is invalid; valid: omp|tbb");
    }
    if (request.trajectory_episodes < 1 || request.trajectory_episodes > request.episodes) {
      throw UsageError("--trajectory-episodes = " + std::to_string(request.trajectory_episodes) +
                       " is invalid; valid: [1, " + std::to_string(request.episodes) + "]");
    }
    if (!eval_trajectories.empty()) request.trajectories = eval_trajectories;
    return line;
  }
  if (sweep->parsed()) {
    line.command = CommandLine::Command::sweep;
    SweepRequest& request = line.sweep;
    if (sweep_flags.options.at("seed")->count() > 0) {
      throw UsageError("--seed: a sweep takes --seeds LIST (valid: e.g. --seeds 1-8)");
    }
    request.seeds = parse_seed_list(sweep_seeds);
    request.config = resolve_train_config(sweep_flags, *sweep);
    request.out = sweep_flags.out;
    request.force = sweep_flags.force;
    request.eval_seed = parse_seed_flag("--eval-seed", sweep_eval_seed);
    return line;
  }
  if (inspect->parsed()) {
    line.command = CommandLine::Command::inspect;
    line.inspect_file = inspect_file;
    line.inspect_json = inspect_json;
    return line;
  }
  // require_subcommand(1) leaves no other outcome; a command line that still gets here is bad.
  line.exit_code = 2;
  return line;
}

CommandLineParser::CommandLineParser() : impl_(std::make_unique<Impl>()) {}
CommandLineParser::~CommandLineParser() = default;

CommandLine CommandLineParser::parse(int argc, char** argv) { return impl_->parse(argc, argv); }

int run_cli(int argc, char** argv) {
  try {
    CommandLine line = CommandLineParser().parse(argc, argv);
    switch (line.command) {
      case CommandLine::Command::exit:
        return line.exit_code;
      case CommandLine::Command::train: {
        TrainRequest& request = line.train;
        if (line.print_config) {
          std::fputs(to_toml(request.config).c_str(), stdout);
          return 0;
        }
        // Under mpirun the ranks share each update's gradient blocks (the weights of one
        // process).
        const MpiRanks ranks;
        request.ranks = &ranks;
        int code = 0;
        try {
          code = train_command(request);
        } catch (const UsageError& e) {
          // Every rank raised it together (train_command agrees before writing): rank 0 prints,
          // then all leave together, so that mpirun does not end rank 0 before it has printed.
          if (prints_errors()) std::fprintf(stderr, "formation: %s\n", one_line(e.what()).c_str());
          ranks.wait_for_all();
          return 2;
        } catch (const AgreedFailure& e) {
          if (prints_errors()) {
            std::fprintf(stderr, "formation: error: %s\n", one_line(e.what()).c_str());
          }
          ranks.wait_for_all();
          return 1;
        } catch (const std::exception& e) {
          if (ranks.size() == 1) throw;
          // One rank failed after the start (rank 0 could not write the run directory, memory):
          // the others wait in collectives for it, so it ends the whole job.
          std::fprintf(stderr, "formation: error (rank %d of %d): %s\n", ranks.rank(), ranks.size(),
                       one_line(e.what()).c_str());
          std::fflush(stderr);
          ranks.abort(1);
        }
        ranks.wait_for_all();  // the other ranks sleep while rank 0 writes and evaluates
        return code;
      }
      case CommandLine::Command::eval:
        return eval_command(line.eval);
      case CommandLine::Command::sweep:
        return sweep_command(line.sweep);
      case CommandLine::Command::inspect:
        return inspect_command(line.inspect_file, line.inspect_json);
    }
  } catch (const UsageError& e) {
    if (prints_errors()) std::fprintf(stderr, "formation: %s\n", one_line(e.what()).c_str());
    return 2;
  } catch (const std::exception& e) {
    if (prints_errors()) std::fprintf(stderr, "formation: error: %s\n", one_line(e.what()).c_str());
    return 1;
  }
  return 2;
}

}  // namespace formation::trainer
