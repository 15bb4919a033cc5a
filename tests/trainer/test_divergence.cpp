// The divergence guard end to end on the real binary: a learner whose update turns non-finite
// stops the run with one line naming the iteration and the network (exit 1), the run directory
// stays as its last good checkpoint left it, and `formation eval` refuses a non-finite actor.
//
// No setting inside the schema's ranges was found to overflow within a few hundred tiny
// iterations (Adam bounds every step by the learning rate, so even lr 1, gamma 1, tau 1, no clip
// and reward weights of 1e6 level off near a critic loss of 1e23), so the divergence is forced
// through the file a real run resumes from: a checkpoint whose actor 0 has Adam second moments
// of -inf (finite losses and gradients, then non-finite weights after the step), with its
// checksums fixed as checkpoint_file.h lays them out.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <limits>

#include "../io/checkpoint_bytes.h"
#include "process_helpers.h"

namespace formation::trainer::testing {
namespace {

std::vector<std::byte> read_bytes(const fs::path& p) {
  const std::string s = read_text(p);
  std::vector<std::byte> b(s.size());
  std::memcpy(b.data(), s.data(), s.size());
  return b;
}

void write_bytes(const fs::path& p, const std::vector<std::byte>& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

void put_float(std::vector<std::byte>& b, std::size_t at, float x) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &x, sizeof bits);
  test::put_u32(b, at, bits);
}

// In section learner.agent.0 (checkpoint.cpp write_net: params, target, Adam m, Adam v, each a
// u64 count then the floats, after cereal's endianness byte), every Adam v of actor 0 := -inf.
void poison_actor_adam(const fs::path& checkpoint) {
  std::vector<std::byte> b = read_bytes(checkpoint);
  const std::size_t s = test::section_index(b, "learner.agent.0");
  std::size_t at = static_cast<std::size_t>(test::section_offset(b, s)) + 1;
  const std::uint64_t count = test::get_u64(b, at);
  at += 3 * (8 + 4 * count);  // params, target, m
  ASSERT_EQ(test::get_u64(b, at), count);
  for (std::uint64_t k = 0; k < count; ++k) {
    put_float(b, at + 8 + 4 * k, -std::numeric_limits<float>::infinity());
  }
  test::rehash_section(b, s);
  write_bytes(checkpoint, b);
}

int last_logged_iteration(const fs::path& metrics) {
  const std::string text = read_text(metrics);
  const auto at = text.rfind("\"iteration\":");
  return at == std::string::npos ? -1 : std::atoi(text.c_str() + at + 12);
}

TEST(TrainerDivergence, StopsNamingIterationAndNetworkAndKeepsTheLastGoodCheckpoint) {
  const fs::path dir = fresh_dir("diverge_run");
  ASSERT_EQ(run(tiny_run(dir, 20)).exit_code, 0);
  const fs::path good = dir / "checkpoints" / "ckpt-000000000010.bin";
  const fs::path poisoned = dir / "checkpoints" / "ckpt-000000000020.bin";
  ASSERT_TRUE(fs::exists(good));
  ASSERT_TRUE(fs::exists(poisoned));
  poison_actor_adam(poisoned);
  const std::string poisoned_sha = sha(poisoned);
  const std::string actor_sha = sha(dir / "actor.bin");
  const std::string metrics_before = read_text(dir / "metrics.jsonl");

  const RunResult r = run({"train", "--resume", dir.string(), "--iterations", "40"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("formation: error: training diverged at iteration 21: non-finite weights "
                       "in actor 0; the last good checkpoint " +
                       poisoned.string() + " is kept"),
            std::string::npos)
      << r.err;
  // Nothing of the diverged state was written: no later checkpoint, the same actor.bin and
  // checkpoint, and no metrics line after the checkpoint.
  EXPECT_FALSE(fs::exists(dir / "checkpoints" / "ckpt-000000000030.bin"));
  EXPECT_EQ(sha(poisoned), poisoned_sha);
  EXPECT_EQ(sha(dir / "actor.bin"), actor_sha);
  EXPECT_EQ(read_text(dir / "metrics.jsonl"), metrics_before);
  EXPECT_EQ(last_logged_iteration(dir / "metrics.jsonl"), 20);
  // The actor.bin left is that of the checkpoint (finite): it inspects and evaluates.
  const RunResult inspected = run({"inspect", (dir / "actor.bin").string()});
  EXPECT_EQ(inspected.exit_code, 0) << inspected.err;
  EXPECT_NE(inspected.out.find("iteration"), std::string::npos);
  EXPECT_EQ(run({"inspect", good.string()}).exit_code, 0);
}

TEST(TrainerDivergence, MetricsAfterTheLastCheckpointAreCutBack) {
  // Diverging at iteration 31 (the checkpoint at 30 poisoned, lines logged at 35 never written),
  // and with a checkpoint 10 iterations before it: the lines of 25 and 30 stay, none later.
  const fs::path dir = fresh_dir("diverge_cut");
  ASSERT_EQ(run(tiny_run(dir, 30)).exit_code, 0);
  poison_actor_adam(dir / "checkpoints" / "ckpt-000000000030.bin");
  const RunResult r = run({"train", "--resume", dir.string(), "--iterations", "60"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("at iteration 31: "), std::string::npos) << r.err;
  EXPECT_EQ(last_logged_iteration(dir / "metrics.jsonl"), 30);
  EXPECT_EQ(count_lines(read_text(dir / "metrics.jsonl")), 6);
}

TEST(TrainerDivergence, EvalRefusesANonFiniteActor) {
  const fs::path dir = fresh_dir("diverge_eval");
  ASSERT_EQ(run(tiny_run(dir, 10)).exit_code, 0);
  // The last float of section actor.1 is robot 1's last parameter (actor_export.cpp).
  std::vector<std::byte> b = read_bytes(dir / "actor.bin");
  const std::size_t s = test::section_index(b, "actor.1");
  const auto end = static_cast<std::size_t>(test::section_offset(b, s) + test::section_size(b, s));
  put_float(b, end - 4, std::numeric_limits<float>::quiet_NaN());
  test::rehash_section(b, s);
  const fs::path bad = dir / "nan_actor.bin";
  write_bytes(bad, b);

  const RunResult r = run({"eval", "--checkpoint", bad.string(), "--episodes", "2"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(bad.string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("robot 1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("finite"), std::string::npos) << r.err;
  // The untouched file evaluates.
  EXPECT_EQ(
      run({"eval", "--checkpoint", (dir / "actor.bin").string(), "--episodes", "2"}).exit_code, 0);
}

TEST(TrainerDivergence, EvalRefusesACheckpointWithANonFiniteActor) {
  // A full checkpoint rebuilds its actors from the learner: the same check as actor.bin's.
  const fs::path dir = fresh_dir("diverge_eval_ckpt");
  ASSERT_EQ(run(tiny_run(dir, 10)).exit_code, 0);
  const fs::path ckpt = dir / "checkpoints" / "ckpt-000000000010.bin";
  std::vector<std::byte> b = read_bytes(ckpt);
  const std::size_t s = test::section_index(b, "learner.agent.2");
  const auto first = static_cast<std::size_t>(test::section_offset(b, s)) + 1 + 8;
  // Actor 2's first parameter and first target parameter (eval takes the exported weights).
  const std::uint64_t count = test::get_u64(b, first - 8);
  put_float(b, first, std::numeric_limits<float>::infinity());
  put_float(b, first + 4 * count + 8, std::numeric_limits<float>::infinity());
  test::rehash_section(b, s);
  write_bytes(ckpt, b);

  const RunResult r = run({"eval", "--checkpoint", ckpt.string(), "--episodes", "2"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(ckpt.string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("robot 2"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace formation::trainer::testing
