#include <algorithm>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "formation/core/atomic_file.h"
#include "formation/core/sha256.h"
#include "formation/trainer/commands.h"
#include "formation/trainer/errors.h"
#include "formation/trainer/evaluation.h"
#include "formation/trainer/full_checkpoint.h"
#include "formation/trainer/mpi_ranks.h"
#include "formation/trainer/run_dir.h"
#include "formation/trainer/signals.h"
#include "formation/trainer/sweep.h"
#include "formation/trainer/sweep_summary.h"

namespace formation::trainer {
namespace {

enum class SeedStart { fresh, replace, resume, finished };

const char* to_string(SeedStart s) {
  switch (s) {
    case SeedStart::fresh:
      return "training";
    case SeedStart::replace:
      return "training (replacing the directory's run files)";
    case SeedStart::resume:
      return "resuming from its latest checkpoint";
    case SeedStart::finished:
      return "trained earlier, evaluating";
  }
  return "?";
}

struct SeedPlan {
  std::uint64_t seed = 0;
  RunPaths paths;
  TrainConfig config;
  SeedStart start = SeedStart::fresh;
};

// The run of one seed: the sweep's config with that seed, the config.toml of `formation train
// --seed S` with the same keys.
TrainConfig seed_config(const TrainConfig& base, std::uint64_t seed) {
  TrainConfig c = base;
  c.run.seed = seed;
  return c;
}

// The config's `key = value` pairs without the keys `drop` names.
std::vector<std::string> config_lines(const TrainConfig& c, bool (*drop)(std::string_view key)) {
  std::vector<std::string> lines;
  for (const auto& [key, value] : value_texts(c)) {
    if (!drop(key)) lines.push_back(key + " = " + value);
  }
  return lines;
}

// What a seed's directory must hold to be continued: the config without the keys --resume may
// change (threads, backend, plot and eval-episodes change no trained bit; iterations only how
// far a run goes).
std::vector<std::string> continuable_lines(const TrainConfig& c) {
  return config_lines(c, [](std::string_view key) { return may_change_on_resume(key); });
}

// What the sweep's results depend on, hashed into sweep.json's config_sha256: the config's
// `key = value` lines in config.toml order, without the seed and the keys --resume may change
// but the iterations.
std::string result_text(const TrainConfig& c) {
  std::string out;
  for (const KeyDescription& k : describe_keys(c)) {
    if (k.key == "seed" || (k.key != "iterations" && may_change_on_resume(k.key))) continue;
    out += k.key + " = " + k.value + "\n";
  }
  return out;
}

// True for what a run stopped before its first config.toml leaves behind: nothing but leftover
// temporaries (atomic_file.h) and an empty or temporary-only checkpoints/.
bool only_leftovers(const fs::path& dir) {
  const auto temporary = [](const fs::directory_entry& e) {
    return e.is_regular_file() && is_leftover_temporary(e.path().filename().string());
  };
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    if (temporary(e)) continue;
    if (e.is_directory() && e.path().filename() == "checkpoints") {
      for (const fs::directory_entry& c : fs::directory_iterator(e.path())) {
        if (!temporary(c)) return false;
      }
      continue;
    }
    return false;
  }
  return true;
}

// The first line where two configs differ; empty when they do not.
std::pair<std::string, std::string> first_difference(const std::vector<std::string>& ours,
                                                     const std::vector<std::string>& theirs) {
  for (std::size_t i = 0; i < std::max(ours.size(), theirs.size()); ++i) {
    const std::string x = i < ours.size() ? ours[i] : "(nothing)";
    const std::string y = i < theirs.size() ? theirs[i] : "(nothing)";
    if (x != y) return {x, y};
  }
  return {};
}

SeedPlan plan_seed(const TrainConfig& base, const fs::path& out, std::uint64_t seed, bool force) {
  SeedPlan plan;
  plan.seed = seed;
  plan.paths = RunPaths{seed_run_dir(out, seed)};
  plan.config = seed_config(base, seed);
  const fs::path& dir = plan.paths.dir;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) {
    throw UsageError(dir.string() + ": exists and is not a directory (valid: a directory)");
  }
  if (is_empty_or_missing(dir)) return plan;
  // --force replaces only what cannot be continued: leftovers, a foreign directory, another
  // config, a damaged checkpoint. A seed with the sweep's config is kept or resumed.
  const auto replace_or_refuse = [&](const std::string& why) {
    if (!force) throw UsageError(why);
    plan.start = SeedStart::replace;
    return plan;
  };
  if (only_leftovers(dir)) {  // stopped before its first config.toml: nothing to continue
    plan.start = SeedStart::replace;
    return plan;
  }
  if (!fs::is_regular_file(plan.paths.config(), ec)) {
    return replace_or_refuse(dir.string() +
                             ": not empty and holds no config.toml (valid: an empty directory or "
                             "a run of this sweep; --force replaces it)");
  }
  const auto differs = [&](const std::string& theirs_text, const std::string& where) {
    TrainConfig theirs_config;
    try {
      theirs_config = config_from_toml_text(theirs_text, where);
    } catch (const UsageError& e) {
      return std::string(e.what()) + " (--force retrains the seed)";
    }
    const auto [ours, theirs] =
        first_difference(continuable_lines(plan.config), continuable_lines(theirs_config));
    if (ours.empty() && theirs.empty()) return std::string();
    return where + ": has '" + theirs + "' where this sweep has '" + ours +
           "' (valid: the sweep's own config; --force retrains the seed)";
  };
  const std::vector<std::byte> bytes = read_file_bytes(plan.paths.config());
  const std::string config_text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (const std::string why = differs(config_text, plan.paths.config().string()); !why.empty()) {
    return replace_or_refuse(why);
  }
  const auto checkpoints = list_checkpoints(plan.paths);
  if (checkpoints.empty()) {  // stopped before its first checkpoint: nothing to continue
    plan.start = SeedStart::replace;
    return plan;
  }
  const std::int64_t latest = checkpoints.back().iteration;
  if (latest > base.run.iterations) {
    throw UsageError(dir.string() + ": trained to iteration " + std::to_string(latest) +
                     ", beyond --iterations = " + std::to_string(base.run.iterations) +
                     " (valid: >= " + std::to_string(latest) + ")");
  }
  // The checkpoint to continue from is validated now (header, sizes, checksum) and must hold
  // the same config, so that no seed fails at its turn after others have trained.
  const fs::path& latest_path = checkpoints.back().path;
  try {
    const CheckpointMeta meta = read_checkpoint_meta(latest_path);
    if (const std::string why = differs(meta.config_toml, latest_path.string()); !why.empty()) {
      return replace_or_refuse(why);
    }
  } catch (const CheckpointError& e) {
    return replace_or_refuse(std::string(e.what()) + " (--force retrains the seed)");
  }
  plan.start = SeedStart::resume;
  if (latest == base.run.iterations && fs::is_regular_file(plan.paths.actor(), ec)) {
    try {
      if (load_actors(plan.paths.actor()).iteration == static_cast<std::uint64_t>(latest)) {
        plan.start = SeedStart::finished;
      }
    } catch (const UsageError&) {
      // A damaged actor.bin: resuming rewrites it from the checkpoint.
    }
  }
  return plan;
}

