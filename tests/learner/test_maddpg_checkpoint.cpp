// The learner state saved (with the replay buffer) and reloaded continues with the same bits as
// an uninterrupted run; mismatched configs are rejected with a message naming the key; matd3's
// twin critics are sections of their own, absent from maddpg and ddpg files; the actor export
// carries the actors.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "../io/checkpoint_bytes.h"
#include "formation/core/actor_export.h"
#include "formation/core/checkpoint_file.h"
#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/replay.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

MaddpgConfig small_config(PolicyKnowledge mode, Algo algo = Algo::maddpg) {
  MaddpgConfig c;
  c.algo = algo;
  c.num_agents = 2;
  c.obs_dim = 4;
  c.actor_hidden = {16, 16};
  c.critic_hidden = {16, 16};
  c.approx_hidden = {8};
  c.batch_size = 100;
  c.block_size = 32;
  c.policy_knowledge = mode;
  c.max_act_batch = 50;
  c.seed = 8;
  return c;
}

// The training loop of a test: each iteration acts on 50 formations of random observations,
// stores the transitions, samples a minibatch with the learner's update counter and updates.
struct Trainer {
  MaddpgConfig config;
  par::Executor executor{{2, par::Backend::tbb}};
  MaddpgLearner learner;
  replay::ReplayBuffer buffer;
  replay::Minibatch minibatch;
  std::vector<std::int64_t> indices;
  std::int64_t env_step = 0;

  explicit Trainer(const MaddpgConfig& c)
      : config(c),
        learner(make_learner(c)),
        buffer(replay::ReplayLayout{c.num_agents, c.obs_dim, c.act_dim, 400}),
        minibatch(buffer.layout(), c.batch_size),
        indices(static_cast<std::size_t>(c.batch_size)) {}

  void iterate() {
    const int b = 50;
    const int na = config.num_agents;
    rng::Lane lane(99, rng::Stream::test, static_cast<std::uint32_t>(env_step));
    std::vector<float> obs(static_cast<std::size_t>(na * config.obs_dim * b));
    std::vector<float> next(obs.size());
    std::vector<float> rew(static_cast<std::size_t>(na * b));
    std::vector<std::uint8_t> terminal(static_cast<std::size_t>(b), 0);
    for (float& x : obs) x = lane.next_normal();
    for (float& x : next) x = lane.next_normal();
    for (float& x : rew) x = lane.next_normal();
    std::vector<float> actions(static_cast<std::size_t>(na * config.act_dim * b));
    act(learner, executor, obs.data(), b, env_step, true, actions.data());
    buffer.add_batch({obs, actions, rew, next, terminal, b, {}});
    ++env_step;
    buffer.sample_indices(config.seed, static_cast<std::uint64_t>(learner.update_count), indices);
    buffer.gather(indices, executor, minibatch.view());
    update(learner, executor, minibatch_view(minibatch));
  }

  void save(const std::filesystem::path& path) const {
    CheckpointWriter writer(CheckpointKind::learner_state);
    save_learner(learner, writer);
    buffer.save(writer);
    writer.add_section("test.counters", [&](SectionWriter& out) { out.value(env_step); });
    writer.write(path);
  }

  void load(const std::filesystem::path& path) {
    CheckpointReader reader(path, CheckpointKind::learner_state);
    load_learner(learner, reader);
    buffer.load(reader);
    reader.read_section("test.counters", [&](SectionReader& in) { in.value(env_step); });
  }
};

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("formation_learner_" + name + "_" + std::to_string(::getpid()) + ".ckpt");
}

class Resume : public ::testing::TestWithParam<testing::Mode> {};

