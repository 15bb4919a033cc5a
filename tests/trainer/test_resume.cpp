// Exact resume: K iterations, stop, resume to 2K gives the actor.bin of an uninterrupted 2K run;
// also when a real training process is killed with SIGKILL at random moments, and every time the
// latest checkpoint loads. Killed writes leave temporaries that resume and --force remove.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "formation/core/rng.h"
#include "formation/trainer/run_dir.h"
#include "process_helpers.h"
#include "run_checks.h"

namespace formation::trainer::testing {
namespace {

// Runs `args` to the end; the wall time in ms (at least 20).
std::int64_t timed_run_ms(const std::vector<std::string>& args) {
  const auto started = std::chrono::steady_clock::now();
  EXPECT_EQ(run(args).exit_code, 0);
  return std::max<std::int64_t>(20, std::chrono::duration_cast<std::chrono::milliseconds>(
                                        std::chrono::steady_clock::now() - started)
                                        .count());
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

// The env's checkpoint section carries the deploy effects' state (gate outputs, histories,
// command queues, the episode's draws): a resumed run with every effect on is the uninterrupted.
TEST(TrainerResume, StopAndResumeWithEveryDeployEffectEqualsUninterrupted) {
  const fs::path full = fresh_dir("resume_fx_full");
  const fs::path split = fresh_dir("resume_fx_split");
  ASSERT_EQ(run(with_every_deploy_effect(tiny_run(full, 60))).exit_code, 0);
  ASSERT_EQ(run(with_every_deploy_effect(tiny_run(split, 30))).exit_code, 0);
  const RunResult resumed = run({"train", "--resume", split.string(), "--iterations", "60"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(sha(full / "actor.bin"), sha(split / "actor.bin"));
  EXPECT_EQ(metrics_without_speed(full / "metrics.jsonl"),
            metrics_without_speed(split / "metrics.jsonl"));
}

// The replay's episode-end flags, saved with the buffer, keep a resumed run's n-step returns
// those of the uninterrupted run.
TEST(TrainerResume, StopAndResumeWithTheRecipeOptionsEqualsUninterrupted) {
  const fs::path full = fresh_dir("resume_recipe_full");
  const fs::path split = fresh_dir("resume_recipe_split");
  ASSERT_EQ(run(with_recipe_options(tiny_run(full, 60))).exit_code, 0);
  ASSERT_EQ(run(with_recipe_options(tiny_run(split, 30))).exit_code, 0);
  const RunResult resumed = run({"train", "--resume", split.string(), "--iterations", "60"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(sha(full / "actor.bin"), sha(split / "actor.bin"));
  EXPECT_EQ(metrics_without_speed(full / "metrics.jsonl"),
            metrics_without_speed(split / "metrics.jsonl"));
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
  // Kill moments are drawn relative to how long the whole run takes on this machine, so that
  // the first one lands inside the run on a fast idle machine as on a loaded one.
  const std::int64_t full_ms = timed_run_ms(tiny_run(full, iterations));
  rng::Lane pick(kill_moments_seed(), rng::Stream::test, 0);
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

std::vector<std::string> with_value(std::vector<std::string> args, const std::string& flag,
                                    const std::string& value) {
  const auto at = std::find(args.begin(), args.end(), flag);
  if (at == args.end() || at + 1 == args.end()) throw std::runtime_error(flag + ": not in args");
  *(at + 1) = value;
  return args;
}

// A checkpoint every iteration: most of the run's time goes into the atomic writes of the
// checkpoint and actor.bin, so the SIGKILLs land inside them and leave temporaries. After every
// kill a resume (to the latest checkpoint: it trains nothing) must remove them all, and the run
// continued to the end must give the uninterrupted run's actor.bin.
TEST(TrainerResume, SigkilledWritesLeaveNoTemporaryAfterResume) {
  const int iterations = 120;
  const fs::path full = fresh_dir("kill_writes_full");
  const fs::path killed = fresh_dir("kill_writes_run");
  const std::vector<std::string> fresh =
      with_value(tiny_run(killed, iterations), "--checkpoint-every", "1");
  const std::int64_t full_ms =
      timed_run_ms(with_value(tiny_run(full, iterations), "--checkpoint-every", "1"));
  rng::Lane pick(kill_moments_seed(), rng::Stream::test, 0);
  std::vector<std::string> args = fresh;
  int kills = 0, leftovers_seen = 0;
  const int rounds = 8;
  for (int round = 0; round < rounds; ++round) {
    const double fraction = 0.03 + 0.2 * static_cast<double>(pick.next_uniform01());
    const int delay = static_cast<int>(fraction * static_cast<double>(full_ms));
    const pid_t pid = spawn(args, killed.string() + ".out", killed.string() + ".err");
    std::this_thread::sleep_for(std::chrono::milliseconds(delay));
    ::kill(pid, SIGKILL);
    if (wait_exit(pid) == 128 + SIGKILL) ++kills;
    const std::vector<std::string> leftovers = leftovers_of(killed);  // may be there
    leftovers_seen += static_cast<int>(leftovers.size());
    for (const std::string& l : leftovers) std::printf("round %d: left %s\n", round, l.c_str());
    const auto list = list_checkpoints(RunPaths{killed});
    if (list.empty()) {  // killed before the first checkpoint: start over
      fs::remove_all(killed);
      args = fresh;
      continue;
    }
    const RunResult resumed = run({"train", "--resume", killed.string(), "--iterations",
                                   std::to_string(list.back().iteration)});
    ASSERT_EQ(resumed.exit_code, 0) << "round " << round << ": " << resumed.err;
    EXPECT_TRUE(holds_only_run_files(killed)) << "round " << round;
    args = {"train", "--resume", killed.string(), "--iterations", std::to_string(iterations)};
  }
  std::printf("%d of %d runs killed, %d leftover temporaries seen before a resume\n", kills, rounds,
              leftovers_seen);
  EXPECT_GE(kills, 1);
  const RunResult finish = run(args);
  ASSERT_EQ(finish.exit_code, 0) << finish.err;
  EXPECT_TRUE(holds_only_run_files(killed));
  EXPECT_EQ(sha(full / "actor.bin"), sha(killed / "actor.bin"));
  EXPECT_EQ(metrics_without_speed(full / "metrics.jsonl"),
            metrics_without_speed(killed / "metrics.jsonl"));
}

// What a killed write of actor.bin and of a checkpoint leaves (the names io_test_atomic_file
// shows a killed write leaves): --force and --resume remove both before they start.
TEST(TrainerResume, ForceAndResumeRemoveLeftoverTemporaries) {
  const fs::path out = fresh_dir("leftovers");
  ASSERT_EQ(run(tiny_run(out, 10)).exit_code, 0);
  const auto plant = [&] {
    std::ofstream(out / ".actor.bin.tmp-13937-4") << "partial";
    std::ofstream(out / "checkpoints" / ".ckpt-000000000010.bin.tmp-13937-3") << "partial";
    ASSERT_EQ(leftovers_of(out).size(), 2U);
  };
  plant();
  const RunResult resumed = run({"train", "--resume", out.string(), "--iterations", "20"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_TRUE(holds_only_run_files(out));
  plant();
  std::vector<std::string> forced = tiny_run(out, 10);
  forced.push_back("--force");
  const RunResult replaced = run(forced);
  ASSERT_EQ(replaced.exit_code, 0) << replaced.err;
  EXPECT_TRUE(holds_only_run_files(out));
}

}  // namespace
}  // namespace formation::trainer::testing
