// The key order of every JSON output of `formation` (metrics.jsonl, eval --json, sweep.json,
// inspect --json), pinned here against the order written in this file, recursively: scripts and
// diffs rely on it, and nlohmann's ordered_json makes it the order in which the code inserts.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "sweep_helpers.h"

namespace formation::trainer::testing {
namespace {

using Json = nlohmann::ordered_json;  // parses keeping the document's key order
using Keys = std::vector<std::string>;

// Every object key of a JSON value, depth first in document order, as a dotted path; an array
// adds its elements' keys under their index ("runs.0.seed"), not the elements themselves.
Keys key_paths(const Json& j, const std::string& prefix = "") {
  Keys out;
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      out.push_back(prefix + key);
      const Keys inner = key_paths(value, prefix + key + ".");
      out.insert(out.end(), inner.begin(), inner.end());
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) {
      const Keys inner = key_paths(j[i], prefix + std::to_string(i) + ".");
      out.insert(out.end(), inner.begin(), inner.end());
    }
  }
  return out;
}

// `name` and then `name.<key>` for each key.
Keys object(const std::string& name, const Keys& keys) {
  Keys out = {name};
  for (const std::string& k : keys) out.push_back(name + "." + k);
  return out;
}

void append(Keys& to, const Keys& more) { to.insert(to.end(), more.begin(), more.end()); }

Keys top_level_keys(const Json& j) {
  Keys out;
  for (const auto& [key, value] : j.items()) out.push_back(key);
  return out;
}

const Keys kMetricsKeys = {
    "iteration",      "env_steps",       "episodes",           "interval_episodes",
    "episode_reward", "formation_error", "collision_fraction", "collisions_per_episode",
    "critic_loss",    "actor_loss",      "approx_loss",        "approx_distance",
    "noise_std",      "steps_per_second"};

const Keys kFigureKeys = {"controller",
                          "episodes",
                          "mean_final_error",
                          "p95_final_error",
                          "fraction_under_0_2",
                          "collision_fraction",
                          "min_distance",
                          "fraction_in_formation",
                          "time_to_formation_mean",
                          "time_to_formation_median",
                          "time_to_formation_p95",
                          "mean_return"};

// sweep.json's "spread": the figures of formation eval --json that are spread over the seeds.
const Keys kSpreadFigures = {"mean_final_error",         "p95_final_error", "fraction_under_0_2",
                             "collision_fraction",       "min_distance",    "fraction_in_formation",
                             "time_to_formation_median", "mean_return"};
const Keys kSpreadKeys = {"count", "mean", "std", "min", "median", "max"};

const Keys kInspectKeys = {"file",
                           "format_version",
                           "kind",
                           "build_fingerprint",
                           "num_robots",
                           "observation_dim",
                           "observation_layout",
                           "actor_shapes",
                           "seed",
                           "iteration",
                           "weights_sha256",
                           "file_sha256",
                           "sections",
                           "env_params"};

class JsonKeys : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    run_dir_ = fresh_dir("json_keys_run");
    const RunResult r = run(tiny_run(run_dir_, 20));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static fs::path run_dir_;
};
fs::path JsonKeys::run_dir_;

TEST_F(JsonKeys, MetricsLine) {
  std::stringstream lines(read_text(run_dir_ / "metrics.jsonl"));
  std::string line;
  int count = 0;
  while (std::getline(lines, line)) {
    ++count;
    const Json j = Json::parse(line);
    EXPECT_EQ(key_paths(j), kMetricsKeys) << line;
    // A mean over no episode is null, as JSON has no NaN: no episode ends in the first interval
    // (the horizon is 100 iterations).
    if (count == 1) {
      EXPECT_EQ(j.at("interval_episodes"), 0) << line;
      EXPECT_TRUE(j.at("episode_reward").is_null()) << line;
    }
  }
  EXPECT_EQ(count, 4);  // iterations 5, 10, 15, 20
}

TEST_F(JsonKeys, EvalJson) {
  const std::string actor = (run_dir_ / "actor.bin").string();
  for (const std::string primary : {"learned", "analytic"}) {
    const RunResult r =
        run({"eval", "--checkpoint", actor, "--episodes", "5", "--json", "--controller", primary});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    Keys expected = {"checkpoint", "episodes", "seed", "iteration", "primary", "approx_distance"};
    // The chosen controller first, then the comparison.
    const Keys controllers = primary == "learned"
                                 ? Keys{"learned", "analytic", "analytic_avoidance"}
                                 : Keys{"analytic", "analytic_avoidance", "learned"};
    for (const std::string& c : controllers) append(expected, object(c, kFigureKeys));
    const Json j = Json::parse(r.out);
    EXPECT_EQ(key_paths(j), expected) << r.out;
    EXPECT_EQ(j.at("primary"), primary);
  }
}

TEST_F(JsonKeys, InspectJson) {
  const fs::path actor = run_dir_ / "actor.bin";
  const fs::path checkpoint = run_dir_ / "checkpoints" / "ckpt-000000000020.bin";
  for (const fs::path& file : {actor, checkpoint}) {
    const RunResult r = run({"inspect", file.string(), "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    const Json j = Json::parse(r.out);
    Keys expected = kInspectKeys;
    if (file == checkpoint) expected.push_back("config");  // the effective config.toml
    EXPECT_EQ(top_level_keys(j), expected) << r.out;

    // The sections in the file's order: the order the text output lists them in.
    const RunResult text = run({"inspect", file.string()});
    ASSERT_EQ(text.exit_code, 0) << text.err;
    const Keys sections = top_level_keys(j.at("sections"));
    ASSERT_FALSE(sections.empty());
    std::size_t at = text.out.find("sections:\n");
    ASSERT_NE(at, std::string::npos) << text.out;
    for (const std::string& name : sections) {
      const std::size_t next = text.out.find("\n  " + name + " ", at);
      EXPECT_NE(next, std::string::npos) << name << " after position " << at << " in " << text.out;
      at = next;
    }
    // The env params sorted by key, as actor.bin holds them.
    const Keys params = top_level_keys(j.at("env_params"));
    ASSERT_FALSE(params.empty());
    EXPECT_TRUE(std::is_sorted(params.begin(), params.end())) << r.out;
  }
}

TEST(JsonKeysSweep, SweepJson) {
  const fs::path out = fresh_dir("json_keys_sweep");
  const RunResult r = run(tiny_sweep(out, "3,1", 10));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Keys expected = {"seeds", "config_sha256", "eval", "eval.episodes", "eval.seed", "runs"};
  for (const std::string index : {"0", "1"}) {
    const std::string entry = "runs." + index;
    append(expected, {entry + ".seed", entry + ".iteration", entry + ".actor_sha256"});
    append(expected, object(entry + ".learned", kFigureKeys));
  }
  expected.push_back("spread");
  for (const std::string& figure : kSpreadFigures) {
    append(expected, object("spread." + figure, kSpreadKeys));
  }
  append(expected, object("analytic", kFigureKeys));
  append(expected, object("analytic_avoidance", kFigureKeys));
  const std::string text = read_text(out / "sweep.json");
  EXPECT_EQ(key_paths(Json::parse(text)), expected) << text;
}

}  // namespace
}  // namespace formation::trainer::testing
