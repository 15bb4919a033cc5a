// What a run directory and the process table must hold once a run has ended, however it ended:
// the uninterrupted run's metrics, no temporary of an atomic write, no process still at work.
#pragma once

#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "formation/core/atomic_file.h"
#include "formation/trainer/run_dir.h"
#include "process_helpers.h"

namespace formation::trainer::testing {

// metrics.jsonl without the wall-clock field, which is the only one allowed to differ.
inline std::string metrics_without_speed(const fs::path& p) {
  std::stringstream lines(read_text(p));
  std::string out;
  std::string line;
  while (std::getline(lines, line)) {
    const auto at = line.find(",\"steps_per_second\":");
    out += (at == std::string::npos ? line : line.substr(0, at)) + "\n";
  }
  return out;
}

// The names in dir, sorted.
inline std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// The leftover temporaries of a run directory and its checkpoints/, as "dir/name".
inline std::vector<std::string> leftovers_of(const fs::path& run) {
  std::vector<std::string> out;
  for (const fs::path& dir : {run, run / "checkpoints"}) {
    if (!fs::is_directory(dir)) continue;
    for (const std::string& name : names_in(dir)) {
      if (is_leftover_temporary(name)) out.push_back(dir.filename().string() + "/" + name);
    }
  }
  return out;
}

// Every temporary anywhere under dir (a sweep's seed directories too), by path; also names with
// ".tmp-" that is_leftover_temporary would not take for one.
inline std::vector<std::string> leftover_temporaries(const fs::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (is_leftover_temporary(name) || name.find(".tmp-") != std::string::npos) {
      found.push_back(it->path().string());
    }
  }
  return found;
}

// True when the run directory holds its four entries and checkpoints/ nothing but checkpoints:
// no temporary of any name.
inline ::testing::AssertionResult holds_only_run_files(const fs::path& run) {
  const std::vector<std::string> expected = {"actor.bin", "checkpoints", "config.toml",
                                             "metrics.jsonl"};
  const std::vector<std::string> names = names_in(run);
  std::string listing;
  for (const std::string& n : names) listing += " " + n;
  if (names != expected) return ::testing::AssertionFailure() << run << " holds" << listing;
  const std::vector<std::string> in_checkpoints = names_in(run / "checkpoints");
  if (in_checkpoints.size() != list_checkpoints(RunPaths{run}).size()) {
    std::string all;
    for (const std::string& n : in_checkpoints) all += " " + n;
    return ::testing::AssertionFailure() << run << "/checkpoints holds" << all;
  }
  return ::testing::AssertionSuccess();
}

// The processes, other than this test, whose command line names `run` (a rank left behind).
inline std::vector<pid_t> processes_naming(const fs::path& run) {
  std::vector<pid_t> pids;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = std::stoi(name);
    if (pid == ::getpid()) continue;
    std::string cmdline = read_text(entry.path() / "cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find(run.string()) != std::string::npos) pids.push_back(pid);
  }
  return pids;
}

// processes_naming(run) once it is empty or `limit` has passed: processes whose launcher was
// killed end on their own, a little later.
inline std::vector<pid_t> processes_naming_after(const fs::path& run,
                                                 std::chrono::milliseconds limit) {
  const auto until = std::chrono::steady_clock::now() + limit;
  std::vector<pid_t> left = processes_naming(run);
  while (!left.empty() && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    left = processes_naming(run);
  }
  return left;
}

}  // namespace formation::trainer::testing
