// Same seed: the same actor.bin for 1, 2 and 8 threads and both backends; another seed: another.
// The same with every deploy effect on, with algo matd3, and with the learning-recipe options.
#include <gtest/gtest.h>

#include <functional>

#include "process_helpers.h"

namespace formation::trainer::testing {
namespace {

using RunArgs = std::function<std::vector<std::string>(const fs::path& out, int threads,
                                                       const std::string& backend)>;
using Layouts = std::vector<std::pair<int, std::string>>;

// Trains `args` on 1 thread (OpenMP) and on every layout of `others` into directories named after
// `name`; every actor.bin must be the first one. Returns its SHA-256.
std::string expect_same_actor(const std::string& name, const RunArgs& args, const Layouts& others) {
  const fs::path base = fresh_dir(name + "_1_omp");
  const RunResult first = run(args(base, 1, "omp"));
  EXPECT_EQ(first.exit_code, 0) << first.err;
  const std::string expected = sha(base / "actor.bin");
  for (const auto& [threads, backend] : others) {
    const fs::path out = fresh_dir(name + "_" + std::to_string(threads) + "_" + backend);
    const RunResult r = run(args(out, threads, backend));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(sha(out / "actor.bin"), expected)
        << name << ", " << threads << " threads, " << backend;
  }
  return expected;
}

// The actor.bin SHA-256 of the plain tiny run (seed `seed`).
std::string plain_actor(const std::string& name, int iterations, const std::string& seed = "1") {
  const fs::path out = fresh_dir(name);
  EXPECT_EQ(run(tiny_run(out, iterations, 2, "omp", seed)).exit_code, 0);
  return sha(out / "actor.bin");
}

TEST(TrainerDeterminism, ThreadsAndBackendsGiveTheSameActor) {
  const int iterations = 30;
  const std::string expected =
      expect_same_actor("det",
                        [&](const fs::path& out, int threads, const std::string& backend) {
                          return tiny_run(out, iterations, threads, backend);
                        },
                        {{2, "omp"}, {8, "omp"}, {1, "tbb"}, {2, "tbb"}, {8, "tbb"}});
  EXPECT_NE(plain_actor("det_seed2", iterations, "2"), expected);
}

// matd3 (twin critics, smoothing noise, delayed actors) keeps the promise as well, and learns
// something else than maddpg.
TEST(TrainerDeterminism, Matd3ThreadsAndBackendsGiveTheSameActor) {
  const int iterations = 30;
  const std::string expected = expect_same_actor(
      "det_matd3",
      [&](const fs::path& out, int threads, const std::string& backend) {
        std::vector<std::string> args = tiny_run(out, iterations, threads, backend);
        args.insert(args.end(), {"--algo", "matd3"});
        return args;
      },
      {{2, "omp"}, {8, "tbb"}});
  EXPECT_NE(plain_actor("det_matd3_maddpg", iterations), expected);
}

TEST(TrainerDeterminism, EveryDeployEffectOnThreadsAndBackendsGiveTheSameActor) {
  const int iterations = 30;
  const std::string expected = expect_same_actor(
      "det_fx",
      [&](const fs::path& out, int threads, const std::string& backend) {
        return with_every_deploy_effect(tiny_run(out, iterations, threads, backend));
      },
      {{2, "omp"}, {3, "tbb"}, {8, "tbb"}});
  // The effects do change what is learned.
  EXPECT_NE(plain_actor("det_fx_off", iterations), expected);
}

// n-step returns follow each formation through the replay ring and per-formation noise
// factors are keyed by formation: neither depends on threads or backend.
TEST(TrainerDeterminism, RecipeOptionsOnThreadsAndBackendsGiveTheSameActor) {
  const int iterations = 40;
  const std::string expected =
      expect_same_actor("det_recipe",
                        [&](const fs::path& out, int threads, const std::string& backend) {
                          return with_recipe_options(tiny_run(out, iterations, threads, backend));
                        },
                        {{2, "omp"}, {3, "tbb"}, {8, "omp"}});
  EXPECT_NE(plain_actor("det_recipe_off", iterations), expected);
}

}  // namespace
}  // namespace formation::trainer::testing