// One seed's result as it travels from its rank to rank 0: plain fields, fixed size.
enum class SeedStatus : std::int32_t { done = 0, stopped = 1, failed = 2 };
struct SeedReport {
  std::uint64_t entry = 0;  // index in --seeds
  std::uint64_t seed = 0;
  std::int64_t iteration = 0;
  SeedStatus status = SeedStatus::done;
  std::int32_t signal = 0;
  std::int32_t episodes = 0;
  std::int32_t padding = 0;
  double figures[10] = {};
  char sha256[72] = {};
  char message[240] = {};
};
static_assert(std::is_trivially_copyable_v<SeedReport>);

void pack_figures(const ControllerFigures& f, SeedReport& r) {
  r.episodes = f.episodes;
  const double values[10] = {f.mean_final_error,       f.p95_final_error,
                             f.fraction_under_0_2,     f.collision_fraction,
                             f.min_distance,           f.fraction_in_formation,
                             f.time_to_formation_mean, f.time_to_formation_median,
                             f.time_to_formation_p95,  f.mean_return};
  std::memcpy(r.figures, values, sizeof(values));
}

ControllerFigures unpack_figures(const SeedReport& r) {
  ControllerFigures f;
  f.controller = to_string(EvalController::learned);
  f.episodes = r.episodes;
  f.mean_final_error = r.figures[0];
  f.p95_final_error = r.figures[1];
  f.fraction_under_0_2 = r.figures[2];
  f.collision_fraction = r.figures[3];
  f.min_distance = r.figures[4];
  f.fraction_in_formation = r.figures[5];
  f.time_to_formation_mean = r.figures[6];
  f.time_to_formation_median = r.figures[7];
  f.time_to_formation_p95 = r.figures[8];
  f.mean_return = r.figures[9];
  return f;
}

