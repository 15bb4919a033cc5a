// The CLI's error contract: every bad flag, config value or file gives exit code 2, one line on
// stderr naming the key or file and the valid range, and writes nothing. And --print-config
// writes a file that loads back to the same config and the same run.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "process_helpers.h"

namespace formation::trainer::testing {
namespace {

void expect_usage_error(const RunResult& r, const std::string& must_name,
                        const std::string& must_range = "") {
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(must_name), std::string::npos) << r.err;
  if (!must_range.empty()) {
    EXPECT_NE(r.err.find(must_range), std::string::npos) << r.err;
  }
}

TEST(TrainerCli, UnknownFlag) {
  const fs::path out = fresh_dir("unknown_flag");
  expect_usage_error(run({"train", "--out", out.string(), "--critic-learning-rate", "0.1"}),
                     "--critic-learning-rate");
  EXPECT_FALSE(fs::exists(out));
}

TEST(TrainerCli, OutOfRangeFlag) {
  const fs::path out = fresh_dir("range_flag");
  expect_usage_error(run({"train", "--out", out.string(), "--gamma", "1.5"}), "--gamma: gamma",
                     "valid: [0, 1]");
  expect_usage_error(run({"train", "--out", out.string(), "--threads", "0"}), "threads",
                     "[1, 256]");
  expect_usage_error(run({"train", "--out", out.string(), "--backend", "cuda"}), "backend",
                     "omp|tbb");
  expect_usage_error(run({"train", "--out", out.string(), "--policy-knowledge", "psychic"}),
                     "policy-knowledge", "known|inferred");
  EXPECT_FALSE(fs::exists(out));
}

TEST(TrainerCli, UnknownAndBadKeysInConfigFile) {
  const fs::path dir = fresh_dir("bad_keys");
  fs::create_directories(dir);
  const fs::path unknown = dir / "unknown.toml";
  std::ofstream(unknown) << "seed = 3\nlearning_rate = 0.1\n";
  expect_usage_error(run({"train", "--config", unknown.string(), "--out", (dir / "o").string()}),
                     "learning_rate");
  const fs::path bad = dir / "bad.toml";
  std::ofstream(bad) << "formations = -3\n";
  expect_usage_error(run({"train", "--config", bad.string(), "--out", (dir / "o").string()}),
                     "formations", "[1, 4194304]");
  EXPECT_FALSE(fs::exists(dir / "o"));
}

TEST(TrainerCli, UnreadableConfigFile) {
  const fs::path dir = fresh_dir("unreadable");
  expect_usage_error(
      run({"train", "--config", (dir / "missing.toml").string(), "--out", (dir / "o").string()}),
      "missing.toml");
  EXPECT_FALSE(fs::exists(dir / "o"));
}

TEST(TrainerCli, NonEmptyOutputDirectoryIsRefusedAndUntouched) {
  const fs::path out = fresh_dir("non_empty");
  fs::create_directories(out);
  std::ofstream(out / "precious.txt") << "keep me";
  expect_usage_error(run(tiny_run(out, 10)), out.string());
  EXPECT_EQ(read_text(out / "precious.txt"), "keep me");
  EXPECT_FALSE(fs::exists(out / "config.toml"));
}

TEST(TrainerCli, CorruptedCheckpointIsRejectedAndNothingOverwritten) {
  const fs::path out = fresh_dir("corrupt");
  ASSERT_EQ(run(tiny_run(out, 10)).exit_code, 0);
  const fs::path ckpt = out / "checkpoints" / "ckpt-000000000010.bin";
  ASSERT_TRUE(fs::exists(ckpt));
  // Flip one byte in the middle of the file.
  std::string bytes = read_text(ckpt);
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x5A);
  std::ofstream(ckpt, std::ios::binary | std::ios::trunc) << bytes;
  const std::string actor_before = sha(out / "actor.bin");
  const std::string metrics_before = read_text(out / "metrics.jsonl");
  const std::string config_before = read_text(out / "config.toml");

