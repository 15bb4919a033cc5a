// Helpers shared by the learner tests: the learner modes to run, random minibatches and a naive
// double MLP that shares no code with formation::nn.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "formation/core/mlp_shape.h"
#include "formation/core/rng.h"
#include "formation/lib/maddpg/maddpg.h"

namespace formation::maddpg::testing {

// One learner mode: the algorithm and how each agent knows the others' policies.
using Mode = std::pair<Algo, PolicyKnowledge>;

// The five modes the parameterised learner tests run (ddpg ignores the policy knowledge).
inline auto all_modes() {
  return ::testing::Values(
      Mode{Algo::maddpg, PolicyKnowledge::known}, Mode{Algo::maddpg, PolicyKnowledge::inferred},
      Mode{Algo::ddpg, PolicyKnowledge::known}, Mode{Algo::matd3, PolicyKnowledge::known},
      Mode{Algo::matd3, PolicyKnowledge::inferred});
}

// The matd3 modes, for its own tests.
inline auto matd3_modes() {
  return ::testing::Values(Mode{Algo::matd3, PolicyKnowledge::known},
                           Mode{Algo::matd3, PolicyKnowledge::inferred});
}

// Test-name suffix of a mode, e.g. "maddpg_inferred".
inline std::string mode_name(const ::testing::TestParamInfo<Mode>& info) {
  return std::string(to_string(info.param.first)) + "_" + std::string(to_string(info.param.second));
}

// The small three-agent learner of the determinism tests (single process and ranks): batch 200
// cut into blocks of block_size rows, so the block count is the test's choice.
inline MaddpgConfig three_agent_config(Algo algo, PolicyKnowledge mode, int block_size) {
  MaddpgConfig c;
  c.num_agents = 3;
  c.obs_dim = 5;
  c.actor_hidden = {16, 16};
  c.critic_hidden = {16, 16};
  c.approx_hidden = {16};
  c.batch_size = 200;
  c.block_size = block_size;
  c.algo = algo;
  c.policy_knowledge = mode;
  c.max_act_batch = 100;
  c.seed = 21;
  // The matd3 modes also run the actors' smoothness term, so every test of threads, backends,
  // ranks and instruction sets covers its pass.
  if (algo == Algo::matd3) c.smoothness_weight = 0.3F;
  return c;
}

// An owning SoA minibatch (ld = batch).
struct OwnedMinibatch {
  int batch = 0;
  std::vector<float> obs, act, reward, next_obs, terminal;
  MinibatchView view() const {
    return {batch, batch, obs.data(), act.data(), reward.data(), next_obs.data(), terminal.data()};
  }
};

inline OwnedMinibatch random_minibatch(const MaddpgConfig& c, std::uint32_t index) {
  rng::Lane lane(77, rng::Stream::test, index);
  OwnedMinibatch m;
  m.batch = c.batch_size;
  const auto b = static_cast<std::size_t>(c.batch_size);
  const auto na = static_cast<std::size_t>(c.num_agents);
  m.obs.assign(na * static_cast<std::size_t>(c.obs_dim) * b, 0.0F);
  m.next_obs.assign(m.obs.size(), 0.0F);
  m.act.assign(na * static_cast<std::size_t>(c.act_dim) * b, 0.0F);
  m.reward.assign(na * b, 0.0F);
  m.terminal.assign(b, 0.0F);
  for (auto& x : m.obs) x = lane.next_normal();
  for (auto& x : m.next_obs) x = lane.next_normal();
  for (auto& x : m.act) x = lane.next_uniform(-c.action_scale, c.action_scale);
  for (auto& x : m.reward) x = lane.next_normal();
  for (auto& x : m.terminal) x = lane.next_uniform01() < 0.2F ? 1.0F : 0.0F;
  return m;
}

inline std::vector<double> to_double(const std::vector<float>& v) { return {v.begin(), v.end()}; }

// act(x W + b) layer by layer with plain loops.
inline std::vector<double> naive_forward(const MlpShape& s, const std::vector<double>& p,
                                         std::vector<double> x) {
  for (int l = 0; l < s.num_layers(); ++l) {
    const int in = s.sizes[static_cast<std::size_t>(l)];
    const int out = s.sizes[static_cast<std::size_t>(l) + 1];
    const double* w = p.data() + param_offset(s, l);
    const double* b = w + static_cast<std::ptrdiff_t>(in) * out;
    std::vector<double> y(static_cast<std::size_t>(out));
    for (int o = 0; o < out; ++o) {
      double z = b[o];
      for (int i = 0; i < in; ++i) z += x[static_cast<std::size_t>(i)] * w[i + o * in];
      switch (s.activations[static_cast<std::size_t>(l)]) {
        case Activation::linear:
          break;
        case Activation::relu:
          z = z > 0.0 ? z : 0.0;
          break;
        case Activation::tanh:
          z = std::tanh(z);
          break;
      }
      y[static_cast<std::size_t>(o)] = z;
    }
    x = std::move(y);
  }
  return x;
}

inline bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// Every parameter, target and Adam moment of the learner, concatenated.
inline std::vector<float> all_weights(const MaddpgLearner& l) {
  std::vector<float> out;
  const auto add = [&](const TrainedNet& n) {
    out.insert(out.end(), n.params.begin(), n.params.end());
    out.insert(out.end(), n.target.begin(), n.target.end());
    out.insert(out.end(), n.adam.m.begin(), n.adam.m.end());
    out.insert(out.end(), n.adam.v.begin(), n.adam.v.end());
  };
  for (const AgentNets& a : l.agents) {
    add(a.actor);
    add(a.critic);
    add(a.twin_critic);  // matd3 only, else empty
    for (const TrainedNet& n : a.approx) add(n);
  }
  return out;
}

}  // namespace formation::maddpg::testing
