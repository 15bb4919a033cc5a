// formation train under a real mpirun (Debian's Open MPI, loopback only): each update's gradient
// blocks are spread over the ranks, and the run directory is the one process writes, byte for
// byte (actor.bin, checkpoints, metrics apart from their wall-clock rate); a run stopped with 2
// ranks and resumed with 3 equals an uninterrupted one; a SIGKILLed rank ends the job, named, and
// the run resumes with another rank count; a bad run directory is one error line.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include "formation/trainer/run_dir.h"
#include "mpi_helpers.h"
#include "run_checks.h"

namespace formation::trainer::testing {
namespace {

// The tiny run with the minibatch of 64 rows in 4 blocks of 16, so that 3 ranks split it
// unevenly (2 + 1 + 1), with every recipe option on (process_helpers.h).
std::vector<std::string> four_block_run(const fs::path& out, int iterations) {
  std::vector<std::string> args = tiny_run(out, iterations);
  for (std::size_t i = 1; i + 1 < args.size(); i += 2) {
    if (args[i] == "--block-size") args[i + 1] = "16";
  }
  return with_recipe_options(args);
}

// metrics.jsonl without the one wall-clock field.
std::string metrics_without_rate(const fs::path& run) {
  return std::regex_replace(read_text(run / "metrics.jsonl"),
                            std::regex("\"steps_per_second\":[^,}]*"), "");
}

std::string latest_checkpoint_bytes(const fs::path& run) {
  const auto list = list_checkpoints(RunPaths{run});
  return list.empty() ? std::string() : read_text(list.back().path);
}

int count_lines_starting_with(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += line.rfind(prefix, 0) == 0 ? 1 : 0;
  return n;
}

TEST(TrainMpi, TwoAndThreeRanksWriteTheRunOfOneProcess) {
  use_local_mpi();
  const fs::path alone = fresh_dir("train_mpi_alone");
  ASSERT_EQ(run(four_block_run(alone, 40)).exit_code, 0);
  ASSERT_FALSE(latest_checkpoint_bytes(alone).empty());
  for (int ranks : {2, 3}) {
    const fs::path out = fresh_dir("train_mpi_" + std::to_string(ranks));
    const RunResult r = run_program(mpiexec(), under_mpirun(ranks, four_block_run(out, 40)));
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("each update over " + std::to_string(ranks) + " ranks"), std::string::npos)
        << r.out;
    // Only rank 0 prints.
    EXPECT_EQ(count_lines_starting_with(r.out, "formation train:"), 1) << r.out;
    EXPECT_EQ(sha(out / "actor.bin"), sha(alone / "actor.bin")) << ranks << " ranks";
    EXPECT_EQ(latest_checkpoint_bytes(out), latest_checkpoint_bytes(alone)) << ranks << " ranks";
    EXPECT_EQ(metrics_without_rate(out), metrics_without_rate(alone)) << ranks << " ranks";
    EXPECT_EQ(read_text(out / "config.toml"), read_text(alone / "config.toml"));
  }
}

TEST(TrainMpi, EveryDeployEffectOnTwoRanksWriteTheRunOfOneProcess) {
  use_local_mpi();
  const fs::path alone = fresh_dir("train_mpi_fx_alone");
  ASSERT_EQ(run(with_every_deploy_effect(four_block_run(alone, 40))).exit_code, 0);
  const fs::path out = fresh_dir("train_mpi_fx_2");
  const RunResult r =
      run_program(mpiexec(), under_mpirun(2, with_every_deploy_effect(four_block_run(out, 40))));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(sha(out / "actor.bin"), sha(alone / "actor.bin"));
  EXPECT_EQ(latest_checkpoint_bytes(out), latest_checkpoint_bytes(alone));
}

TEST(TrainMpi, StoppedWithTwoRanksAndResumedWithThreeEqualsUninterrupted) {
  use_local_mpi();
  // Long enough that the run is still going when the SIGTERM arrives: mpirun forwards it only
  // after its kill timeout (docs/trainer.md), and the network kernels train this config fast.
  const int iterations = 3000;
  const fs::path whole = fresh_dir("train_mpi_whole");
  ASSERT_EQ(run(four_block_run(whole, iterations)).exit_code, 0);
  const fs::path cut = fresh_dir("train_mpi_cut");
  const pid_t pid = spawn_program(mpiexec(), under_mpirun(2, four_block_run(cut, iterations)),
                                  cut.string() + ".out", cut.string() + ".err");
  for (int i = 0; i < 4000 && list_checkpoints(RunPaths{cut}).empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // mpirun passes SIGTERM on to every rank; they agree to stop after the same iteration, and
  // rank 0 writes the checkpoint of that iteration.
  ::kill(pid, SIGTERM);
  EXPECT_NE(wait_exit(pid), 0);
  const auto stopped = list_checkpoints(RunPaths{cut});
  ASSERT_FALSE(stopped.empty());
  EXPECT_LT(stopped.back().iteration, iterations) << "the run finished before the signal";
  const RunResult resumed =
      run_program(mpiexec(), under_mpirun(3, {"train", "--resume", cut.string()}));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.out << resumed.err;
  EXPECT_EQ(sha(cut / "actor.bin"), sha(whole / "actor.bin"));
  EXPECT_EQ(metrics_without_rate(cut), metrics_without_rate(whole));
}

TEST(TrainMpi, AKilledRankEndsTheJobNamingItAndTheRunResumesWithOtherRankCounts) {
  use_local_mpi();
  const int iterations = 3000;
  const fs::path whole = fresh_dir("train_mpi_kill_whole");
  ASSERT_EQ(run(four_block_run(whole, iterations)).exit_code, 0);
  const fs::path cut = fresh_dir("train_mpi_kill_cut");
  const fs::path out = cut.string() + ".out";
  const fs::path err = cut.string() + ".err";
  const pid_t launcher =
      spawn_program(mpiexec(), under_mpirun(2, four_block_run(cut, iterations)), out, err);
  const std::map<int, pid_t> ranks = ranks_of(launcher, 2);
  ASSERT_EQ(ranks.size(), 2u);
  for (int i = 0; i < 4000 && list_checkpoints(RunPaths{cut}).empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_FALSE(list_checkpoints(RunPaths{cut}).empty());
  // No signal handler runs: rank 0 is left waiting for rank 1 in a collective, and only mpirun
  // can end it.
  const auto killed_at = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(ranks.at(1), SIGKILL), 0);
  const int code = wait_exit(launcher);
  const auto took = std::chrono::steady_clock::now() - killed_at;
  EXPECT_LT(took, std::chrono::seconds(10))
      << std::chrono::duration_cast<std::chrono::milliseconds>(took).count() << " ms";
  EXPECT_NE(code, 0);
  const std::string said = read_text(out) + read_text(err);
  EXPECT_NE(said.find("rank 1"), std::string::npos) << said;
  EXPECT_EQ(processes_naming(cut), std::vector<pid_t>{}) << said;
  const auto kept = list_checkpoints(RunPaths{cut});
  ASSERT_FALSE(kept.empty());
  EXPECT_LT(kept.back().iteration, iterations) << "the run finished before the kill";

  const fs::path copy = fresh_dir("train_mpi_kill_copy");
  fs::copy(cut, copy, fs::copy_options::recursive);
  const RunResult alone = run({"train", "--resume", cut.string()});
  ASSERT_EQ(alone.exit_code, 0) << alone.out << alone.err;
  EXPECT_EQ(sha(cut / "actor.bin"), sha(whole / "actor.bin")) << "resumed by one process";
  const RunResult three =
      run_program(mpiexec(), under_mpirun(3, {"train", "--resume", copy.string()}));
  ASSERT_EQ(three.exit_code, 0) << three.out << three.err;
  EXPECT_EQ(sha(copy / "actor.bin"), sha(whole / "actor.bin")) << "resumed by 3 ranks";
}

TEST(TrainMpi, ABadRunDirectoryIsOneErrorLineFromRankZero) {
  use_local_mpi();
  const fs::path out = fresh_dir("train_mpi_taken");
  ASSERT_EQ(run(four_block_run(out, 10)).exit_code, 0);
  const std::string actor_before = sha(out / "actor.bin");
  const RunResult r = run_program(mpiexec(), under_mpirun(3, four_block_run(out, 10)));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(count_lines_starting_with(r.err, "formation: "), 1) << r.err;
  EXPECT_NE(r.err.find(": not empty (valid: a new or empty directory"), std::string::npos) << r.err;
  EXPECT_EQ(sha(out / "actor.bin"), actor_before);  // nothing was written
}

TEST(TrainMpi, RanksWithDifferentConfigsAreRefusedBeforeAnythingIsWritten) {
  use_local_mpi();
  const fs::path out = fresh_dir("train_mpi_mismatch");
  // MPMD: rank 0 and rank 1 get different seeds.
  std::vector<std::string> args = {"-np", "1", formation_bin()};
  for (const std::string& a : tiny_run(out, 10, 1, "omp", "1")) args.push_back(a);
  args.insert(args.end(), {":", "-np", "1", formation_bin()});
  for (const std::string& a : tiny_run(out, 10, 1, "omp", "2")) args.push_back(a);
  const RunResult r = run_program(mpiexec(), args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(count_lines_starting_with(r.err, "formation: "), 1) << r.err;
  EXPECT_NE(r.err.find("rank 1 runs another config or build than rank 0"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out / "config.toml"));
}

TEST(TrainMpi, AFailureOfRankZeroAfterTheStartEndsEveryRankWithItsMessage) {
  use_local_mpi();
  // Every rank's checks pass (the directory does not exist), then rank 0 cannot create it: the
  // other ranks would wait for rank 0 in the first update; MPI_Abort ends them (no hang).
  const fs::path out = "/proc/formation-train-mpi-test";
  const RunResult r = run_program(mpiexec(), under_mpirun(2, four_block_run(out, 10)));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(count_lines_starting_with(r.err, "formation: error (rank 0 of 2): "), 1) << r.err;
  EXPECT_NE(r.err.find("/proc/formation-train-mpi-test"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace formation::trainer::testing
