// Injected I/O faults: io_fault_shim.c, preloaded into the real `formation` binary, fails a
// write, fsync or rename of a checkpoint, actor.bin, metrics.jsonl or sweep.json with ENOSPC or
// EIO, on a later write than the first. Each time the run must stop with exit code 1 and one
// stderr line naming the file, keep its previous checkpoint loadable and leave no temporary;
// once the disk is back, `--resume` (or the same sweep command) gives the uninterrupted bits.
#include <gtest/gtest.h>

#include <cstdlib>
#include <ostream>
#include <string>
#include <vector>

#include "formation/trainer/run_dir.h"
#include "process_helpers.h"
#include "run_checks.h"
#include "sweep_helpers.h"

namespace formation::trainer::testing {
namespace {

constexpr int kIterations = 30;  // checkpoints (and actor.bin) at 10, 20 and 30; metrics every 5

struct Fault {
  std::string name;         // the test's name
  std::string path_substr;  // FORMATION_FAULT_PATH_SUBSTR
  std::string op;           // write | fsync | rename
  std::string err;          // ENOSPC | EIO
  int after = 0;            // matching calls that succeed first
  std::string names;        // what the error line must name
};

// gtest prints a failing case's parameter: its name, not its bytes.
void PrintTo(const Fault& f, std::ostream* os) { *os << f.name; }

std::string reason(const std::string& err) {
  return err == "ENOSPC" ? "No space left on device" : "Input/output error";
}

ExtraEnv shim_env(const Fault& f) {
  const char* shim = std::getenv("FORMATION_IO_FAULT_SHIM");
  if (shim == nullptr) throw std::runtime_error("FORMATION_IO_FAULT_SHIM is not set");
  return {{"LD_PRELOAD", shim},
          {"FORMATION_FAULT_PATH_SUBSTR", f.path_substr},
          {"FORMATION_FAULT_OP", f.op},
          {"FORMATION_FAULT_ERRNO", f.err},
          {"FORMATION_FAULT_AFTER", std::to_string(f.after)}};
}

void expect_failed_on(const RunResult& r, const Fault& f) {
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(f.names), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(reason(f.err)), std::string::npos) << r.err;
}

// The actor.bin of the uninterrupted run, trained once.
const std::string& uninterrupted_actor_sha() {
  static const std::string sha_hex = [] {
    const fs::path dir = fresh_dir("io_faults_uninterrupted");
    const RunResult r = run(tiny_run(dir, kIterations));
    if (r.exit_code != 0) throw std::runtime_error("the uninterrupted run failed: " + r.err);
    return sha(dir / "actor.bin");
  }();
  return sha_hex;
}

void expect_previous_checkpoint_loads(const fs::path& dir) {
  const auto list = list_checkpoints(RunPaths{dir});
  ASSERT_FALSE(list.empty());
  EXPECT_LT(list.back().iteration, kIterations);
  const RunResult inspect = run({"inspect", list.back().path.string()});
  EXPECT_EQ(inspect.exit_code, 0) << inspect.err;
}

void expect_resume_gives_uninterrupted_bits(const fs::path& dir) {
  const RunResult resumed = run({"train", "--resume", dir.string()});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(sha(dir / "actor.bin"), uninterrupted_actor_sha());
}

std::string fault_name(const ::testing::TestParamInfo<Fault>& p) { return p.param.name; }

class TrainFault : public ::testing::TestWithParam<Fault> {};

TEST_P(TrainFault, StopsNamingTheFileKeepsTheCheckpointAndResumesToTheSameBits) {
  const Fault& f = GetParam();
  const fs::path dir = fresh_dir("io_fault_" + f.name);
  const RunResult failed = run(tiny_run(dir, kIterations), shim_env(f));
  expect_failed_on(failed, f);
  EXPECT_EQ(leftover_temporaries(dir), std::vector<std::string>{});
  expect_previous_checkpoint_loads(dir);
  expect_resume_gives_uninterrupted_bits(dir);
}

// The checkpoint of iteration 20, by name, since one checkpoint takes several write calls;
// fsync and rename come once per file, so `after` 1 picks the second checkpoint or actor.bin.
// metrics.jsonl's third append is the line of iteration 15, after the checkpoint of 10.
INSTANTIATE_TEST_SUITE_P(
    IoFaults, TrainFault,
    ::testing::Values(
        Fault{"checkpoint_write", "ckpt-000000000020", "write", "ENOSPC", 0,
              "ckpt-000000000020.bin"},
        Fault{"checkpoint_fsync", "ckpt-", "fsync", "EIO", 1, "ckpt-000000000020.bin"},
        Fault{"checkpoint_rename", "ckpt-", "rename", "ENOSPC", 1, "ckpt-000000000020.bin"},
        Fault{"actor_write", "actor.bin", "write", "EIO", 1, "actor.bin"},
        Fault{"actor_fsync", "actor.bin", "fsync", "ENOSPC", 1, "actor.bin"},
        Fault{"actor_rename", "actor.bin", "rename", "EIO", 1, "actor.bin"},
        Fault{"metrics_append", "metrics.jsonl", "write", "ENOSPC", 2, "metrics.jsonl"}),
    fault_name);

// metrics.jsonl is rewritten atomically when a run starts or resumes (cut back to the
// checkpoint): a fault there stops the resume and leaves the file as it was.
class ResumeFault : public ::testing::TestWithParam<Fault> {};

TEST_P(ResumeFault, StopsTheResumeLeavingMetricsAsTheyWere) {
  const Fault& f = GetParam();
  const fs::path dir = fresh_dir("io_fault_resume_" + f.name);
  ASSERT_EQ(run(tiny_run(dir, 20)).exit_code, 0);
  const std::string metrics = read_text(dir / "metrics.jsonl");
  const std::vector<std::string> longer = {"train", "--resume", dir.string(), "--iterations",
                                           std::to_string(kIterations)};
  expect_failed_on(run(longer, shim_env(f)), f);
  EXPECT_EQ(read_text(dir / "metrics.jsonl"), metrics);
  EXPECT_EQ(leftover_temporaries(dir), std::vector<std::string>{});
  expect_previous_checkpoint_loads(dir);
  const RunResult resumed = run(longer);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(sha(dir / "actor.bin"), uninterrupted_actor_sha());
}

INSTANTIATE_TEST_SUITE_P(IoFaults, ResumeFault,
                         ::testing::Values(Fault{"metrics_rewrite_write", "metrics.jsonl", "write",
                                                 "EIO", 0, "metrics.jsonl"},
                                           Fault{"metrics_rewrite_fsync", "metrics.jsonl", "fsync",
                                                 "ENOSPC", 0, "metrics.jsonl"},
                                           Fault{"metrics_rewrite_rename", "metrics.jsonl",
                                                 "rename", "EIO", 0, "metrics.jsonl"}),
                         fault_name);

// sweep.json comes once, after every seed: a fault there fails the sweep, and the same command
// (seeds trained earlier are kept) writes the uninterrupted sweep's file.
class SweepFault : public ::testing::TestWithParam<Fault> {};

TEST_P(SweepFault, FailsTheSweepAndTheSameCommandWritesTheUninterruptedFile) {
  const Fault& f = GetParam();
  static const std::string whole_json = [] {
    const fs::path whole = fresh_dir("io_fault_sweep_whole");
    const RunResult r = run(tiny_sweep(whole, "1-2", kIterations));
    if (r.exit_code != 0) throw std::runtime_error("the uninterrupted sweep failed: " + r.err);
    return read_text(whole / "sweep.json");
  }();
  const fs::path out = fresh_dir("io_fault_sweep_" + f.name);
  expect_failed_on(run(tiny_sweep(out, "1-2", kIterations), shim_env(f)), f);
  EXPECT_FALSE(fs::exists(out / "sweep.json"));
  EXPECT_EQ(leftover_temporaries(out), std::vector<std::string>{});
  const RunResult again = run(tiny_sweep(out, "1-2", kIterations));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(read_text(out / "sweep.json"), whole_json);
}

INSTANTIATE_TEST_SUITE_P(
    IoFaults, SweepFault,
    ::testing::Values(Fault{"sweep_write", "sweep.json", "write", "ENOSPC", 0, "sweep.json"},
                      Fault{"sweep_fsync", "sweep.json", "fsync", "EIO", 0, "sweep.json"},
                      Fault{"sweep_rename", "sweep.json", "rename", "ENOSPC", 0, "sweep.json"}),
    fault_name);

}  // namespace
}  // namespace formation::trainer::testing