  expect_usage_error(run({"train", "--resume", out.string(), "--iterations", "20"}),
                     ckpt.filename().string());
  expect_usage_error(run({"eval", "--checkpoint", ckpt.string()}), ckpt.filename().string());
  expect_usage_error(run({"inspect", ckpt.string()}), ckpt.filename().string());
  EXPECT_EQ(sha(out / "actor.bin"), actor_before);
  EXPECT_EQ(read_text(out / "metrics.jsonl"), metrics_before);
  EXPECT_EQ(read_text(out / "config.toml"), config_before);

  // A truncated actor.bin as well.
  const fs::path actor_copy = out / "truncated_actor.bin";
  const std::string actor_bytes = read_text(out / "actor.bin");
  std::ofstream(actor_copy, std::ios::binary) << actor_bytes.substr(0, actor_bytes.size() / 3);
  expect_usage_error(run({"eval", "--checkpoint", actor_copy.string()}), "truncated_actor.bin");
}

// Resume reads metrics.jsonl back: a line it cannot read is named by file and line, and the run
// is refused before anything is written.
TEST(TrainerCli, MalformedMetricsLineIsRejectedAndNothingOverwritten) {
  const fs::path out = fresh_dir("bad_metrics");
  ASSERT_EQ(run(tiny_run(out, 10)).exit_code, 0);
  const std::string metrics = read_text(out / "metrics.jsonl");
  const std::string first_line = metrics.substr(0, metrics.find('\n') + 1);
  const std::string config_before = read_text(out / "config.toml");
  const std::string actor_before = sha(out / "actor.bin");
  for (const std::string bad : {"garbage", "{\"iteration\":", "[5]", "{\"iteration\":-5}",
                                "{\"iteration\":\"5\"}", "{\"env_steps\":40}", ""}) {
    std::ofstream(out / "metrics.jsonl", std::ios::binary | std::ios::trunc)
        << first_line << bad << "\n";
    const RunResult r = run({"train", "--resume", out.string(), "--iterations", "20"});
    expect_usage_error(r, "metrics.jsonl:2: ", "valid:");
    EXPECT_EQ(read_text(out / "metrics.jsonl"), first_line + bad + "\n") << bad;
  }
  EXPECT_EQ(read_text(out / "config.toml"), config_before);
  EXPECT_EQ(sha(out / "actor.bin"), actor_before);
}