void copy_text(char* to, std::size_t size, const std::string& from) {
  const std::size_t n = std::min(size - 1, from.size());
  std::memcpy(to, from.data(), n);
  to[n] = '\0';
}

SeedReport run_seed(const SeedPlan& plan, std::size_t entry, int eval_episodes,
                    std::uint64_t eval_seed, bool shared_output) {
  SeedReport report;
  report.entry = entry;
  report.seed = plan.seed;
  try {
    // A seed that trains removes them again in train_command; a finished one only here.
    remove_leftover_temporaries(plan.paths);
    if (plan.start != SeedStart::finished) {
      TrainRequest train;
      train.config = plan.config;
      train.out = plan.paths.dir;
      train.resume = plan.start == SeedStart::resume;
      train.force = plan.start == SeedStart::replace;
      train.closing_evaluation = false;  // the sweep evaluates every seed on its own starts
      // Several ranks print into one output: plain lines, each naming its seed.
      train.live_progress = !shared_output;
      train.progress_prefix = "seed " + std::to_string(plan.seed) + ": ";
      const int code = train_command(train);
      if (code != 0) {
        report.status = SeedStatus::stopped;
        report.signal = code - 128;
        return report;
      }
    }
    const ActorExport actors = load_actors(plan.paths.actor());
    const par::Executor executor({plan.config.run.threads, plan.config.run.backend});
    pack_figures(evaluate_controller(executor, plan.config.env, &actors, EvalController::learned,
                                     eval_episodes, eval_seed),
                 report);
    report.iteration = static_cast<std::int64_t>(actors.iteration);
    copy_text(report.sha256, sizeof(report.sha256), sha256_file_hex(plan.paths.actor()));
  } catch (const std::exception& e) {
    report.status = SeedStatus::failed;
    std::string message = e.what();
    std::replace(message.begin(), message.end(), '\n', ' ');
    copy_text(report.message, sizeof(report.message), message);
  }
  return report;
}

// Rank 0: the reports of every rank, then sweep.json and sweep.csv when every seed is done.
int summarise(const SweepRequest& request, const std::vector<std::vector<std::byte>>& gathered,
              std::size_t n) {
  int code = 0;
  std::vector<SeedReport> reports(n);
  std::vector<bool> reported(n, false);
  for (const auto& part : gathered) {
    if (part.size() % sizeof(SeedReport) != 0) throw std::runtime_error("sweep: torn report");
    for (std::size_t at = 0; at < part.size(); at += sizeof(SeedReport)) {
      SeedReport r;
      std::memcpy(&r, part.data() + at, sizeof(r));
      if (r.entry >= n || reported[r.entry]) throw std::runtime_error("sweep: bad report");
      reports[r.entry] = r;
      reported[r.entry] = true;
    }
  }
  int stop_signal = 0;
  bool failed = false;
  for (std::size_t m = 0; m < n; ++m) {
    const SeedReport& r = reports[m];
    if (!reported[m]) throw std::runtime_error("sweep: a seed was not reported");
    if (r.status == SeedStatus::stopped) {
      stop_signal = r.signal;
      std::printf("formation sweep: seed %llu stopped by signal %d\n",
                  static_cast<unsigned long long>(r.seed), r.signal);
    } else if (r.status == SeedStatus::failed) {
      failed = true;
      std::fprintf(stderr, "formation sweep: seed %llu failed: %s\n",
                   static_cast<unsigned long long>(r.seed), r.message);
    }
  }
  if (failed) {
    code = 1;
  } else if (stop_signal != 0) {
    std::printf("formation sweep: stopped; the same command continues the sweep\n");
    code = 128 + stop_signal;
  } else {
    SweepSummary summary;
    summary.eval_episodes = request.config.run.eval_episodes;
    summary.eval_seed = request.eval_seed;
    const std::string config_text = result_text(request.config);
    summary.config_sha256 =
        sha256_hex(std::as_bytes(std::span<const char>(config_text.data(), config_text.size())));
    for (const SeedReport& r : reports) {
      summary.runs.push_back({r.seed, r.iteration, r.sha256, unpack_figures(r)});
    }
    const par::Executor executor({request.config.run.threads, request.config.run.backend});
    summary.analytic =
        evaluate_controller(executor, request.config.env, nullptr, EvalController::analytic,
                            summary.eval_episodes, summary.eval_seed);
    summary.analytic_avoidance = evaluate_controller(executor, request.config.env, nullptr,
                                                     EvalController::analytic_avoidance,
                                                     summary.eval_episodes, summary.eval_seed);
    fs::create_directories(request.out);
    write_file_atomically(request.out / "sweep.json", sweep_json(summary));
    write_file_atomically(request.out / "sweep.csv", sweep_csv(summary));
    std::printf("formation sweep: %zu seeds, wrote %s and sweep.csv\n%s", n,
                (request.out / "sweep.json").c_str(), sweep_table(summary).c_str());
  }
  std::fflush(stdout);
  return code;
}

}  // namespace

