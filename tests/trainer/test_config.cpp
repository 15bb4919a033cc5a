// The config table: every key round-trips through config.toml, unknown keys and bad values are
// errors that name the key and the valid range.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "formation/trainer/config.h"
#include "formation/trainer/errors.h"

namespace formation::trainer {
namespace {

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

TEST(TrainerConfig, DefaultsRoundTripThroughToml) {
  const TrainConfig defaults;
  const std::string text = to_toml(defaults);
  const TrainConfig loaded = config_from_toml_text(text, "test.toml");
  EXPECT_EQ(to_toml(loaded), text);
}

// A config the trainer wrote before the smoothness keys existed was trained without the term:
// read back (a checkpoint's, or config.toml on --resume) it keeps it off, whatever the default.
TEST(TrainerConfig, AStoredConfigWithoutTheSmoothnessKeysReadsAsOff) {
  const TrainConfig defaults;
  ASSERT_GT(defaults.learner.smoothness_weight, 0.0F);
  std::string text;
  std::istringstream lines(to_toml(defaults));
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("smoothness-", 0) != 0) text += line + "\n";
  }
  ASSERT_NE(text, to_toml(defaults));
  const TrainConfig loaded = config_from_toml_text(text, "old.toml");
  EXPECT_EQ(loaded.learner.smoothness_weight, 0.0F);
  EXPECT_EQ(loaded.learner.smoothness_std, defaults.learner.smoothness_std);
  EXPECT_EQ(config_from_toml_text(to_toml(defaults), "new.toml").learner.smoothness_weight,
            defaults.learner.smoothness_weight);
}

// The near-error fields' smoothness noise is the error's times the gain (learner_config).
TEST(TrainerConfig, NearErrorFieldsScaleTheSmoothnessNoise) {
  TrainConfig config;
  EXPECT_TRUE(learner_config(config).smoothness_input_scale.empty());
  config.env.near_error_gain = 10.0F;
  const maddpg::MaddpgConfig l = learner_config(config);
  ASSERT_EQ(l.obs_dim, 14);
  ASSERT_EQ(l.smoothness_input_scale.size(), 14U);
  for (int f = 0; f < 14; ++f) {
    EXPECT_EQ(l.smoothness_input_scale[static_cast<std::size_t>(f)], f >= 12 ? 10.0F : 1.0F) << f;
  }
  l.validate();
}

TEST(TrainerConfig, EveryKeyChangedRoundTrips) {
  TrainConfig c;
  apply_value(c, "seed", "987654321987", "t");
  apply_value(c, "critic-lr", "0.0031", "t");
  apply_value(c, "offsets", "1, 2, -1, 2, 1, -2, -1.25, -2", "t");
  apply_value(c, "graph", "complete", "t");
  apply_value(c, "policy-knowledge", "known", "t");
  apply_value(c, "actor-hidden", "[32, 16, 8]", "t");
  apply_value(c, "reference", "circle", "t");
  apply_value(c, "plot", "false", "t");
  apply_value(c, "tau", "0.123456789", "t");
  const std::string text = to_toml(c);
  const TrainConfig loaded = config_from_toml_text(text, "test.toml");
  EXPECT_EQ(to_toml(loaded), text);
  EXPECT_EQ(loaded.run.seed, 987654321987ULL);
  EXPECT_EQ(loaded.learner.lr_critic, 0.0031F);
  EXPECT_EQ(loaded.learner.tau, 0.123456789F);
  ASSERT_EQ(loaded.env.offsets.size(), 4U);
  EXPECT_EQ(loaded.env.offsets[3].x, -1.25F);
  EXPECT_EQ(loaded.learner.actor_hidden, (std::vector<int>{32, 16, 8}));
  EXPECT_EQ(loaded.env.graph, envs::GraphKind::complete);
  EXPECT_FALSE(loaded.run.plot);
}

