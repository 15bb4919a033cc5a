// Progress output: on a terminal one live line redrawn with \r (iteration, steps/s, reward,
// formation error, ETA); otherwise a plain log line per logging interval.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "formation/trainer/metrics.h"

namespace formation::trainer {

class Progress {
 public:
  // live: redraw one line (stdout is a terminal); otherwise plain lines. `prefix` starts every
  // line (e.g. "seed 3: " for the runs of a sweep, whose ranks share one output). out nullptr:
  // prints nothing (the ranks other than 0 of a training run).
  Progress(std::FILE* out, bool live, std::int64_t total_iterations, std::string prefix = {});
  static bool stream_is_terminal(std::FILE* out);
  // Called after every iteration with the latest completed metrics (live mode redraws at most
  // ~5 times a second).
  void tick(std::int64_t iteration, const MetricsLine& latest, double seconds_elapsed,
            std::int64_t start_iteration);
  // Called once per logging interval.
  void log(const MetricsLine& line, double seconds_elapsed, std::int64_t start_iteration);
  void finish();
  void message(const char* text);  // a line that does not break the live display

 private:
  std::FILE* out_;
  bool live_;
  std::int64_t total_;
  std::string prefix_;
  double last_draw_ = -1;
  bool dirty_ = false;
};

}  // namespace formation::trainer
