// One metrics.jsonl line per logging interval, and reading the file back on resume. Keys and
// their order are stable; docs/trainer.md lists them.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>

namespace formation::trainer {

struct MetricsLine {
  std::int64_t iteration = 0;
  std::int64_t env_steps = 0;     // formation-steps so far (B per iteration)
  std::int64_t episodes = 0;      // completed training episodes so far
  double episode_reward = 0;      // mean over episodes completed in the interval (team mean)
  double formation_error = 0;     // mean final formation error of those episodes [m]
  double collision_fraction = 0;  // fraction of those episodes with a collision (< r_col)
  double collisions_per_episode =
      0;                   // robot pairs closer than r_col, summed over steps, per episode
  double critic_loss = 0;  // means over the interval's updates
  double actor_loss = 0;
  double approx_loss = 0;              // inferred-policy fit (0 in known mode)
  double approx_distance = 0;          // how far the approximations are from the actors
  double noise_std = 0;                // exploration noise at the end of the interval
  double steps_per_second = 0;         // formation-steps per wall second in the interval
  std::int64_t interval_episodes = 0;  // episodes the means are over
};

std::string to_json(const MetricsLine& line);  // one line, without the newline

// For a resume from the checkpoint of last_iteration (>= 0): the lines of the metrics file at
// path whose "iteration" is <= last_iteration, byte for byte, each with its newline. A torn last
// line (no newline: killed mid-write) is dropped; a missing file reads as empty. Any other line
// that is not a JSON object with a non-negative integer "iteration" throws UsageError
// "<path>:<line>: ...".
std::string metrics_lines_through(const std::filesystem::path& path, std::int64_t last_iteration);
// The same over the file's text; `name` stands for the path in messages.
std::string metrics_lines_through(std::string_view text, const std::string& name,
                                  std::int64_t last_iteration);

// Appends lines, each written straight to the file (a kill loses at most a torn last line;
// resume drops it). A failed write throws FileWriteError naming the file: a full disk stops the
// run rather than leave a metrics file with holes.
class MetricsWriter {
 public:
  explicit MetricsWriter(const std::filesystem::path& path);
  ~MetricsWriter();
  MetricsWriter(const MetricsWriter&) = delete;
  MetricsWriter& operator=(const MetricsWriter&) = delete;
  void append(const MetricsLine& line);

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

}  // namespace formation::trainer
