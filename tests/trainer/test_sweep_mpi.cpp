// formation sweep under a real mpirun (Debian's Open MPI, loopback only): 1, 2 and 3 ranks give
// the files of one process, byte for byte; a sweep whose 2 ranks are stopped by SIGTERM and
// finished with 3 gives the files of an uninterrupted one.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "formation/trainer/run_dir.h"
#include "mpi_helpers.h"
#include "sweep_helpers.h"

namespace formation::trainer::testing {
namespace {

TEST(SweepMpi, OneTwoAndThreeRanksGiveTheFilesOfOneProcess) {
  use_local_mpi();
  const fs::path alone = fresh_dir("mpi_alone");
  ASSERT_EQ(run(tiny_sweep(alone, "1-5", 30)).exit_code, 0);
  for (int ranks : {1, 2, 3}) {
    const fs::path out = fresh_dir("mpi_ranks_" + std::to_string(ranks));
    const RunResult r = run_program(mpiexec(), under_mpirun(ranks, tiny_sweep(out, "1-5", 30)));
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    // Entry m of the list runs on rank m mod ranks.
    EXPECT_NE(r.out.find("seed 5 (5 of 5, rank " + std::to_string(4 % ranks) + " of " +
                         std::to_string(ranks) + ")"),
              std::string::npos)
        << r.out;
    // mpirun gives the ranks a terminal, but their lines interleave: plain lines, each naming
    // its seed, never the live line's redraws.
    if (ranks > 1) {
      EXPECT_EQ(r.out.find("\033[2K"), std::string::npos) << r.out;
    }
    EXPECT_NE(r.out.find("seed 5: iter 30/30 "), std::string::npos) << r.out;
    EXPECT_EQ(read_text(out / "sweep.json"), read_text(alone / "sweep.json")) << ranks;
    EXPECT_EQ(read_text(out / "sweep.csv"), read_text(alone / "sweep.csv")) << ranks;
    for (int seed = 1; seed <= 5; ++seed) {
      const std::string dir = "seed-" + std::to_string(seed);
      EXPECT_EQ(sha(out / dir / "actor.bin"), sha(alone / dir / "actor.bin")) << ranks << dir;
    }
  }
}

TEST(SweepMpi, StoppedWithTwoRanksAndFinishedWithThreeEqualsUninterrupted) {
  use_local_mpi();
  const int iterations = 400;
  const fs::path whole = fresh_dir("mpi_whole");
  ASSERT_EQ(run(tiny_sweep(whole, "1-4", iterations)).exit_code, 0);
  const fs::path cut = fresh_dir("mpi_cut");
  const pid_t pid = spawn_program(mpiexec(), under_mpirun(2, tiny_sweep(cut, "1-4", iterations)),
                                  cut.string() + ".out", cut.string() + ".err");
  const RunPaths seed1{cut / "seed-1"};
  for (int i = 0; i < 4000 && list_checkpoints(seed1).empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // The ranks themselves get the SIGTERM, as from a batch system's time limit or scancel.
  // (Signalled, mpirun would forward it only after odls_base_sigkill_timeout, 1 s, and SIGKILL
  // the ranks 1 s later: on a loaded machine that can cut a rank off before the stop report;
  // test_train_mpi signals mpirun.) Every rank stops at its next iteration with a checkpoint.
  const std::vector<pid_t> ranks = child_processes(pid, 2);
  ASSERT_EQ(ranks.size(), 2U) << "mpirun's 2 ranks did not appear";
  for (pid_t rank : ranks) ::kill(rank, SIGTERM);
  // Seed 1's first checkpoint is at iteration 10 of 400, and 4 seeds share 2 ranks: far from done.
  EXPECT_NE(wait_exit(pid), 0);
  EXPECT_FALSE(fs::exists(cut / "sweep.json"));
  EXPECT_TRUE(read_text(cut.string() + ".out").find("the same command continues") !=
              std::string::npos)
      << read_text(cut.string() + ".out");
  const RunResult finished =
      run_program(mpiexec(), under_mpirun(3, tiny_sweep(cut, "1-4", iterations)));
  ASSERT_EQ(finished.exit_code, 0) << finished.out << finished.err;
  EXPECT_EQ(read_text(cut / "sweep.json"), read_text(whole / "sweep.json"));
}

}  // namespace
}  // namespace formation::trainer::testing
