// What a seed sweep produced: each seed's actor and its figures on the same held-out starts, the
// spread of those figures over the seeds, and the analytic baselines on those starts. Formatted
// as sweep.json, sweep.csv and the printed table; none of it holds a wall time or a rank count,
// so the files of one sweep are the same bytes however many processes ran it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "formation/trainer/evaluation.h"

namespace formation::trainer {

struct SeedOutcome {
  std::uint64_t seed = 0;
  std::int64_t iteration = 0;  // of the exported actor
  std::string actor_sha256;    // of the seed's actor.bin
  ControllerFigures learned;   // on the sweep's held-out starts
};

// Mean, sample standard deviation (0 for one value), minimum, median (mean of the middle two for
// an even count) and maximum of `count` values; all -1 when count is 0.
struct Spread {
  int count = 0;
  double mean = -1;
  double std = -1;
  double min = -1;
  double median = -1;
  double max = -1;
};
Spread spread_of(std::vector<double> values);

struct SweepSummary {
  std::vector<SeedOutcome> runs;  // in the order of --seeds
  int eval_episodes = 0;
  std::uint64_t eval_seed = 0;
  std::string config_sha256;  // of the sweep's config.toml (every key but seed)
  ControllerFigures analytic;
  ControllerFigures analytic_avoidance;
};

// The figures whose spread is reported, by the keys of formation eval --json. Time to formation
// is spread over the seeds whose policy got there (its value is -1 otherwise).
struct SpreadMetric {
  const char* key;
  double (*of)(const ControllerFigures&);
};
const std::vector<SpreadMetric>& spread_metrics();
Spread spread_of_metric(const SweepSummary& summary, const SpreadMetric& metric);

std::string sweep_json(const SweepSummary& summary);
std::string sweep_csv(const SweepSummary& summary);
std::string sweep_table(const SweepSummary& summary);

}  // namespace formation::trainer
