// `formation sweep`: one training run per seed of a list, each evaluated on the same held-out
// starts, and the spread of the results over the seeds. Every seed's run is exactly
// `formation train --seed S` with the sweep's config (same actor.bin bits), in <out>/seed-<S>.
// Re-running the same command continues a sweep: finished seeds are kept, stopped ones resume
// from their latest checkpoint (the same bits as uninterrupted), missing ones start.
// Under mpirun the seeds are spread over the ranks (entry m to rank m mod ranks); the files are
// the same bytes for any number of ranks.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "formation/trainer/config.h"

namespace formation::trainer {

struct SweepRequest {
  TrainConfig config;  // every key but the seed (config.run.seed is ignored)
  std::vector<std::uint64_t> seeds;
  std::filesystem::path out = "runs/sweep";
  bool force = false;               // retrain seeds whose run directory holds another config
  std::uint64_t eval_seed = 12345;  // of the held-out starts shared by every seed
};

// The run directory of one seed.
std::filesystem::path seed_run_dir(const std::filesystem::path& out, std::uint64_t seed);

// Returns the exit code: 0 when every seed is trained and evaluated (sweep.json and sweep.csv
// written), 128 + signal when stopped by SIGINT/SIGTERM (re-run to continue), 1 when a seed
// failed. Throws UsageError before anything is written for bad directories.
int sweep_command(const SweepRequest& request);

}  // namespace formation::trainer