// matd3 (policy delay 2) stops after an update with an actor step and resumes with one without.
TEST_P(Resume, ReloadedLearnerContinuesWithTheSameBits) {
  const MaddpgConfig c = small_config(GetParam().second, GetParam().first);
  Trainer straight(c);
  for (int k = 0; k < 20; ++k) straight.iterate();

  const std::filesystem::path path = temp_path(std::string(to_string(GetParam().first)) + "_" +
                                               std::string(to_string(GetParam().second)));
  {
    Trainer first(c);
    for (int k = 0; k < 10; ++k) first.iterate();
    first.save(path);
  }
  Trainer resumed(c);
  resumed.load(path);
  std::filesystem::remove(path);
  EXPECT_EQ(resumed.learner.update_count, 10);
  for (int k = 0; k < 10; ++k) resumed.iterate();

  EXPECT_EQ(resumed.learner.update_count, straight.learner.update_count);
  EXPECT_TRUE(testing::same_bits(testing::all_weights(resumed.learner),
                                 testing::all_weights(straight.learner)));
  for (std::size_t i = 0; i < straight.learner.agents.size(); ++i) {
    EXPECT_EQ(resumed.learner.agents[i].actor.adam.step, c.algo == Algo::matd3 ? 10 : 20);
    EXPECT_EQ(resumed.learner.agents[i].critic.adam.beta2_power,
              straight.learner.agents[i].critic.adam.beta2_power);
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, Resume, testing::all_modes(), testing::mode_name);

std::vector<std::string> section_names_of(const MaddpgLearner& learner) {
  CheckpointWriter writer(CheckpointKind::learner_state);
  save_learner(learner, writer);
  return CheckpointReader(writer.bytes(), "mem.ckpt", CheckpointKind::learner_state)
      .section_names();
}

TEST(LearnerCheckpoint, TwinCriticSectionsOnlyForMatd3) {
  const std::vector<std::string> plain = {"learner.meta", "learner.agent.0", "learner.agent.1"};
  EXPECT_EQ(section_names_of(make_learner(small_config(PolicyKnowledge::known))), plain);
  EXPECT_EQ(section_names_of(make_learner(small_config(PolicyKnowledge::known, Algo::ddpg))),
            plain);
  const std::vector<std::string> matd3 = {"learner.meta", "learner.agent.0",
                                          "learner.twin_critic.0", "learner.agent.1",
                                          "learner.twin_critic.1"};
  EXPECT_EQ(section_names_of(make_learner(small_config(PolicyKnowledge::known, Algo::matd3))),
            matd3);
}

TEST(LearnerCheckpoint, AMatd3FileWithoutATwinCriticIsRejectedNamingTheSection) {
  const MaddpgConfig c = small_config(PolicyKnowledge::inferred, Algo::matd3);
  const MaddpgLearner learner = make_learner(c);
  CheckpointWriter writer(CheckpointKind::learner_state);
  save_learner(learner, writer);
  std::vector<std::byte> bytes = writer.bytes();
  // Renamed in the table (and the header rehashed): the file is valid, the section is missing.
  const std::size_t entry = test::entry_at(test::section_index(bytes, "learner.twin_critic.1"));
  bytes[entry + 8] = static_cast<std::byte>('T');
  test::rehash_header(bytes);
  MaddpgLearner target = make_learner(c);
  try {
    load_learner(target, CheckpointReader(bytes, "twin.ckpt", CheckpointKind::learner_state));
    FAIL() << "loaded a matd3 checkpoint without the twin critic of agent 1";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("learner.twin_critic.1"), std::string::npos) << e.what();
  }
  // A maddpg file is refused by a matd3 learner at the meta's algo.
  MaddpgLearner maddpg = make_learner(small_config(PolicyKnowledge::inferred));
  CheckpointWriter maddpg_writer(CheckpointKind::learner_state);
  save_learner(maddpg, maddpg_writer);
  try {
    load_learner(target, CheckpointReader(maddpg_writer.bytes(), "maddpg.ckpt",
                                          CheckpointKind::learner_state));
    FAIL() << "loaded a maddpg checkpoint into a matd3 learner";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("algo"), std::string::npos) << e.what();
  }
}

TEST(LearnerCheckpoint, WholeFileHelpersRoundTripLearnerAndReplay) {
  const MaddpgConfig c = small_config(PolicyKnowledge::inferred);
  Trainer a(c);
  for (int k = 0; k < 3; ++k) a.iterate();
  const std::filesystem::path path = temp_path("whole");
  save_checkpoint(path, a.learner, a.buffer);
  Trainer b(c);
  load_checkpoint(path, b.learner, b.buffer);
  std::filesystem::remove(path);
  EXPECT_TRUE(testing::same_bits(testing::all_weights(a.learner), testing::all_weights(b.learner)));
  EXPECT_EQ(b.learner.update_count, 3);
  EXPECT_EQ(b.buffer.size(), a.buffer.size());
  EXPECT_EQ(b.buffer.cursor(), a.buffer.cursor());
  EXPECT_THROW(load_checkpoint(path, b.learner, b.buffer), CheckpointError);  // gone
}

