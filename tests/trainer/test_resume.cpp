// Exact resume: K iterations, stop, resume to 2K gives the actor.bin of an uninterrupted 2K run;
// also when a real training process is killed with SIGKILL at random moments, and every time the
// latest checkpoint loads.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <thread>

#include "formation/core/rng.h"
#include "formation/trainer/run_dir.h"
#include "process_helpers.h"

namespace formation::trainer::testing {
namespace {

// metrics.jsonl without the wall-clock field, which is the only one allowed to differ.
std::string metrics_without_speed(const fs::path& p) {
  std::string text = read_text(p);
  std::string out;
  std::stringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    const auto at = line.find(",\"steps_per_second\":");
    out += (at == std::string::npos ? line : line.substr(0, at)) + "\n";
  }
  return out;
}

TEST(TrainerResume, StopAndResumeEqualsUninterrupted) {
  const fs::path full = fresh_dir("resume_full");
  const fs::path split = fresh_dir("resume_split");
  ASSERT_EQ(run(tiny_run(full, 60)).exit_code, 0);
  ASSERT_EQ(run(tiny_run(split, 30)).exit_code, 0);
  const RunResult resumed = run({"train", "--resume", split.string(), "--iterations", "60"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(sha(full / "actor.bin"), sha(split / "actor.bin"));
  EXPECT_EQ(metrics_without_speed(full / "metrics.jsonl"),
            metrics_without_speed(split / "metrics.jsonl"));
  EXPECT_EQ(count_lines(read_text(full / "metrics.jsonl")), 12);
}

// A stop between the checkpoint's and actor.bin's atomic writes leaves a finished run without
// its (newest) actor.bin: resuming it to the same iteration exports it again, with the same bits.
TEST(TrainerResume, ResumingAFinishedRunRestoresItsActor) {
  const fs::path out = fresh_dir("resume_finished");
  ASSERT_EQ(run(tiny_run(out, 30)).exit_code, 0);
  const std::string expected = sha(out / "actor.bin");
  ASSERT_TRUE(fs::remove(out / "actor.bin"));
  const RunResult resumed = run({"train", "--resume", out.string(), "--iterations", "30"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  ASSERT_TRUE(fs::exists(out / "actor.bin"));
  EXPECT_EQ(sha(out / "actor.bin"), expected);
}

TEST(TrainerResume, SigintWritesACheckpointAndResumes) {
  const fs::path full = fresh_dir("sigint_full");
  const fs::path cut = fresh_dir("sigint_cut");
  ASSERT_EQ(run(tiny_run(full, 200)).exit_code, 0);
  const pid_t pid = spawn(tiny_run(cut, 200), cut.string() + ".out", cut.string() + ".err");
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  ::kill(pid, SIGINT);
  const int code = wait_exit(pid);
  EXPECT_TRUE(code == 128 + SIGINT || code == 0) << code;  // 0 when it finished first
  const RunResult resumed = run({"train", "--resume", cut.string(), "--iterations", "200"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(sha(full / "actor.bin"), sha(cut / "actor.bin"));
}

TEST(TrainerResume, SigkillAtRandomMomentsThenResumeEqualsUninterrupted) {
  const int iterations = 300;
  const fs::path full = fresh_dir("kill_full");
  const fs::path killed = fresh_dir("kill_run");
  const auto started = std::chrono::steady_clock::now();
  ASSERT_EQ(run(tiny_run(full, iterations)).exit_code, 0);
  // Kill moments are drawn relative to how long the whole run takes on this machine, so that
  // the first one lands inside the run on a fast idle machine as on a loaded one.
  const auto full_ms = std::max<std::int64_t>(
      20, std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() -
                                                                 started)
              .count());

  // Random moments on purpose (any moment must be safe); the seed is printed so that a failure
  // can be replayed with FORMATION_KILL_SEED.
  const char* fixed_seed = std::getenv("FORMATION_KILL_SEED");
  const std::uint64_t seed =
      fixed_seed != nullptr ? std::stoull(fixed_seed) : std::random_device{}();
  std::printf("SIGKILL moments from FORMATION_KILL_SEED=%llu\n",
              static_cast<unsigned long long>(seed));
  rng::Lane pick(seed, rng::Stream::test, 0);
  std::vector<std::string> args = tiny_run(killed, iterations);
  std::int64_t last_seen = -1;
  int kills = 0;
  for (int round = 0; round < 4; ++round) {
    // Round 0 within the first half of the run (it must be killed), later rounds anywhere.
    const double fraction = round == 0 ? 0.05 + 0.45 * static_cast<double>(pick.next_uniform01())
                                       : 0.05 + 0.9 * static_cast<double>(pick.next_uniform01());
    const int delay = static_cast<int>(fraction * static_cast<double>(full_ms));
    const pid_t pid = spawn(args, killed.string() + ".out", killed.string() + ".err");
    std::this_thread::sleep_for(std::chrono::milliseconds(delay));
    ::kill(pid, SIGKILL);
    const int code = wait_exit(pid);
    if (code == 128 + SIGKILL) ++kills;
    // The latest checkpoint always loads (inspect validates every byte of it).
    const auto list = list_checkpoints(RunPaths{killed});
    if (!list.empty()) {
      const RunResult inspect = run({"inspect", list.back().path.string()});
      EXPECT_EQ(inspect.exit_code, 0)
          << "round " << round << " after " << delay << " ms: " << inspect.err;
      EXPECT_GE(list.back().iteration, last_seen);
      last_seen = list.back().iteration;
      args = {"train", "--resume", killed.string(), "--iterations", std::to_string(iterations)};
    } else {
      // Killed before the first checkpoint: start over.
      fs::remove_all(killed);
      args = tiny_run(killed, iterations);
    }
  }
  EXPECT_GE(kills, 1);
  const RunResult finish = run(args);
  ASSERT_EQ(finish.exit_code, 0) << finish.err;
  EXPECT_EQ(sha(full / "actor.bin"), sha(killed / "actor.bin"));
  // Metrics continue the file: one line per logging interval, none duplicated or lost.
  EXPECT_EQ(count_lines(read_text(killed / "metrics.jsonl")), iterations / 5);
  EXPECT_EQ(metrics_without_speed(full / "metrics.jsonl"),
            metrics_without_speed(killed / "metrics.jsonl"));
}

}  // namespace
}  // namespace formation::trainer::testing
