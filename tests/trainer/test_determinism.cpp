// Same seed: the same actor.bin for 1, 2 and 8 threads and both backends; another seed: another.
// The same with every deploy effect on, and with algo matd3.
#include <gtest/gtest.h>

#include "process_helpers.h"

namespace formation::trainer::testing {
namespace {

TEST(TrainerDeterminism, ThreadsAndBackendsGiveTheSameActor) {
  const int iterations = 30;
  const fs::path base = fresh_dir("det_1_omp");
  ASSERT_EQ(run(tiny_run(base, iterations, 1, "omp")).exit_code, 0);
  const std::string expected = sha(base / "actor.bin");
  for (const auto& [threads, backend] : std::vector<std::pair<int, std::string>>{
           {2, "omp"}, {8, "omp"}, {1, "tbb"}, {2, "tbb"}, {8, "tbb"}}) {
    const fs::path out = fresh_dir("det_" + std::to_string(threads) + "_" + backend);
    const RunResult r = run(tiny_run(out, iterations, threads, backend));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(sha(out / "actor.bin"), expected) << threads << " threads, " << backend;
  }
  const fs::path other = fresh_dir("det_seed2");
  ASSERT_EQ(run(tiny_run(other, iterations, 2, "omp", "2")).exit_code, 0);
  EXPECT_NE(sha(other / "actor.bin"), expected);
}

// matd3 (twin critics, smoothing noise, delayed actors) keeps the promise as well, and learns
// something else than maddpg.
TEST(TrainerDeterminism, Matd3ThreadsAndBackendsGiveTheSameActor) {
  const int iterations = 30;
  const auto matd3_run = [&](const fs::path& out, int threads, const std::string& backend) {
    std::vector<std::string> args = tiny_run(out, iterations, threads, backend);
    args.insert(args.end(), {"--algo", "matd3"});
    return args;
  };
  const fs::path base = fresh_dir("det_matd3_1_omp");
  ASSERT_EQ(run(matd3_run(base, 1, "omp")).exit_code, 0);
  const std::string expected = sha(base / "actor.bin");
  for (const auto& [threads, backend] :
       std::vector<std::pair<int, std::string>>{{2, "omp"}, {8, "tbb"}}) {
    const fs::path out = fresh_dir("det_matd3_" + std::to_string(threads) + "_" + backend);
    const RunResult r = run(matd3_run(out, threads, backend));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(sha(out / "actor.bin"), expected) << threads << " threads, " << backend;
  }
  const fs::path maddpg = fresh_dir("det_matd3_maddpg");
  ASSERT_EQ(run(tiny_run(maddpg, iterations, 1, "omp")).exit_code, 0);
  EXPECT_NE(sha(maddpg / "actor.bin"), expected);
}

TEST(TrainerDeterminism, EveryDeployEffectOnThreadsAndBackendsGiveTheSameActor) {
  const int iterations = 30;
  const fs::path base = fresh_dir("det_fx_1_omp");
  ASSERT_EQ(run(with_every_deploy_effect(tiny_run(base, iterations, 1, "omp"))).exit_code, 0);
  const std::string expected = sha(base / "actor.bin");
  for (const auto& [threads, backend] :
       std::vector<std::pair<int, std::string>>{{2, "omp"}, {3, "tbb"}, {8, "tbb"}}) {
    const fs::path out = fresh_dir("det_fx_" + std::to_string(threads) + "_" + backend);
    const RunResult r = run(with_every_deploy_effect(tiny_run(out, iterations, threads, backend)));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(sha(out / "actor.bin"), expected) << threads << " threads, " << backend;
  }
  // The effects do change what is learned.
  const fs::path plain = fresh_dir("det_fx_off");
  ASSERT_EQ(run(tiny_run(plain, iterations, 1, "omp")).exit_code, 0);
  EXPECT_NE(sha(plain / "actor.bin"), expected);
}

// n-step returns follow each formation through the replay ring and per-formation noise
// factors are keyed by formation: neither depends on threads or backend.
TEST(TrainerDeterminism, RecipeOptionsOnThreadsAndBackendsGiveTheSameActor) {
  const int iterations = 40;
  const fs::path base = fresh_dir("det_recipe_1_omp");
  ASSERT_EQ(run(with_recipe_options(tiny_run(base, iterations, 1, "omp"))).exit_code, 0);
  const std::string expected = sha(base / "actor.bin");
  for (const auto& [threads, backend] :
       std::vector<std::pair<int, std::string>>{{2, "omp"}, {3, "tbb"}, {8, "omp"}}) {
    const fs::path out = fresh_dir("det_recipe_" + std::to_string(threads) + "_" + backend);
    const RunResult r = run(with_recipe_options(tiny_run(out, iterations, threads, backend)));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(sha(out / "actor.bin"), expected) << threads << " threads, " << backend;
  }
  const fs::path plain = fresh_dir("det_recipe_off");
  ASSERT_EQ(run(tiny_run(plain, iterations, 1, "omp")).exit_code, 0);
  EXPECT_NE(sha(plain / "actor.bin"), expected);
}

}  // namespace
}  // namespace formation::trainer::testing