TEST(TrainerConfig, EverySchemaKeyAppearsInTheFile) {
  const std::string text = to_toml(TrainConfig{});
  for (const KeyDescription& k : describe_keys(TrainConfig{})) {
    EXPECT_NE(text.find("\n" + k.key + " = " + k.value + "  # " + k.range + "\n"),
              std::string::npos)
        << k.key;
  }
}

TEST(TrainerConfig, UnknownKeyNamesTheKeyAndFile) {
  const std::string m = message_of([] { config_from_toml_text("critic_lr = 0.1\n", "a.toml"); });
  EXPECT_NE(m.find("a.toml:1"), std::string::npos) << m;
  EXPECT_NE(m.find("critic_lr"), std::string::npos) << m;
}

TEST(TrainerConfig, OutOfRangeNamesKeyAndRange) {
  const std::string m = message_of([] { config_from_toml_text("gamma = 1.5\n", "b.toml"); });
  EXPECT_NE(m.find("gamma"), std::string::npos) << m;
  EXPECT_NE(m.find("[0, 1]"), std::string::npos) << m;
  EXPECT_NE(m.find("b.toml:1"), std::string::npos) << m;
  const std::string m2 =
      message_of([] { config_from_toml_text("backend = \"cuda\"\n", "b.toml"); });
  EXPECT_NE(m2.find("omp|tbb"), std::string::npos) << m2;
  const std::string m3 = message_of([] { config_from_toml_text("formations = 2.5\n", "b.toml"); });
  EXPECT_NE(m3.find("formations"), std::string::npos) << m3;
}

TEST(TrainerConfig, CrossFieldErrorsAreUsageErrors) {
  const std::string m = message_of([] {
    config_from_toml_text("algo = \"ddpg\"\npolicy-knowledge = \"inferred\"\n", "c.toml");
  });
  EXPECT_NE(m.find("policy-knowledge"), std::string::npos) << m;
  const std::string m2 = message_of([] { config_from_toml_text("robots = 3\n", "c.toml"); });
  EXPECT_FALSE(m2.empty());  // 4 offsets for 3 robots
}

TEST(TomlFile, RejectsTablesDuplicatesAndMalformedLinesWithFileAndLine) {
  const auto message = [](const char* text) {
    return message_of([&] { config_from_toml_text(text, "x.toml"); });
  };
  EXPECT_NE(message("seed = 3\n[learner]\ngamma = 0.9\n").find("x.toml:"), std::string::npos);
  EXPECT_NE(message("seed = 3\n[learner]\ngamma = 0.9\n").find("flat"), std::string::npos);
  EXPECT_NE(message("gamma = 0.9\ngamma = 0.8\n").find("x.toml:2"), std::string::npos);
  EXPECT_NE(message("gamma 0.9\n").find("x.toml:1"), std::string::npos);
  EXPECT_NE(message("\ngraph = \"ring\n").find("x.toml:2"), std::string::npos);
  EXPECT_NE(message("learner.gamma = 0.9\n").find("flat"), std::string::npos);
  EXPECT_NE(message("actor-hidden = [[1], [2]]\n").find("actor-hidden"), std::string::npos);
}

TEST(TomlFile, ValuesOfEveryTomlKindReadBack) {
  const TrainConfig c = config_from_toml_text(
      "# comment\n"
      "graph = \"complete\"  # a string\n"
      "actor-hidden = [\n  32,\n  16,\n]\n"
      "plot = false\n"
      "gamma = 1\n"  // an integer for a float key
      "tau = 1e-2\n",
      "y.toml");
  EXPECT_EQ(c.env.graph, envs::GraphKind::complete);
  EXPECT_EQ(c.learner.actor_hidden, (std::vector<int>{32, 16}));
  EXPECT_FALSE(c.run.plot);
  EXPECT_EQ(c.learner.gamma, 1.0F);
  EXPECT_EQ(c.learner.tau, 0.01F);
  EXPECT_NE(message_of([] {
              config_from_toml_text("formations = 2.5\n", "z.toml");
            }).find("z.toml:1: formations = '2.5' is invalid; valid: [1, 4194304]"),
            std::string::npos);
}

}  // namespace
}  // namespace formation::trainer
