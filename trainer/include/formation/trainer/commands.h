// The subcommands behind the CLI, callable from tests without a process.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/par/rank_group.h"
#include "formation/trainer/config.h"
#include "formation/trainer/learner.h"

namespace formation::trainer {

struct TrainRequest {
  TrainConfig config;
  std::filesystem::path out;
  bool resume = false;  // continue the run in `out` from its latest checkpoint
  bool force = false;   // train into a non-empty directory (its run files are replaced)
  // Evaluate the final actors on eval-episodes held-out starts and print the figures (off for
  // the runs of a sweep, which evaluates every seed on its own starts).
  bool closing_evaluation = true;
  // Progress: a live line on a terminal unless off (the ranks of a sweep share one output);
  // every line starts with the prefix.
  bool live_progress = true;
  std::string progress_prefix;
  // The ranks this run's updates are spread over (formation train under mpirun), or nullptr for
  // one process. Same weights either way; rank 0 alone writes the run directory and prints.
  const par::RankGroup* ranks = nullptr;
};
// Returns the exit code (0, or 128+signal when stopped by SIGINT/SIGTERM). Throws UsageError
// for bad files (before anything in the run directory is written).
int train_command(const TrainRequest& request);

enum class ControllerChoice { learned, analytic };
struct EvalRequest {
  std::filesystem::path checkpoint;  // actor.bin or a full checkpoint
  int episodes = 100;
  std::uint64_t seed = 12345;  // of the held-out initial states (stream evaluation)
  ControllerChoice controller = ControllerChoice::learned;
  std::optional<std::filesystem::path> trajectories;  // CSV of every step of every episode
  int trajectory_episodes = 1;                        // episodes written to the CSV
  bool json = false;
  int threads = 2;
  par::Backend backend = par::Backend::openmp;
  // "key=value" overrides of the environment keys read from the checkpoint (e.g. r-safe=0.6 to
  // draw the initial states with the design's minimum distance).
  std::vector<std::string> env_overrides;
};
int eval_command(const EvalRequest& request);

// actor.bin, or the actors of a full checkpoint. Throws UsageError naming the file when it is
// missing, truncated, corrupted or of another kind.
ActorExport load_actors(const std::filesystem::path& path);

// The same, with the learner's policy approximations when the file is a full checkpoint of an
// inferred-policies run (nullopt: an actor.bin, or a learner without them).
struct LoadedPolicies {
  ActorExport actors;
  std::optional<std::vector<PolicyApproximation>> approximations;
};
LoadedPolicies load_policies(const std::filesystem::path& path);

int inspect_command(const std::filesystem::path& file, bool json);

}  // namespace formation::trainer
