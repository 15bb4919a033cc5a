// The learner and replay buffer the lib's checkpoint target loads into: the learner part of the
// tiny run (tiny_run.h), so that the tiny run's full checkpoints carry sections it reads.
// MATD3 with inferred policies: every kind of learner section (actors, critics, twin critics,
// approximations) is in its files.
#pragma once

#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/replay.h"

namespace formation::fuzz {

inline maddpg::MaddpgConfig tiny_learner_config() {
  maddpg::MaddpgConfig c;
  c.num_agents = 2;
  c.obs_dim = 8;  // envs' observation for 2 robots
  c.act_dim = 2;
  c.actor_hidden = {3};
  c.critic_hidden = {3};
  c.approx_hidden = {2};
  c.batch_size = 4;
  c.block_size = 4;
  c.n_step = 2;
  c.algo = maddpg::Algo::matd3;
  c.policy_knowledge = maddpg::PolicyKnowledge::inferred;
  c.approx_window = 4;
  c.max_act_batch = 2;
  c.seed = 5;
  return c;
}

inline replay::ReplayLayout tiny_replay_layout() {
  const maddpg::MaddpgConfig c = tiny_learner_config();
  return {c.num_agents, c.obs_dim, c.act_dim, 8};
}

}  // namespace formation::fuzz
