// formation sweep, one process: every seed's run is `formation train --seed S` bit for bit; the
// summary's statistics; re-running the command keeps finished seeds, resumes stopped ones and
// gives the same files; SIGTERM stops it and the same command finishes it with the bits of an
// uninterrupted sweep; bad directories and flags are refused before anything is written.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "formation/trainer/run_dir.h"
#include "formation/trainer/sweep_summary.h"
#include "sweep_helpers.h"

namespace formation::trainer::testing {
namespace {

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(SweepSpread, MeanSampleStdMedianAndEmpty) {
  const Spread odd = spread_of({3.0, 1.0, 2.0});
  EXPECT_EQ(odd.count, 3);
  EXPECT_DOUBLE_EQ(odd.mean, 2.0);
  EXPECT_DOUBLE_EQ(odd.std, 1.0);  // sample std: sqrt(((1)^2 + 0 + (1)^2) / 2)
  EXPECT_DOUBLE_EQ(odd.median, 2.0);
  EXPECT_DOUBLE_EQ(odd.min, 1.0);
  EXPECT_DOUBLE_EQ(odd.max, 3.0);
  const Spread even = spread_of({4.0, 1.0, 2.0, 10.0});
  EXPECT_DOUBLE_EQ(even.median, 3.0);
  EXPECT_DOUBLE_EQ(even.mean, 4.25);
  EXPECT_NEAR(even.std, std::sqrt((0.25 * 0.25 + 3.25 * 3.25 + 2.25 * 2.25 + 5.75 * 5.75) / 3),
              1e-12);
  const Spread one = spread_of({0.5});
  EXPECT_DOUBLE_EQ(one.std, 0.0);
  EXPECT_DOUBLE_EQ(one.median, 0.5);
  const Spread none = spread_of({});
  EXPECT_EQ(none.count, 0);
  EXPECT_DOUBLE_EQ(none.mean, -1.0);
}

TEST(SweepSpread, TimeToFormationSpreadsOnlyOverSeedsThatGotThere) {
  SweepSummary summary;
  for (double t : {-1.0, 4.0, 6.0}) {
    SeedOutcome run;
    run.learned.time_to_formation_median = t;
    run.learned.mean_final_error = t + 2;
    summary.runs.push_back(run);
  }
  for (const SpreadMetric& m : spread_metrics()) {
    const Spread s = spread_of_metric(summary, m);
    if (std::string(m.key) == "time_to_formation_median") {
      EXPECT_EQ(s.count, 2);
      EXPECT_DOUBLE_EQ(s.mean, 5.0);
    }
    if (std::string(m.key) == "mean_final_error") {
      EXPECT_EQ(s.count, 3);
      EXPECT_DOUBLE_EQ(s.mean, 5.0);
    }
  }
}

TEST(Sweep, EachSeedIsTheTrainRunOfThatSeed) {
  const fs::path out = fresh_dir("sweep_equals_train");
  const RunResult r = run(tiny_sweep(out, "5,2", 30));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json json = nlohmann::json::parse(read_text(out / "sweep.json"));
  EXPECT_EQ(json.at("seeds"), nlohmann::json::array({5, 2})) << json;
  for (const int seed : {5, 2}) {
    const std::string name = std::to_string(seed);
    const fs::path alone = fresh_dir("sweep_train_" + name);
    ASSERT_EQ(run(tiny_run(alone, 30, 1, "omp", name)).exit_code, 0);
    const std::string expected = sha(alone / "actor.bin");
    EXPECT_EQ(sha(out / ("seed-" + name) / "actor.bin"), expected) << "seed " << seed;
    const nlohmann::json& entry = json.at("runs").at(seed == 5 ? 0 : 1);
    EXPECT_EQ(entry.at("seed"), seed) << json;
    EXPECT_EQ(entry.at("iteration"), 30) << json;
    EXPECT_EQ(entry.at("actor_sha256"), expected) << json;
  }
  EXPECT_EQ(count_lines(read_text(out / "sweep.csv")), 3);  // header and one line per seed
  EXPECT_EQ(json.at("eval"), nlohmann::json({{"episodes", 20}, {"seed", 12345}})) << json;
  EXPECT_EQ(json.at("analytic_avoidance").at("controller"), "analytic_avoidance") << json;
  EXPECT_TRUE(contains(r.out, "mean_final_error")) << r.out;
  // Every line of a seed's run names the seed (the ranks of a sweep share one output).
  EXPECT_TRUE(contains(r.out, "seed 5: formation train: training")) << r.out;
  EXPECT_TRUE(contains(r.out, "seed 2: iter 30/30 ")) << r.out;
}

TEST(Sweep, RerunKeepsFinishedSeedsResumesStoppedOnesAndGivesTheSameFiles) {
  const fs::path out = fresh_dir("sweep_rerun");
  ASSERT_EQ(run(tiny_sweep(out, "1-3", 30)).exit_code, 0);
  const std::string json = read_text(out / "sweep.json");
  const std::string csv = read_text(out / "sweep.csv");
  // Seed 2 as a stop after iteration 20 leaves it: its last checkpoint and actor.bin gone.
  const RunPaths seed2{out / "seed-2"};
  ASSERT_TRUE(fs::remove(seed2.checkpoint(30)));
  ASSERT_TRUE(fs::remove(seed2.actor()));
  const RunResult again = run(tiny_sweep(out, "1-3", 30));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(contains(again.out, "seed 1 (1 of 3, rank 0 of 1): trained earlier")) << again.out;
  EXPECT_TRUE(contains(again.out, "seed 2 (2 of 3, rank 0 of 1): resuming")) << again.out;
  EXPECT_TRUE(contains(again.out, "seed 3 (3 of 3, rank 0 of 1): trained earlier")) << again.out;
  EXPECT_EQ(read_text(out / "sweep.json"), json);
  EXPECT_EQ(read_text(out / "sweep.csv"), csv);
  // More iterations continue every seed from its checkpoint: each equals a fresh longer run.
  ASSERT_EQ(run(tiny_sweep(out, "1-3", 40)).exit_code, 0);
  const fs::path longer = fresh_dir("sweep_rerun_longer");
  ASSERT_EQ(run(tiny_sweep(longer, "1-3", 40)).exit_code, 0);
  EXPECT_EQ(read_text(out / "sweep.json"), read_text(longer / "sweep.json"));
}

TEST(Sweep, SigtermStopsAndTheSameCommandFinishesWithTheUninterruptedBits) {
  const int iterations = 400;
  const fs::path whole = fresh_dir("sweep_whole");
  ASSERT_EQ(run(tiny_sweep(whole, "1-2", iterations)).exit_code, 0);
  // The stopped sweep continues a shorter finished one: its sweep.json must not outlive the
  // stop (it would describe actors that are no longer in the seed directories).
  const fs::path cut = fresh_dir("sweep_cut");
  ASSERT_EQ(run(tiny_sweep(cut, "1-2", 20)).exit_code, 0);
  ASSERT_TRUE(fs::exists(cut / "sweep.json"));
  const pid_t pid =
      spawn(tiny_sweep(cut, "1-2", iterations), cut.string() + ".out", cut.string() + ".err");
  // Stop it once seed 1's run has gone past iteration 20 (its checkpoints come every 10): the
  // two seeds still have more than 700 iterations to go, far more than the polling takes.
  const RunPaths seed1{cut / "seed-1"};
  const auto latest = [&] {
    const auto list = list_checkpoints(seed1);
    return list.empty() ? std::int64_t{-1} : list.back().iteration;
  };
  for (int i = 0; i < 4000 && latest() <= 20; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ::kill(pid, SIGTERM);
  ASSERT_EQ(wait_exit(pid), 128 + SIGTERM);
  EXPECT_FALSE(fs::exists(cut / "sweep.json"));
  EXPECT_FALSE(fs::exists(cut / "sweep.csv"));
  EXPECT_TRUE(contains(read_text(cut.string() + ".out"), "the same command continues"));
  const RunResult finished = run(tiny_sweep(cut, "1-2", iterations));
  ASSERT_EQ(finished.exit_code, 0) << finished.err;
  EXPECT_EQ(read_text(cut / "sweep.json"), read_text(whole / "sweep.json"));
  for (const std::string seed : {"seed-1", "seed-2"}) {
    EXPECT_EQ(sha(cut / seed / "actor.bin"), sha(whole / seed / "actor.bin")) << seed;
  }
}

void expect_refused(const RunResult& r, const std::vector<std::string>& parts) {
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  for (const std::string& part : parts) EXPECT_TRUE(contains(r.err, part)) << r.err;
}

TEST(Sweep, BadDirectoriesAndFlagsAreRefusedBeforeAnythingIsWritten) {
  const fs::path out = fresh_dir("sweep_refused");
  ASSERT_EQ(run(tiny_sweep(out, "1-2", 30)).exit_code, 0);
  const std::string actor_sha = sha(out / "seed-1" / "actor.bin");
  const std::string json = read_text(out / "sweep.json");

  // Another learner setting than the seed's run directory: named, nothing touched.
  std::vector<std::string> other = tiny_sweep(out, "1-2", 30);
  other.insert(other.end(), {"--actor-lr", "0.002"});
  expect_refused(run(other),
                 {"seed-1/config.toml", "actor-lr = 0.001", "actor-lr = 0.002", "--force"});
  EXPECT_EQ(sha(out / "seed-1" / "actor.bin"), actor_sha);
  EXPECT_EQ(read_text(out / "sweep.json"), json);

  expect_refused(run(tiny_sweep(out, "1-2", 20)),
                 {"trained to iteration 30", "beyond --iterations = 20", "valid: >= 30"});

  const fs::path stranger = fresh_dir("sweep_stranger");
  fs::create_directories(stranger / "seed-7");
  { std::ofstream(stranger / "seed-7" / "notes.txt") << "mine\n"; }
  expect_refused(run(tiny_sweep(stranger, "7", 30)), {"seed-7", "no config.toml", "--force"});
  EXPECT_EQ(read_text(stranger / "seed-7" / "notes.txt"), "mine\n");

  std::vector<std::string> with_seed = tiny_sweep(out, "1", 30);
  with_seed.insert(with_seed.end(), {"--seed", "4"});
  expect_refused(run(with_seed), {"--seed", "--seeds"});
  expect_refused(run(tiny_sweep(out, "2-1", 30)), {"--seeds", "'2-1'", "valid:"});
  std::vector<std::string> negative_eval_seed = tiny_sweep(out, "1", 30);
  negative_eval_seed.insert(negative_eval_seed.end(), {"--eval-seed", "-1"});
  expect_refused(run(negative_eval_seed), {"--eval-seed = '-1'", "[0, 9223372036854775807]"});
  std::vector<std::string> no_eval = tiny_sweep(out, "1", 30);
  for (std::size_t i = 0; i + 1 < no_eval.size(); ++i) {
    if (no_eval[i] == "--eval-episodes") no_eval[i + 1] = "0";
  }
  expect_refused(run(no_eval), {"eval-episodes = 0", "valid: [1, 100000]"});
  EXPECT_EQ(read_text(out / "sweep.json"), json);

  std::vector<std::string> no_out = tiny_sweep("", "1", 30);
  expect_refused(run(no_out), {"--out: empty", "valid: a directory path"});
  EXPECT_EQ(read_text(out / "sweep.json"), json);
}

TEST(Sweep, ForceRetrainsOnlyWhatCannotBeContinued) {
  const fs::path out = fresh_dir("sweep_force");
  ASSERT_EQ(run(tiny_sweep(out, "1-4", 30)).exit_code, 0);
  const auto actor_of = [&](int seed) {
    return sha(out / ("seed-" + std::to_string(seed)) / "actor.bin");
  };
  const std::string seed1 = actor_of(1), seed2 = actor_of(2), seed3 = actor_of(3);
  // Seed 1 holds another config, seed 2's latest checkpoint is damaged, seed 3 is finished, seed
  // 4 is what a stop before its first config.toml leaves: an empty checkpoints/ and a temporary.
  {
    const fs::path config = out / "seed-1" / "config.toml";
    std::string text = read_text(config);
    const auto at = text.find("actor-lr = 0.001");
    ASSERT_NE(at, std::string::npos);
    text.replace(at, 16, "actor-lr = 0.002");
    std::ofstream(config, std::ios::binary) << text;
  }
  const RunPaths seed2_paths{out / "seed-2"};
  {
    std::fstream f(seed2_paths.checkpoint(30), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('\x5a');
  }
  fs::remove_all(out / "seed-4");
  fs::create_directories(out / "seed-4" / "checkpoints");
  { std::ofstream(out / "seed-4" / ".config.toml.tmp-123-0") << "partial"; }

  // Without --force: the first bad seed is named, nothing trains.
  const RunResult refused = run(tiny_sweep(out, "1-4", 30));
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_TRUE(contains(refused.err, "seed-1/config.toml")) << refused.err;
  const RunResult damaged = run(tiny_sweep(out, "2-4", 30));
  EXPECT_EQ(damaged.exit_code, 2);
  EXPECT_TRUE(contains(damaged.err, "ckpt-")) << damaged.err;
  EXPECT_EQ(count_lines(damaged.err), 1) << damaged.err;

  std::vector<std::string> forced = tiny_sweep(out, "1-4", 30);
  forced.push_back("--force");
  const RunResult r = run(forced);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "seed 1 (1 of 4, rank 0 of 1): training (replacing")) << r.out;
  EXPECT_TRUE(contains(r.out, "seed 2 (2 of 4, rank 0 of 1): training (replacing")) << r.out;
  EXPECT_TRUE(contains(r.out, "seed 3 (3 of 4, rank 0 of 1): trained earlier")) << r.out;
  EXPECT_TRUE(contains(r.out, "seed 4 (4 of 4, rank 0 of 1): training (replacing")) << r.out;
  EXPECT_EQ(actor_of(1), seed1);  // retrained with the sweep's own config: the same bits
  EXPECT_EQ(actor_of(2), seed2);
  EXPECT_EQ(actor_of(3), seed3);
  EXPECT_FALSE(fs::exists(out / "seed-4" / ".config.toml.tmp-123-0"));
}

}  // namespace
}  // namespace formation::trainer::testing