TEST(LearnerCheckpoint, RejectsAMismatchedConfigNamingTheKey) {
  const MaddpgConfig c = small_config(PolicyKnowledge::known);
  const MaddpgLearner learner = make_learner(c);
  CheckpointWriter writer(CheckpointKind::learner_state);
  save_learner(learner, writer);
  const std::vector<std::byte> bytes = writer.bytes();

  MaddpgConfig other = c;
  other.actor_hidden = {16, 8};
  MaddpgLearner wrong = make_learner(other);
  try {
    load_learner(wrong, CheckpointReader(bytes, "mem.ckpt", CheckpointKind::learner_state));
    FAIL() << "loaded a checkpoint of another shape";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("actor_hidden"), std::string::npos) << e.what();
  }
  MaddpgConfig inferred = c;
  inferred.policy_knowledge = PolicyKnowledge::inferred;
  MaddpgLearner wrong_mode = make_learner(inferred);
  try {
    load_learner(wrong_mode, CheckpointReader(bytes, "mem.ckpt", CheckpointKind::learner_state));
    FAIL() << "loaded a known-mode checkpoint into an inferred learner";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("policy_knowledge"), std::string::npos) << e.what();
  }
}

TEST(LearnerCheckpoint, ATruncatedSectionIsRejected) {
  const MaddpgConfig c = small_config(PolicyKnowledge::known);
  const MaddpgLearner learner = make_learner(c);
  CheckpointWriter writer(CheckpointKind::learner_state);
  save_learner(learner, writer);
  std::vector<std::byte> bytes = writer.bytes();
  bytes.resize(bytes.size() - 7);
  MaddpgLearner target = make_learner(c);
  EXPECT_THROW(
      load_learner(target, CheckpointReader(bytes, "cut.ckpt", CheckpointKind::learner_state)),
      CheckpointError);
}

TEST(ActorExportOfLearner, RoundTripsAndMatchesAct) {
  const MaddpgConfig c = small_config(PolicyKnowledge::known);
  MaddpgLearner learner = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  const testing::OwnedMinibatch mb = testing::random_minibatch(c, 4);
  for (int k = 0; k < 5; ++k) update(learner, ex, mb.view());
  ActorExport exported = export_actors(learner);
  exported.observation_layout = "test layout";
  validate(exported);
  ASSERT_EQ(exported.num_robots, c.num_agents);
  const std::vector<std::byte> bytes = actor_export_bytes(exported);
  const std::filesystem::path path = temp_path("export");
  save_actor_export(path, exported);
  const ActorExport loaded = load_actor_export(path);
  std::filesystem::remove(path);
  ASSERT_EQ(loaded.params, exported.params);

  // One formation: the robot's batch-1 policy against act() without noise.
  std::vector<float> obs(static_cast<std::size_t>(c.num_agents * c.obs_dim));
  for (std::size_t k = 0; k < obs.size(); ++k) obs[k] = 0.1F * static_cast<float>(k) - 0.3F;
  std::vector<float> actions(static_cast<std::size_t>(c.num_agents * c.act_dim));
  act(learner, ex, obs.data(), 1, 0, false, actions.data());
  for (int i = 0; i < c.num_agents; ++i) {
    ActorPolicy policy(loaded, i);
    std::vector<float> a(2);
    policy.act(
        std::span<const float>(obs.data() + i * c.obs_dim, static_cast<std::size_t>(c.obs_dim)), a);
    EXPECT_EQ(a[0], actions[static_cast<std::size_t>(i * 2)]);
    EXPECT_EQ(a[1], actions[static_cast<std::size_t>(i * 2 + 1)]);
  }
}

TEST(ActorExportOfLearner, TargetExportHoldsThePolyakAveragedActors) {
  const MaddpgConfig c = small_config(PolicyKnowledge::known);
  MaddpgLearner learner = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  const testing::OwnedMinibatch mb = testing::random_minibatch(c, 4);
  for (int k = 0; k < 5; ++k) update(learner, ex, mb.view());
  const ActorExport online = export_actors(learner, ExportWeights::online);
  const ActorExport target = export_actors(learner, ExportWeights::target);
  for (int i = 0; i < c.num_agents; ++i) {
    const auto& nets = learner.agents[static_cast<std::size_t>(i)].actor;
    EXPECT_EQ(online.params[static_cast<std::size_t>(i)], nets.params);
    EXPECT_EQ(target.params[static_cast<std::size_t>(i)], nets.target);
    // After updates with tau < 1 the average lags the online weights.
    EXPECT_NE(target.params[static_cast<std::size_t>(i)],
              online.params[static_cast<std::size_t>(i)]);
  }
  EXPECT_EQ(export_actors(learner).params, online.params);  // the default stays the online actors
}

}  // namespace
}  // namespace formation::maddpg
