#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/atomic_file.h"
#include "formation/core/build_info.h"
#include "formation/core/checkpoint_file.h"
#include "formation/core/sha256.h"
#include "formation/trainer/commands.h"
#include "formation/trainer/errors.h"
#include "formation/trainer/evaluation.h"
#include "formation/trainer/full_checkpoint.h"
#include "formation/trainer/metrics.h"
#include "formation/trainer/progress.h"
#include "formation/trainer/run_dir.h"
#include "formation/trainer/signals.h"
#include "formation/trainer/trainer_state.h"

namespace formation::trainer {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Writes the full checkpoint of the current iteration, rotates, then actor.bin.
void write_checkpoint(const RunPaths& paths, const TrainerState& state) {
  save_full_checkpoint(paths.checkpoint(state.counters.iteration), state);
  rotate_checkpoints(paths, state.config.run.keep_checkpoints);
  save_actor_export(paths.actor(), make_actor_export(state));
}

void remove_run_files(const RunPaths& paths) {
  std::error_code ec;
  fs::remove(paths.config(), ec);
  fs::remove(paths.metrics(), ec);
  fs::remove(paths.actor(), ec);
  fs::remove(paths.curve_png(), ec);
  fs::remove_all(paths.checkpoints(), ec);
}

bool python_with_matplotlib() {
  return std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0;
}

void plot_learning_curve(const RunPaths& paths, Progress& progress) {
  const std::string script = std::string(FORMATION_SOURCE_DIR) + "/tools/plot_run.py";
  std::error_code ec;
  if (!fs::exists(script, ec) || !python_with_matplotlib()) {
    progress.message(
        "warning: no learning-curve plot (needs /usr/bin/python3 with matplotlib and "
        "tools/plot_run.py)");
    return;
  }
  const std::string command = "/usr/bin/python3 '" + script + "' --metrics '" +
                              paths.metrics().string() + "' --out '" + paths.curve_png().string() +
                              "' >/dev/null 2>&1";
  if (std::system(command.c_str()) != 0) {
    progress.message("warning: tools/plot_run.py failed; no learning-curve plot");
  }
}

// Under ranks, the first error of any rank (in rank order) on every rank, "" when none: every
// rank checks the same files, and all must stop together before rank 0 writes anything.
std::string first_error_of(const par::RankGroup& ranks, const std::string& mine) {
  const auto size = static_cast<std::size_t>(ranks.size());
  std::vector<std::int64_t> lengths(size),
      ones(size, static_cast<std::int64_t>(sizeof(std::int64_t)));
  const std::int64_t my_length = static_cast<std::int64_t>(mine.size());
  ranks.allgather(std::as_bytes(std::span(&my_length, 1)),
                  std::as_writable_bytes(std::span(lengths)), ones);
  std::int64_t total = 0;
  for (std::int64_t n : lengths) total += n;
  if (total == 0) return {};
  std::string all(static_cast<std::size_t>(total), '\0');
  ranks.allgather(std::as_bytes(std::span(mine.data(), mine.size())),
                  std::as_writable_bytes(std::span(all.data(), all.size())), lengths);
  std::size_t at = 0;
  for (std::int64_t n : lengths) {
    if (n > 0) return all.substr(at, static_cast<std::size_t>(n));
    at += static_cast<std::size_t>(n);
  }
  return {};
}

}  // namespace

