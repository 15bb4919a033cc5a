// SIGKILL at 20 moments drawn from one printed seed (FORMATION_KILL_SEED=<seed> replays them;
// --gtest_filter=*Moment07* runs one). Moments 1-14 kill a `formation train` run: 5 at a random
// point of its progress, 9 inside the write, fsync or rename of the temporary of a checkpoint, of
// actor.bin, of metrics.jsonl's rewrite by a --resume, or inside a metrics.jsonl append; there
// io_fault_shim.c stops the process (SIGSTOP) so that the kill lands exactly in that call. Moments
// 15-20 kill a `formation sweep` under a real mpirun: mpirun, one rank, or all of them, at a random
// time. After each, `--resume` (a sweep: the same command, with 1, 2 or 3 ranks) must give the
// uninterrupted run's bits, and nothing may be left: no temporary, no process.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <ostream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "formation/core/checkpoint_file.h"
#include "formation/core/rng.h"
#include "formation/trainer/run_dir.h"
#include "mpi_helpers.h"
#include "process_helpers.h"
#include "run_checks.h"
#include "sweep_helpers.h"

namespace formation::trainer::testing {
namespace {

constexpr int kIterations = 300;  // checkpoints and actor.bin every 10, a metrics line every 5
constexpr int kCheckpoints = kIterations / 10;
constexpr int kMetricsLines = kIterations / 5;
const char* const kSweepSeeds = "1-4";

std::uint64_t moments_seed() {
  static const std::uint64_t seed = kill_moments_seed();
  return seed;
}

// Moment `number`'s draws depend on the seed and its number only, so one moment replays alone.
rng::Lane draws_of(int number) { return rng::Lane(moments_seed(), rng::Stream::test, number); }

int choose(rng::Lane& pick, int n) { return static_cast<int>(pick.next_word() % n); }

double fraction_between(rng::Lane& pick, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(pick.next_uniform01());
}

std::int64_t ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() -
                                                               start)
      .count();
}

std::string zero_padded(std::int64_t n, int width) {
  std::string s = std::to_string(n);
  return std::string(width - std::min<int>(width, static_cast<int>(s.size())), '0') + s;
}

// ---- formation train ---------------------------------------------------------------------------

struct TrainReference {
  std::string actor_sha;
  std::string metrics;
  std::int64_t wall_ms = 0;
  int checkpoint_write_calls = 0;  // write() calls per checkpoint: the header and each section
};

const TrainReference& train_reference() {
  static const TrainReference reference = [] {
    const fs::path dir = fresh_dir("sigkill_train_reference");
    const auto started = std::chrono::steady_clock::now();
    const RunResult r = run(tiny_run(dir, kIterations));
    if (r.exit_code != 0) throw std::runtime_error("the uninterrupted run failed: " + r.err);
    TrainReference ref;
    ref.wall_ms = std::max<std::int64_t>(20, ms_since(started));
    ref.actor_sha = sha(dir / "actor.bin");
    ref.metrics = metrics_without_speed(dir / "metrics.jsonl");
    const CheckpointReader latest(list_checkpoints(RunPaths{dir}).back().path,
                                  CheckpointKind::learner_state);
    ref.checkpoint_write_calls = 1;
    for (const std::string& name : latest.section_names()) {
      ref.checkpoint_write_calls += latest.section_size(name) > 0 ? 1 : 0;  // empty: no call
    }
    return ref;
  }();
  return reference;
}