fs::path seed_run_dir(const fs::path& out, std::uint64_t seed) {
  return out / ("seed-" + std::to_string(seed));
}

int sweep_command(const SweepRequest& request) {
  if (request.seeds.empty()) throw UsageError("--seeds: empty (valid: e.g. 1-8)");
  if (request.out.empty()) throw UsageError("--out: empty (valid: a directory path)");
  if (request.config.run.eval_episodes < 1) {
    throw UsageError("eval-episodes = " + std::to_string(request.config.run.eval_episodes) +
                     " is invalid for a sweep (every seed is evaluated); valid: [1, 100000]");
  }
  const MpiRanks ranks;  // joins MPI under mpirun, before anything else is looked at

  // Every rank plans every seed (the same files give the same plans) and the ranks agree before
  // anything is written: one bad directory stops all of them, with one line from rank 0.
  std::vector<SeedPlan> plans;
  std::string plan_error;
  try {
    std::error_code ec;
    if (fs::exists(request.out, ec) && !fs::is_directory(request.out, ec)) {
      throw UsageError(request.out.string() +
                       ": exists and is not a directory (valid: a directory)");
    }
    for (const std::uint64_t seed : request.seeds) {
      plans.push_back(plan_seed(request.config, request.out, seed, request.force));
    }
  } catch (const UsageError& e) {
    plan_error = e.what();
  } catch (const std::exception& e) {
    plan_error = std::string("error: ") + e.what();
  }
  const std::string first_error = ranks.first_text_at_root(plan_error);
  if (ranks.broadcast_from_root(first_error.empty() ? 0 : 2) != 0) {
    if (ranks.rank() == 0) throw UsageError(first_error);
    return 2;
  }
  // A sweep.json of an earlier, shorter or different sweep would no longer match the seeds'
  // directories once they train: it goes now and comes back when every seed is done.
  if (ranks.rank() == 0) {
    std::error_code ec;
    fs::remove(request.out / "sweep.json", ec);
    fs::remove(request.out / "sweep.csv", ec);
    formation::remove_leftover_temporaries(request.out);
  }

  install_stop_handlers();
  const std::size_t n = plans.size();
  std::vector<SeedReport> mine;
  for (std::size_t m = 0; m < n; ++m) {
    if (!ranks.owns(m)) continue;
    if (const int sig = stop_requested(); sig != 0) {
      SeedReport stopped;
      stopped.entry = m;
      stopped.seed = plans[m].seed;
      stopped.status = SeedStatus::stopped;
      stopped.signal = sig;
      mine.push_back(stopped);
      continue;
    }
    std::printf("formation sweep: seed %llu (%zu of %zu, rank %d of %d): %s\n",
                static_cast<unsigned long long>(plans[m].seed), m + 1, n, ranks.rank(),
                ranks.size(), to_string(plans[m].start));
    std::fflush(stdout);
    mine.push_back(run_seed(plans[m], m, request.config.run.eval_episodes, request.eval_seed,
                            ranks.size() > 1));
  }

  ranks.wait_for_all();  // sleeps rather than spinning in the gather while others train
  const auto* bytes = reinterpret_cast<const std::byte*>(mine.data());
  const auto gathered = ranks.gather_at_root({bytes, mine.size() * sizeof(SeedReport)});
  int code = 0;
  if (ranks.rank() == 0) {
    // Whatever happens here, rank 0 must reach the broadcast below: the other ranks wait in it.
    try {
      code = summarise(request, gathered, n);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "formation: error: %s\n", e.what());
      code = 1;
    }
  }
  return ranks.broadcast_from_root(code);
}

}  // namespace formation::trainer
