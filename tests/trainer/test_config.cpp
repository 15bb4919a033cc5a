// The config table: every key round-trips through config.toml, unknown keys and bad values are
// errors that name the key and the valid range.
#include <gtest/gtest.h>

#include "formation/trainer/config.h"
#include "formation/trainer/errors.h"
#include "formation/trainer/flat_toml.h"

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

TEST(TrainerConfig, EveryTableKeyAppearsInTheFile) {
  const std::string text = to_toml(TrainConfig{});
  for (const TrainParam& p : train_params()) {
    EXPECT_NE(text.find("\n" + p.key + " = "), std::string::npos) << p.key;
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
  EXPECT_NE(m.find("[0.0, 1.0]"), std::string::npos) << m;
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

TEST(FlatToml, RejectsTablesDuplicatesAndMalformedLines) {
  EXPECT_THROW(parse_flat_toml("[learner]\ngamma = 0.9\n", "x"), UsageError);
  EXPECT_THROW(parse_flat_toml("gamma = 0.9\ngamma = 0.8\n", "x"), UsageError);
  EXPECT_THROW(parse_flat_toml("gamma 0.9\n", "x"), UsageError);
  EXPECT_THROW(parse_flat_toml("graph = \"ring\n", "x"), UsageError);
  const auto e = parse_flat_toml("# c\n a = \"x # y\"  # z\nb = [1, 2]\n", "x");
  ASSERT_EQ(e.size(), 2U);
  EXPECT_EQ(e[0].value, "x # y");
  EXPECT_EQ(e[1].value, "1,2");
  EXPECT_EQ(e[1].line, 3);
}

TEST(TrainerConfig, EnvParamTextsRoundTrip) {
  TrainConfig c;
  apply_value(c, "r-safe", "0.7", "t");
  apply_value(c, "horizon", "123", "t");
  const envs::FormationParams p = env_params_from_texts(env_param_texts(c), "actor.bin");
  EXPECT_EQ(p.r_safe, 0.7F);
  EXPECT_EQ(p.horizon, 123);
}

}  // namespace
}  // namespace formation::trainer
