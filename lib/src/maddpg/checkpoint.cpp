// The learner's state in a learner_state checkpoint (formation/core/checkpoint_file.h).
#include <span>
#include <string>

#include "formation/lib/maddpg/maddpg.h"

namespace formation::maddpg {

namespace {

constexpr std::uint32_t learner_section_version = 1;
constexpr std::size_t max_stored_hidden_layers = 64;

// "learner.meta" after its version, which is read first so that a file of another version is
// named as such before its fields are parsed: the config fields that fix the sections' sizes,
// and the update counter.
struct LearnerMeta {
  std::int32_t num_agents = 0;
  std::int32_t obs_dim = 0;
  std::int32_t act_dim = 0;
  Algo algo = Algo::maddpg;
  PolicyKnowledge policy_knowledge = PolicyKnowledge::known;
  std::vector<int> actor_hidden;
  std::vector<int> critic_hidden;
  std::vector<int> approx_hidden;
  std::int64_t update_count = 0;
};

template <class Archive>
void serialize(Archive& ar, LearnerMeta& m) {
  ar(m.num_agents, m.obs_dim, m.act_dim, m.algo, m.policy_knowledge,
     bounded(m.actor_hidden, max_stored_hidden_layers, "actor_hidden"),
     bounded(m.critic_hidden, max_stored_hidden_layers, "critic_hidden"),
     bounded(m.approx_hidden, max_stored_hidden_layers, "approx_hidden"), m.update_count);
}

LearnerMeta learner_meta(const MaddpgLearner& learner) {
  const MaddpgConfig& c = learner.config;
  return {.num_agents = c.num_agents,
          .obs_dim = c.obs_dim,
          .act_dim = c.act_dim,
          .algo = c.algo,
          .policy_knowledge = c.policy_knowledge,
          .actor_hidden = c.actor_hidden,
          .critic_hidden = c.critic_hidden,
          .approx_hidden = c.approx_hidden,
          .update_count = learner.update_count};
}

// Weights and Adam moments take the bulk path (checkpoint_section.h): read with values_exact into
// the vectors the config has already sized.
void write_net(SectionWriter& out, const TrainedNet& net) {
  out.floats(net.params);
  out.floats(net.target);
  out.floats(net.adam.m);
  out.floats(net.adam.v);
  out.value(net.adam.step);
  out.value(net.adam.beta1_power);
  out.value(net.adam.beta2_power);
}

void read_net(SectionReader& in, TrainedNet& net, const std::string& name) {
  in.values_exact<float>(std::span<float>(net.params), name + ".params");
  in.values_exact<float>(std::span<float>(net.target), name + ".target");
  in.values_exact<float>(std::span<float>(net.adam.m), name + ".adam.m");
  in.values_exact<float>(std::span<float>(net.adam.v), name + ".adam.v");
  in.value(net.adam.step);
  in.value(net.adam.beta1_power);
  in.value(net.adam.beta2_power);
  if (net.adam.step < 0) in.fail(name + ".adam.step " + std::to_string(net.adam.step), ">= 0");
}

template <class T>
void expect_equal(SectionReader& in, const char* key, T stored, T ours) {
  if (stored != ours) {
    in.fail(std::string("learner config ") + key + " is " + std::to_string(stored),
            "this learner's " + std::to_string(ours));
  }
}

void expect_ints(SectionReader& in, const char* key, const std::vector<int>& stored,
                 const std::vector<int>& ours) {
  if (stored != ours) {
    in.fail(std::string("learner config ") + key + " differs", "this learner's layer sizes");
  }
}

std::string agent_section(int i) { return "learner.agent." + std::to_string(i); }
// matd3's twin critic of agent i, a section of its own: maddpg and ddpg files keep their bytes.
std::string twin_critic_section(int i) { return "learner.twin_critic." + std::to_string(i); }

}  // namespace

void save_learner(const MaddpgLearner& learner, CheckpointWriter& writer) {
  const MaddpgConfig& c = learner.config;
  writer.add_section("learner.meta", [&](SectionWriter& out) {
    out.value(learner_section_version);
    out.object(learner_meta(learner));
  });
  for (int i = 0; i < c.num_agents; ++i) {
    const AgentNets& nets = learner.agents[static_cast<std::size_t>(i)];
    writer.add_section(agent_section(i), [&](SectionWriter& out) {
      write_net(out, nets.actor);
      write_net(out, nets.critic);
      for (const TrainedNet& approx : nets.approx) {
        if (!approx.params.empty()) write_net(out, approx);
      }
    });
    if (c.algo == Algo::matd3) {
      writer.add_section(twin_critic_section(i),
                         [&](SectionWriter& out) { write_net(out, nets.twin_critic); });
    }
  }
}

void load_learner(MaddpgLearner& learner, const CheckpointReader& reader) {
  const MaddpgConfig& c = learner.config;
  std::int64_t update_count = 0;
  reader.read_section("learner.meta", [&](SectionReader& in) {
    const auto version = in.value<std::uint32_t>();
    if (version != learner_section_version) {
      in.fail("learner section version " + std::to_string(version),
              std::to_string(learner_section_version));
    }
    LearnerMeta stored;
    in.object(stored);
    const LearnerMeta ours = learner_meta(learner);
    expect_equal(in, "num_agents", stored.num_agents, ours.num_agents);
    expect_equal(in, "obs_dim", stored.obs_dim, ours.obs_dim);
    expect_equal(in, "act_dim", stored.act_dim, ours.act_dim);
    expect_equal<int>(in, "algo", static_cast<int>(stored.algo), static_cast<int>(ours.algo));
    expect_equal<int>(in, "policy_knowledge", static_cast<int>(stored.policy_knowledge),
                      static_cast<int>(ours.policy_knowledge));
    expect_ints(in, "actor_hidden", stored.actor_hidden, ours.actor_hidden);
    expect_ints(in, "critic_hidden", stored.critic_hidden, ours.critic_hidden);
    expect_ints(in, "approx_hidden", stored.approx_hidden, ours.approx_hidden);
    update_count = stored.update_count;
    if (update_count < 0) in.fail("update_count " + std::to_string(update_count), ">= 0");
  });
  for (int i = 0; i < c.num_agents; ++i) {
    AgentNets& nets = learner.agents[static_cast<std::size_t>(i)];
    reader.read_section(agent_section(i), [&](SectionReader& in) {
      read_net(in, nets.actor, "actor");
      read_net(in, nets.critic, "critic");
      for (std::size_t j = 0; j < nets.approx.size(); ++j) {
        if (!nets.approx[j].params.empty())
          read_net(in, nets.approx[j], "approx." + std::to_string(j));
      }
    });
    // The meta's algo matched, so the twin sections are there exactly for matd3.
    const std::string twin_section = twin_critic_section(i);
    if (c.algo == Algo::matd3) {
      if (!reader.has_section(twin_section)) {
        reader.fail("no section " + twin_section, "the twin critics of a matd3 learner");
      }
      reader.read_section(
          twin_section, [&](SectionReader& in) { read_net(in, nets.twin_critic, "twin_critic"); });
    } else if (reader.has_section(twin_section)) {
      reader.fail(
          "section " + twin_section + " in a " + std::string(to_string(c.algo)) + " checkpoint",
          "twin critics only with algo matd3");
    }
  }
  learner.update_count = update_count;
}

void save_checkpoint(const std::filesystem::path& path, const MaddpgLearner& learner,
                     const replay::ReplayBuffer& buffer) {
  CheckpointWriter writer(CheckpointKind::learner_state);
  save_learner(learner, writer);
  buffer.save(writer);
  writer.write(path);
}

void load_checkpoint(const std::filesystem::path& path, MaddpgLearner& learner,
                     replay::ReplayBuffer& buffer) {
  const CheckpointReader reader(path, CheckpointKind::learner_state);
  load_learner(learner, reader);
  buffer.load(reader);
}

}  // namespace formation::maddpg