// Returns once `file` holds `lines` complete lines, or `pid` has ended (it is not reaped).
void wait_for_lines(const fs::path& file, int lines, pid_t pid) {
  while (lines > 0 && count_lines(read_text(file)) < lines) {
    siginfo_t info{};
    if (::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
        info.si_pid == pid) {
      return;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

// Where the shim stops the process: the call, the file and which of its calls.
struct Stop {
  std::string op;            // write | fsync | rename
  std::string path_substr;   // the file (its temporary's name contains it too)
  int after = 0;             // matching calls that run first
  std::string temporary_of;  // the file whose temporary must exist at the stop; "" for none
};

ExtraEnv shim_stop_env(const Stop& s) {
  const char* shim = std::getenv("FORMATION_IO_FAULT_SHIM");
  if (shim == nullptr) throw std::runtime_error("FORMATION_IO_FAULT_SHIM is not set");
  return {{"LD_PRELOAD", shim},
          {"FORMATION_FAULT_PATH_SUBSTR", s.path_substr},
          {"FORMATION_FAULT_OP", s.op},
          {"FORMATION_FAULT_AFTER", std::to_string(s.after)},
          {"FORMATION_FAULT_ACTION", "stop"}};
}

std::string any_op(rng::Lane& pick) {
  static const char* const ops[] = {"write", "fsync", "rename"};
  return ops[choose(pick, 3)];
}

bool has_temporary_of(const fs::path& run, const std::string& file) {
  for (const std::string& l : leftovers_of(run)) {
    if (l.find("/." + file + ".tmp-") != std::string::npos) return true;
  }
  return false;
}

// Runs `args` until the shim stops it, checks the temporary is there, SIGKILLs it. False (with a
// failure) when the run never reached the call.
bool kill_at_stop(const fs::path& dir, const std::vector<std::string>& args, const Stop& s) {
  const pid_t pid = spawn_program(formation_bin(), args, dir.string() + ".out",
                                  dir.string() + ".err", shim_stop_env(s));
  int status = 0;
  ::waitpid(pid, &status, WUNTRACED);
  if (!WIFSTOPPED(status)) {
    ADD_FAILURE() << "the run ended (status " << status << ") before " << s.op << " call "
                  << s.after + 1 << " on " << s.path_substr << ": "
                  << read_text(dir.string() + ".err");
    return false;
  }
  if (!s.temporary_of.empty()) {
    EXPECT_TRUE(has_temporary_of(dir, s.temporary_of))
        << "stopped in " << s.op << " without a temporary of " << s.temporary_of;
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  return true;
}

// What a user does after the kill: --resume, or the first command again with --force when the
// run had no checkpoint yet. It must give the uninterrupted run's actor.bin and metrics, and
// leave only the run's files.
void expect_resume_gives_the_uninterrupted_run(const fs::path& dir) {
  const auto list = list_checkpoints(RunPaths{dir});
  RunResult r;
  if (list.empty()) {
    std::printf("  no checkpoint yet: the first command again with --force\n");
    std::vector<std::string> again = tiny_run(dir, kIterations);
    again.push_back("--force");
    r = run(again);
  } else {
    // The latest checkpoint always loads (inspect validates every byte of it).
    const RunResult inspect = run({"inspect", list.back().path.string()});
    EXPECT_EQ(inspect.exit_code, 0) << inspect.err;
    std::printf("  --resume from iteration %lld\n", static_cast<long long>(list.back().iteration));
    r = run({"train", "--resume", dir.string(), "--iterations", std::to_string(kIterations)});
  }
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(sha(dir / "actor.bin"), train_reference().actor_sha);
  EXPECT_EQ(metrics_without_speed(dir / "metrics.jsonl"), train_reference().metrics);
  EXPECT_TRUE(holds_only_run_files(dir));
  EXPECT_EQ(processes_naming(dir), std::vector<pid_t>{});
}

enum class TrainPlace { anytime, checkpoint, actor, metrics_append, metrics_rewrite };

struct TrainMoment {
  int number;  // 1-14
  TrainPlace place;
};

const char* name_of(TrainPlace p) {
  switch (p) {
    case TrainPlace::anytime:
      return "anytime";
    case TrainPlace::checkpoint:
      return "checkpoint";
    case TrainPlace::actor:
      return "actor";
    case TrainPlace::metrics_append:
      return "metrics_append";
    case TrainPlace::metrics_rewrite:
      return "metrics_rewrite";
  }
  return "?";
}

void PrintTo(const TrainMoment& m, std::ostream* os) { *os << m.number << " " << name_of(m.place); }

std::string train_moment_name(const ::testing::TestParamInfo<TrainMoment>& p) {
  return "Moment" + zero_padded(p.param.number, 2) + "_" + name_of(p.param.place);
}

class TrainSigkill : public ::testing::TestWithParam<TrainMoment> {};

TEST_P(TrainSigkill, ResumeGivesTheUninterruptedRunAndLeavesNothing) {
  const TrainMoment& m = GetParam();
  const TrainReference& ref = train_reference();
  rng::Lane pick = draws_of(m.number);
  const fs::path dir = fresh_dir("sigkill_train_" + zero_padded(m.number, 2));
  const std::vector<std::string> fresh = tiny_run(dir, kIterations);
  switch (m.place) {
    case TrainPlace::anytime: {
      // Anchored to the run's progress, not to the clock alone, so that a loaded machine moves
      // the moment no more than an idle one: after metrics line `lines` (0: from the start), a
      // random part of two lines' time later.
      const int lines = choose(pick, kMetricsLines);
      const double line_ms = static_cast<double>(ref.wall_ms) / kMetricsLines;
      const auto extra = std::chrono::microseconds(
          static_cast<std::int64_t>(fraction_between(pick, 0.0, 2.0) * line_ms * 1000.0));
      std::printf("moment %d: SIGKILL %lld us after metrics line %d\n", m.number,
                  static_cast<long long>(extra.count()), lines);
      const pid_t pid = spawn(fresh, dir.string() + ".out", dir.string() + ".err");
      wait_for_lines(dir / "metrics.jsonl", lines, pid);
      std::this_thread::sleep_for(extra);
      ::kill(pid, SIGKILL);
      if (wait_exit(pid) != 128 + SIGKILL) std::printf("  the run had finished\n");
      break;
    }
    case TrainPlace::checkpoint: {
      const int iteration = 10 * (1 + choose(pick, kCheckpoints));
      const std::string file = "ckpt-" + zero_padded(iteration, 12) + ".bin";
      Stop s{any_op(pick), file, 0, file};
      if (s.op == "write") s.after = choose(pick, ref.checkpoint_write_calls);
      std::printf("moment %d: SIGKILL inside %s call %d of %s's temporary\n", m.number,
                  s.op.c_str(), s.after + 1, file.c_str());
      if (!kill_at_stop(dir, fresh, s)) return;
      break;
    }
    case TrainPlace::actor: {
      const int export_number = choose(pick, kCheckpoints);
      const Stop s{any_op(pick), "actor.bin", export_number, "actor.bin"};
      std::printf("moment %d: SIGKILL inside the %s of actor.bin's temporary at iteration %d\n",
                  m.number, s.op.c_str(), 10 * (export_number + 1));
      if (!kill_at_stop(dir, fresh, s)) return;
      break;
    }
    case TrainPlace::metrics_append: {
      const Stop s{"write", "metrics.jsonl", choose(pick, kMetricsLines), ""};
      std::printf("moment %d: SIGKILL inside the append of metrics line %d (half written)\n",
                  m.number, s.after + 1);
      if (!kill_at_stop(dir, fresh, s)) return;
      const std::string metrics = read_text(dir / "metrics.jsonl");
      EXPECT_TRUE(!metrics.empty() && metrics.back() != '\n') << "no torn last line";
      break;
    }
    case TrainPlace::metrics_rewrite: {
      // A --resume first cuts metrics.jsonl back to its checkpoint, by an atomic rewrite.
      const int done = 10 * (1 + choose(pick, kCheckpoints - 1));
      ASSERT_EQ(run(tiny_run(dir, done)).exit_code, 0);
      const std::string metrics_before = read_text(dir / "metrics.jsonl");
      const Stop s{any_op(pick), "metrics.jsonl", 0, "metrics.jsonl"};
      std::printf(
          "moment %d: SIGKILL inside the %s of metrics.jsonl's temporary, resuming a run "
          "of %d iterations\n",
          m.number, s.op.c_str(), done);
      if (!kill_at_stop(
              dir, {"train", "--resume", dir.string(), "--iterations", std::to_string(kIterations)},
              s)) {
        return;
      }
      EXPECT_EQ(read_text(dir / "metrics.jsonl"), metrics_before);
      break;
    }
  }
  expect_resume_gives_the_uninterrupted_run(dir);
}

// Moment n (1-14) kills at kTrainPlaces[n - 1].
constexpr TrainPlace kTrainPlaces[] = {
    TrainPlace::anytime,        TrainPlace::anytime,        TrainPlace::anytime,
    TrainPlace::anytime,        TrainPlace::anytime,        TrainPlace::checkpoint,
    TrainPlace::checkpoint,     TrainPlace::checkpoint,     TrainPlace::checkpoint,
    TrainPlace::checkpoint,     TrainPlace::actor,          TrainPlace::actor,
    TrainPlace::metrics_append, TrainPlace::metrics_rewrite};

std::vector<TrainMoment> train_moments() {
  std::vector<TrainMoment> moments;
  for (const TrainPlace p : kTrainPlaces) {
    moments.push_back({static_cast<int>(moments.size()) + 1, p});
  }
  return moments;
}

INSTANTIATE_TEST_SUITE_P(Sigkill, TrainSigkill, ::testing::ValuesIn(train_moments()),
                         train_moment_name);

// ---- formation sweep under mpirun --------------------------------------------------------------

struct SweepReference {
  std::string json;
  std::string csv;
  std::vector<std::string> actor_shas;  // per seed of kSweepSeeds
  std::int64_t wall_ms = 0;             // from mpirun's start to its end, 2 ranks
};

std::vector<std::string> seed_actor_shas(const fs::path& out) {
  std::vector<std::string> shas;
  for (int seed = 1; seed <= 4; ++seed) {
    const fs::path actor = out / ("seed-" + std::to_string(seed)) / "actor.bin";
    shas.push_back(fs::exists(actor) ? sha(actor) : "(none)");
  }
  return shas;
}

// Where each seed of a killed sweep stood: its latest checkpoint's iteration.
std::string sweep_progress(const fs::path& out) {
  std::string said;
  for (int seed = 1; seed <= 4; ++seed) {
    const auto list = list_checkpoints(RunPaths{out / ("seed-" + std::to_string(seed))});
    said += " seed " + std::to_string(seed) + ": " +
            (list.empty() ? std::string("-") : std::to_string(list.back().iteration));
  }
  return said;
}

const SweepReference& sweep_reference() {
  static const SweepReference reference = [] {
    const fs::path out = fresh_dir("sigkill_sweep_reference");
    const auto started = std::chrono::steady_clock::now();
    const RunResult r =
        run_program(mpiexec(), under_mpirun(2, tiny_sweep(out, kSweepSeeds, kIterations)));
    if (r.exit_code != 0) throw std::runtime_error("the uninterrupted sweep failed: " + r.err);
    SweepReference ref;
    ref.wall_ms = std::max<std::int64_t>(100, ms_since(started));
    ref.json = read_text(out / "sweep.json");
    ref.csv = read_text(out / "sweep.csv");
    ref.actor_shas = seed_actor_shas(out);
    return ref;
  }();
  return reference;
}

enum class Victim { mpirun, rank0, rank1, all };

const char* name_of(Victim v) {
  switch (v) {
    case Victim::mpirun:
      return "mpirun";
    case Victim::rank0:
      return "rank 0";
    case Victim::rank1:
      return "rank 1";
    case Victim::all:
      return "mpirun and both ranks";
  }
  return "?";
}

class SweepSigkill : public ::testing::TestWithParam<int> {};

TEST_P(SweepSigkill, TheSameCommandGivesTheUninterruptedSweepAndLeavesNothing) {
  if (std::getenv("FORMATION_MPIEXEC") == nullptr) {
    GTEST_SKIP() << "this build has no MPI (FORMATION_MPIEXEC is not set): no sweep under mpirun";
  }
  use_local_mpi();
  const int number = GetParam();
  const SweepReference& ref = sweep_reference();
  rng::Lane pick = draws_of(number);
  const Victim victim = static_cast<Victim>(choose(pick, 4));
  const int delay =
      static_cast<int>(fraction_between(pick, 0.1, 0.9) * static_cast<double>(ref.wall_ms));
  const int ranks_after = 1 + choose(pick, 3);
  std::printf(
      "moment %d: SIGKILL to %s %d ms after `mpirun -np 2 formation sweep` started (the "
      "whole sweep: %lld ms), then the same command with %d rank(s)\n",
      number, name_of(victim), delay, static_cast<long long>(ref.wall_ms), ranks_after);
  const fs::path out = fresh_dir("sigkill_sweep_" + zero_padded(number, 2));
  const std::vector<std::string> sweep = tiny_sweep(out, kSweepSeeds, kIterations);
  const auto started = std::chrono::steady_clock::now();
  const pid_t launcher = spawn_program(mpiexec(), under_mpirun(2, sweep), out.string() + ".out",
                                       out.string() + ".err");
  const std::map<int, pid_t> ranks = ranks_of(launcher, 2);
  ASSERT_EQ(ranks.size(), 2U) << "mpirun's 2 ranks did not appear";
  std::this_thread::sleep_until(started + std::chrono::milliseconds(delay));
  switch (victim) {
    case Victim::mpirun:
      ::kill(launcher, SIGKILL);
      break;
    case Victim::rank0:
      ::kill(ranks.at(0), SIGKILL);
      break;
    case Victim::rank1:
      ::kill(ranks.at(1), SIGKILL);
      break;
    case Victim::all:
      for (const auto& rank : ranks) ::kill(rank.second, SIGKILL);
      ::kill(launcher, SIGKILL);
      break;
  }
  const int code = wait_exit(launcher);
  const auto exited_ms = ms_since(started);
  // Ranks whose mpirun was killed end on their own once they lose it.
  const std::vector<pid_t> left = processes_naming_after(out, std::chrono::seconds(10));
  std::printf("  mpirun exited with %d after %lld ms; latest checkpoints:%s\n", code,
              static_cast<long long>(exited_ms), sweep_progress(out).c_str());
  ASSERT_EQ(left, std::vector<pid_t>{}) << "processes of the killed sweep still run";
  const RunResult again = run_program(mpiexec(), under_mpirun(ranks_after, sweep));
  ASSERT_EQ(again.exit_code, 0) << again.out << again.err;
  EXPECT_EQ(read_text(out / "sweep.json"), ref.json);
  EXPECT_EQ(read_text(out / "sweep.csv"), ref.csv);
  EXPECT_EQ(seed_actor_shas(out), ref.actor_shas);
  EXPECT_EQ(leftover_temporaries(out), std::vector<std::string>{});
  EXPECT_EQ(processes_naming(out), std::vector<pid_t>{});
}

std::string sweep_moment_name(const ::testing::TestParamInfo<int>& p) {
  return "Moment" + zero_padded(p.param, 2);
}

INSTANTIATE_TEST_SUITE_P(Sigkill, SweepSigkill, ::testing::Range(15, 21), sweep_moment_name);

}  // namespace
}  // namespace formation::trainer::testing