// Resume keeps the lines up to the checkpoint's iteration, byte for byte, and drops a torn last
// line; the resumed run logs the rest again.
TEST(TrainerCli, ResumeKeepsTheMetricsUpToTheCheckpoint) {
  const fs::path out = fresh_dir("resume_metrics");
  ASSERT_EQ(run(tiny_run(out, 20)).exit_code, 0);
  std::stringstream lines(read_text(out / "metrics.jsonl"));
  std::string line, kept;
  for (int i = 0; i < 2 && std::getline(lines, line); ++i) kept += line + "\n";  // 5 and 10
  ASSERT_TRUE(fs::remove(out / "checkpoints" / "ckpt-000000000020.bin"));
  {
    std::ofstream torn(out / "metrics.jsonl", std::ios::binary | std::ios::app);
    torn << "{\"iteration\":25,\"env_st";
  }
  const RunResult r = run({"train", "--resume", out.string(), "--iterations", "20"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string after = read_text(out / "metrics.jsonl");
  EXPECT_EQ(after.substr(0, kept.size()), kept);
  EXPECT_EQ(count_lines(after), 4) << after;
  EXPECT_NE(after.find("{\"iteration\":15,"), std::string::npos) << after;
  EXPECT_NE(after.find("{\"iteration\":20,"), std::string::npos) << after;
  EXPECT_EQ(after.find("\"iteration\":25"), std::string::npos) << after;
  EXPECT_EQ(after.back(), '\n');
}

TEST(TrainerCli, EvalFlagErrors) {
  const fs::path out = fresh_dir("eval_flags");
  ASSERT_EQ(run(tiny_run(out, 10)).exit_code, 0);
  const std::string actor = (out / "actor.bin").string();
  expect_usage_error(run({"eval", "--checkpoint", actor, "--episodes", "0"}), "--episodes",
                     "[1, 1000000]");
  expect_usage_error(run({"eval", "--checkpoint", actor, "--controller", "magic"}), "--controller",
                     "learned|analytic");
  expect_usage_error(run({"eval", "--checkpoint", actor, "--set", "warp-drive=1"}), "warp-drive");
  expect_usage_error(run({"eval", "--checkpoint", actor, "--set", "r-safe=-1"}), "r-safe");
  expect_usage_error(run({"eval", "--checkpoint", (out / "nope.bin").string()}), "nope.bin");
  // CLI11 alone would wrap -1 to 2^64 - 1 and evaluate on other starts than asked for.
  expect_usage_error(run({"eval", "--checkpoint", actor, "--seed", "-1"}), "--seed = '-1'",
                     "[0, 9223372036854775807]");
  expect_usage_error(run({"eval", "--checkpoint", actor, "--seed", "18446744073709551616"}),
                     "--seed", "[0, 9223372036854775807]");
  EXPECT_EQ(
      run({"eval", "--checkpoint", actor, "--episodes", "2", "--set", "r-safe=0.6"}).exit_code, 0);
}

TEST(TrainerCli, ResumeRefusesChangedLearnerKeys) {
  const fs::path out = fresh_dir("resume_changed");
  ASSERT_EQ(run(tiny_run(out, 10)).exit_code, 0);
  expect_usage_error(run({"train", "--resume", out.string(), "--critic-lr", "0.5"}), "critic-lr");
}

TEST(TrainerCli, PrintConfigLoadsBackToTheSameConfigAndRun) {
  const fs::path dir = fresh_dir("print_config");
  fs::create_directories(dir);
  std::vector<std::string> args = tiny_run(dir / "unused", 12);
  args.push_back("--critic-lr");
  args.push_back("0.0037");
  args.push_back("--policy-knowledge");
  args.push_back("known");
  std::vector<std::string> print = args;
  print.push_back("--print-config");
  const RunResult first = run(print);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_FALSE(fs::exists(dir / "unused"));  // --print-config writes nothing
  const fs::path file = dir / "effective.toml";
  std::ofstream(file) << first.out;

  const RunResult second = run({"train", "--config", file.string(), "--print-config"});
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(second.out, first.out);

  // The same run: flags vs the file.
  std::vector<std::string> by_flags = tiny_run(dir / "by_flags", 12);
  by_flags.insert(by_flags.end(), {"--critic-lr", "0.0037", "--policy-knowledge", "known"});
  ASSERT_EQ(run(by_flags).exit_code, 0);
  const RunResult by_file =
      run({"train", "--config", file.string(), "--out", (dir / "by_file").string()});
  ASSERT_EQ(by_file.exit_code, 0) << by_file.err;
  EXPECT_EQ(sha(dir / "by_flags" / "actor.bin"), sha(dir / "by_file" / "actor.bin"));
  EXPECT_EQ(read_text(dir / "by_flags" / "config.toml"), first.out);
}

TEST(TrainerCli, InspectPrintsKindShapesAndWeightsHash) {
  const fs::path out = fresh_dir("inspect");
  ASSERT_EQ(run(tiny_run(out, 10)).exit_code, 0);
  const RunResult actor = run({"inspect", (out / "actor.bin").string(), "--json"});
  ASSERT_EQ(actor.exit_code, 0) << actor.err;
  EXPECT_NE(actor.out.find("\"kind\":\"actor_export\""), std::string::npos) << actor.out;
  EXPECT_NE(actor.out.find("\"actor_shapes\":[\"12x16x16x2\""), std::string::npos) << actor.out;
  const RunResult ckpt =
      run({"inspect", (out / "checkpoints" / "ckpt-000000000010.bin").string(), "--json"});
  ASSERT_EQ(ckpt.exit_code, 0) << ckpt.err;
  EXPECT_NE(ckpt.out.find("\"kind\":\"learner_state\""), std::string::npos);
  // The same actors inside both files: the same weights hash.
  const auto hash_of = [](const std::string& json) {
    const auto at = json.find("\"weights_sha256\":\"");
    return at == std::string::npos ? std::string() : json.substr(at + 18, 64);
  };
  EXPECT_EQ(hash_of(actor.out).size(), 64U);
  EXPECT_EQ(hash_of(actor.out), hash_of(ckpt.out));
}

}  // namespace
}  // namespace formation::trainer::testing