int train_command(const TrainRequest& request) {
  const RunPaths paths{request.out};
  const TrainConfig& config = request.config;
  // Spread over ranks only when there are several; rank 0 (the lead) writes and prints.
  const par::RankGroup* ranks =
      request.ranks != nullptr && request.ranks->size() > 1 ? request.ranks : nullptr;
  const bool lead = ranks == nullptr || ranks->rank() == 0;

  // ---- everything is checked before the run directory is touched
  std::optional<CheckpointEntry> latest;
  std::unique_ptr<TrainerState> state_owner;
  std::string kept_metrics;  // metrics.jsonl as the run continues it: empty for a new run
  std::string error;
  try {
    if (paths.dir.empty()) throw UsageError("--out: empty (valid: a directory path)");
    std::error_code ec;
    if (fs::exists(paths.dir, ec) && !fs::is_directory(paths.dir, ec)) {
      throw UsageError(paths.dir.string() + ": exists and is not a directory (valid: a directory)");
    }
    if (request.resume) {
      const auto list = list_checkpoints(paths);
      if (list.empty()) {
        throw UsageError(
            paths.checkpoints().string() +
            ": no checkpoint to resume from (valid: a run directory of formation train)");
      }
      latest = list.back();
    } else if (!request.force && !is_empty_or_missing(paths.dir)) {
      throw UsageError(paths.dir.string() +
                       ": not empty (valid: a new or empty directory; --resume continues a run, "
                       "--force replaces it)");
    }
    state_owner = std::make_unique<TrainerState>(config);
    if (latest) {
      try {
        load_full_checkpoint(latest->path, *state_owner);
      } catch (const CheckpointError& e) {
        throw UsageError(e.what());
      }
      if (state_owner->counters.iteration > config.run.iterations) {
        throw UsageError(
            "--iterations = " + std::to_string(config.run.iterations) + " is invalid; valid: >= " +
            std::to_string(state_owner->counters.iteration) + " (the checkpoint's iteration)");
      }
      // The lines logged after the checkpoint are logged again by the resumed run.
      if (lead)
        kept_metrics = metrics_lines_through(paths.metrics(), state_owner->counters.iteration);
    }
  } catch (const UsageError& e) {
    if (ranks == nullptr) throw;
    error = std::string("U") + e.what();  // the first letter keeps the kind through the exchange
  } catch (const std::exception& e) {
    if (ranks == nullptr) throw;
    error = std::string("E") + e.what();
  }
  // Also the barrier that keeps rank 0 from writing before every rank has read the checkpoint.
  if (ranks != nullptr) {
    const std::string first = first_error_of(*ranks, error);
    if (!first.empty()) {
      if (first[0] == 'U') throw UsageError(first.substr(1));
      throw AgreedFailure(first.substr(1));
    }
    // Every rank must run the same config and build, or the exchanges do not match (different
    // block counts) or the bits differ (another instruction set).
    const std::string identity = to_toml(config) + build_info::fingerprint;
    const std::string mine = sha256_hex(std::as_bytes(std::span(identity.data(), identity.size())));
    std::string all(mine.size() * static_cast<std::size_t>(ranks->size()), '\0');
    ranks->allgather(std::as_bytes(std::span(mine.data(), mine.size())),
                     std::as_writable_bytes(std::span(all.data(), all.size())),
                     std::vector<std::int64_t>(static_cast<std::size_t>(ranks->size()),
                                               static_cast<std::int64_t>(mine.size())));
    for (int r = 1; r < ranks->size(); ++r) {
      if (all.compare(static_cast<std::size_t>(r) * mine.size(), mine.size(), all, 0,
                      mine.size()) != 0) {
        throw UsageError("rank " + std::to_string(r) +
                         " runs another config or build than rank 0 (valid: the same binary, "
                         "flags and config file on every rank)");
      }
    }
  }
  TrainerState& state = *state_owner;

  // ---- from here on the run directory is written (by the lead only)
  std::optional<MetricsWriter> metrics;
  if (lead) {
    fs::create_directories(paths.dir);
    if (!request.resume && request.force) remove_run_files(paths);
    fs::create_directories(paths.checkpoints());
    // What a killed write left (--resume, --force, or a sweep continuing the seed).
    remove_leftover_temporaries(paths);
    write_file_atomically(paths.config(), to_toml(config));
    write_file_atomically(paths.metrics(), kept_metrics);
    metrics.emplace(paths.metrics());
  }

  install_stop_handlers();
  const bool live = request.live_progress && Progress::stream_is_terminal(stdout);
  Progress progress(lead ? stdout : nullptr, live, config.run.iterations, request.progress_prefix);
  {
    const std::string spread =
        ranks != nullptr ? ", each update over " + std::to_string(ranks->size()) + " ranks" : "";
    char line[640];
    std::snprintf(line, sizeof(line),
                  "formation train: %s %s from iteration %lld to %lld, B = %d formations, U = %d, "
                  "%d thread(s) %s, %s kernels%s",
                  request.resume ? "resuming" : "training", paths.dir.c_str(),
                  static_cast<long long>(state.counters.iteration),
                  static_cast<long long>(config.run.iterations), config.run.formations,
                  config.run.updates_per_iteration, config.run.threads,
                  std::string(par::to_string(config.run.backend)).c_str(),
                  to_string(resolve_kernel_isa(config.run.kernel_isa)), spread.c_str());
    progress.message(line);
  }

  const auto t0 = Clock::now();
  const std::int64_t start_iteration = state.counters.iteration;
  auto interval_start = t0;
  std::int64_t interval_steps = 0;
  MetricsLine latest_line;
  std::int64_t last_checkpoint = request.resume ? state.counters.iteration : -1;
  int stop_signal = 0;

  while (state.counters.iteration < config.run.iterations) {
    const std::string diverged = train_iteration(state, ranks);
    if (!diverged.empty()) {
      // Every rank got the same bits, so all stop here together (the CLI prints once). The run
      // directory is left as the last checkpoint wrote it: no checkpoint or actor.bin of the
      // diverged state, and metrics.jsonl cut back to that checkpoint, as --resume would.
      std::string kept = "no checkpoint was written before it";
      if (last_checkpoint >= 0) {
        kept =
            "the last good checkpoint " + paths.checkpoint(last_checkpoint).string() + " is kept";
      }
      if (metrics) {
        metrics.reset();
        write_file_atomically(
            paths.metrics(),
            metrics_lines_through(paths.metrics(), std::max<std::int64_t>(last_checkpoint, 0)));
      }
      throw AgreedFailure("training diverged at iteration " +
                          std::to_string(state.counters.iteration) + ": " + diverged + "; " + kept);
    }
    interval_steps += config.run.formations;
    const std::int64_t it = state.counters.iteration;
    if (it % config.run.log_every == 0) {
      const double dt = seconds_since(interval_start);
      latest_line = close_window(state, dt > 0 ? static_cast<double>(interval_steps) / dt : 0.0);
      if (metrics) metrics->append(latest_line);
      progress.log(latest_line, seconds_since(t0), start_iteration);
      interval_start = Clock::now();
      interval_steps = 0;
    }
    if (it % config.run.checkpoint_every == 0) {
      if (lead) write_checkpoint(paths, state);
      last_checkpoint = it;
    }
    progress.tick(it, latest_line, seconds_since(t0), start_iteration);
    stop_signal = stop_requested();
    // A signal reaches the ranks at different moments: all stop after the same iteration.
    if (ranks != nullptr && ranks->any(stop_signal != 0) && stop_signal == 0) {
      stop_signal = SIGTERM;
    }
    if (stop_signal != 0) break;
  }
  if (!lead) return stop_signal != 0 ? 128 + stop_signal : 0;
  if (last_checkpoint != state.counters.iteration) {
    write_checkpoint(paths, state);
  } else if (state.counters.iteration == start_iteration) {
    // A resume of a finished run: actor.bin may be missing or older than the checkpoint (a
    // stop between the two atomic writes), so it is exported again from the checkpoint.
    save_actor_export(paths.actor(), make_actor_export(state));
  }
  progress.finish();
  const double wall = seconds_since(t0);
  {
    char line[512];
    std::snprintf(line, sizeof(line),
                  "%s at iteration %lld after %.1f s: %lld env steps, %lld episodes, %lld updates; "
                  "wrote %s",
                  stop_signal ? "stopped by signal" : "done",
                  static_cast<long long>(state.counters.iteration), wall,
                  static_cast<long long>(state.counters.env_steps),
                  static_cast<long long>(state.counters.episodes),
                  static_cast<long long>(state.counters.updates), paths.actor().c_str());
    progress.message(line);
  }
  if (stop_signal != 0) {
    progress.message(("resume with: formation train --resume " + paths.dir.string()).c_str());
    return 128 + stop_signal;
  }
  if (request.closing_evaluation && config.run.eval_episodes > 0) {
    const ActorExport actors = make_actor_export(state);
    const ControllerFigures f =
        evaluate_controller(state.executor, config.env, &actors, EvalController::learned,
                            config.run.eval_episodes, config.run.seed);
    progress.message(("held-out: " + figures_text(f)).c_str());
  }
  if (config.run.plot) plot_learning_curve(paths, progress);
  return 0;
}

}  // namespace formation::trainer
