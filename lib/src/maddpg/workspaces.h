// The learner's preallocated buffers and the column layout of the critics' inputs. Private to
// lib/src/maddpg.
#pragma once

#include <cstdint>
#include <vector>

#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/nn/mlp.h"

namespace formation::maddpg {

// Column layout of agent i's critic input. maddpg: [o_1 .. o_N, a_1 .. a_N]; ddpg: [o_i, a_i].
struct CriticLayout {
  int num_agents;
  int obs_dim;
  int act_dim;
  bool centralized;

  int input_size() const {
    return centralized ? num_agents * (obs_dim + act_dim) : obs_dim + act_dim;
  }
  bool sees(int i, int j) const { return centralized || i == j; }
  // First column of agent j's observation / action in agent i's critic input (sees(i, j)).
  int obs_col(int i, int j) const {
    (void)i;
    return centralized ? j * obs_dim : 0;
  }
  int act_col(int i, int j) const {
    (void)i;
    return centralized ? num_agents * obs_dim + j * act_dim : obs_dim;
  }
};

CriticLayout critic_layout(const MaddpgConfig& config);

struct AgentWork {
  nn::Matrix<float> critic_in;              // batch x critic input: o, stored a
  nn::Matrix<float> critic_next_in;         // batch x critic input: o', target a'
  nn::Matrix<float> actor_critic_in;        // batch x critic input: o, a with a_i = mu_i(o_i)
  nn::Matrix<float> target_action;          // batch x act_dim: action_scale * target actor_i(o'_i)
  nn::Matrix<float> action_grad;            // batch x act_dim: dLoss/da_i in the actor update
  nn::MlpWorkspace<float> critic;           // critic update (with backward)
  nn::MlpWorkspace<float> target_critic;    // forward only
  nn::MlpWorkspace<float> actor;            // actor update (with backward)
  nn::MlpWorkspace<float> critic_of_actor;  // critic in the actor update (with backward)
  nn::MlpWorkspace<float> target_actor;     // forward only
  nn::MlpWorkspace<float> act;              // act(): max_act_batch rows, forward only
  std::vector<float> critic_grad;           // num_blocks x critic params, then row 0 = the sum
  std::vector<float> actor_grad;
  std::vector<double> critic_loss;  // per block
  std::vector<double> actor_loss;
  std::vector<double> distance;  // per block: sum over j != i of ||mu_hat_i^j - mu_i||
  double critic_norm = 0.0;
  double actor_norm = 0.0;
  // Inferred mode, indexed by the approximated agent j (entry i unused).
  std::vector<nn::MlpWorkspace<float>> approx;         // with backward
  std::vector<nn::MlpWorkspace<float>> target_approx;  // forward only
  std::vector<nn::Matrix<float>> approx_head;  // batch x 2*act_dim: tanh of mean and std heads
  std::vector<std::vector<float>> approx_grad;
  std::vector<std::vector<double>> approx_loss;  // per block
};

struct Workspaces {
  int batch = 0;
  int block = 0;
  std::int64_t num_blocks = 0;
  CriticLayout layout{};
  std::vector<AgentWork> agents;
  std::vector<std::pair<int, int>> approx_pairs;  // (i, j), j != i, inferred mode
};

}  // namespace formation::maddpg
