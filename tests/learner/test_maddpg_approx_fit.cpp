// Inferred mode at the trainer's sizes (4 agents, 12-d observations, 64 x 64 networks, batch
// 256, approx-lr 1e-3): the approximations mu_hat_j^i of frozen actors (actor-lr 0, so the
// modelled policy is fixed and known) fitted to act()'s clamped noisy actions converge to the
// actors. The actors sit near the action box's bound, as trained ones do, so with the
// exploration noise a third of the stored actions are clamped onto the bound: fitted as
// Gaussian samples those pull the mean inside (the bias that kept approx_distance high), fitted
// as censored samples (approx_censored) they do not.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "formation/core/mlp_inference.h"
#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

constexpr int kAgents = 4;
constexpr int kObs = 12;
constexpr float kNoise = 0.3F;  // the trainer's exploration std a third into its decay

MaddpgConfig trainer_sized_config(bool censored) {
  MaddpgConfig c;  // 64 x 64 actor, critic and approximation networks, block 128
  c.num_agents = kAgents;
  c.obs_dim = kObs;
  c.batch_size = 256;
  c.policy_knowledge = PolicyKnowledge::inferred;
  c.lr_actor = 0.0F;  // frozen: online and target actors keep their (known) weights
  c.lr_critic = 0.0F;
  c.lr_approx = 1e-3F;
  c.noise_std_initial = kNoise;
  c.noise_std_final = kNoise;
  c.approx_censored = censored;
  c.max_act_batch = c.batch_size;
  c.seed = 9;
  return c;
}

// A smooth policy near the bound: the initial actor with its last layer's weights x30 (outputs
// vary by about +-0.2 over the observations) and biases putting the mean actions at about
// (+0.9, -0.9).
void make_actors_near_the_bound(MaddpgLearner& learner) {
  for (AgentNets& a : learner.agents) {
    const MlpShape& shape = a.actor.shape;
    const auto last = static_cast<std::size_t>(param_offset(shape, shape.num_layers() - 1));
    for (std::size_t k = last; k < a.actor.params.size(); ++k) a.actor.params[k] *= 30.0F;
    const std::size_t bias = a.actor.params.size() - 2;
    a.actor.params[bias] = std::atanh(0.9F);
    a.actor.params[bias + 1] = -std::atanh(0.9F);
    a.actor.target = a.actor.params;
  }
}

// Observations in the env's ranges (docs/envs.md): p_i^d - h_i, heading cos/sin, last action,
// the other three robots' offsets.
void draw_observations(rng::Lane& lane, int rows, float* obs) {
  for (int a = 0; a < kAgents; ++a) {
    for (int k = 0; k < rows; ++k) {
      const auto at = [&](int f) -> float& { return obs[(a * kObs + f) * rows + k]; };
      at(0) = lane.next_uniform(-3.0F, 3.0F);
      at(1) = lane.next_uniform(-3.0F, 3.0F);
      const float heading =
          lane.next_uniform(-std::numbers::pi_v<float>, std::numbers::pi_v<float>);
      at(2) = std::cos(heading);
      at(3) = std::sin(heading);
      at(4) = lane.next_uniform(-1.0F, 1.0F);
      at(5) = lane.next_uniform(-1.0F, 1.0F);
      for (int f = 6; f < kObs; ++f) at(f) = lane.next_uniform(-4.0F, 4.0F);
    }
  }
}

struct Fit {
  double last_reported_distance = 0.0;  // update()'s approx_distance of the last update
  double clamped_fraction = 0.0;        // of the stored actions
};

// `updates` updates on fresh minibatches whose actions are act()'s (noise, clamped).
Fit fit(MaddpgLearner& learner, int updates) {
  const par::Executor ex({1, par::Backend::openmp});
  const int b = learner.config.batch_size;
  testing::OwnedMinibatch mb;
  mb.batch = b;
  mb.obs.assign(static_cast<std::size_t>(kAgents * kObs * b), 0.0F);
  mb.next_obs = mb.obs;
  mb.act.assign(static_cast<std::size_t>(kAgents * 2 * b), 0.0F);
  mb.reward.assign(static_cast<std::size_t>(kAgents * b), 0.0F);
  mb.terminal.assign(static_cast<std::size_t>(b), 0.0F);
  rng::Lane lane(3, rng::Stream::test, 0);
  Fit f;
  std::int64_t clamped = 0;
  for (int u = 0; u < updates; ++u) {
    draw_observations(lane, b, mb.obs.data());
    draw_observations(lane, b, mb.next_obs.data());
    act(learner, ex, mb.obs.data(), b, u, /*explore=*/true, mb.act.data());
    for (const float x : mb.act) clamped += std::abs(x) == learner.config.action_scale ? 1 : 0;
    f.last_reported_distance = update(learner, ex, mb.view()).approx_distance;
  }
  f.clamped_fraction = static_cast<double>(clamped) /
                       (static_cast<double>(updates) * static_cast<double>(mb.act.size()));
  return f;
}

struct Measured {
  double distance = 0.0;  // mean ||target mean of mu_hat_j^i(o_j) - target actor_j(o_j)||
  double std_dev = 0.0;   // mean std of the approximations
};

// Independently of update()'s metric: every pair (i, j != i) on fresh observations, through
// MlpInference (the robots' forward), with the targets (the weights the critic targets read).
Measured measure(const MaddpgLearner& learner) {
  const MaddpgConfig& c = learner.config;
  const int rows = 1000;
  std::vector<float> obs(static_cast<std::size_t>(kAgents * kObs * rows));
  rng::Lane lane(4, rng::Stream::test, 0);
  draw_observations(lane, rows, obs.data());
  Measured m;
  int pairs = 0;
  for (int j = 0; j < kAgents; ++j) {
    const Eigen::Map<const Eigen::MatrixXf> x(
        obs.data() + static_cast<std::ptrdiff_t>(j) * kObs * rows, rows, kObs);
    const TrainedNet& actor = learner.agents[static_cast<std::size_t>(j)].actor;
    MlpInference actor_net(actor.shape, actor.target, rows);
    const Eigen::MatrixXf actions = c.action_scale * actor_net.forward(x);
    for (int i = 0; i < kAgents; ++i) {
      if (i == j) continue;
      const TrainedNet& approx =
          learner.agents[static_cast<std::size_t>(i)].approx[static_cast<std::size_t>(j)];
      MlpInference approx_net(approx.shape, approx.target, rows);
      const Eigen::MatrixXf head = approx_net.forward(x);
      for (int k = 0; k < rows; ++k) {
        double sq = 0.0;
        for (int e = 0; e < 2; ++e) {
          const double diff = static_cast<double>(c.action_scale * head(k, e) - actions(k, e));
          sq += diff * diff;
          m.std_dev += static_cast<double>(c.approx_std_min) +
                       0.5 * static_cast<double>(c.approx_std_max - c.approx_std_min) *
                           (static_cast<double>(head(k, 2 + e)) + 1.0);
        }
        m.distance += std::sqrt(sq);
      }
      ++pairs;
    }
  }
  m.distance /= static_cast<double>(pairs * rows);
  m.std_dev /= static_cast<double>(2 * pairs * rows);
  return m;
}

TEST(ApproximationFit, ConvergesToFrozenActorsNearTheBoundFromClampedActions) {
  MaddpgLearner learner = make_learner(trainer_sized_config(/*censored=*/true));
  make_actors_near_the_bound(learner);
  EXPECT_GT(measure(learner).distance, 1.0);  // the untrained approximations' means are ~0
  const Fit f = fit(learner, 1000);
  EXPECT_GT(f.clamped_fraction, 0.3);  // the case under test: many actions on the bound
  EXPECT_LT(f.last_reported_distance, 0.05);
  const Measured m = measure(learner);
  EXPECT_LT(m.distance, 0.05);
  EXPECT_NEAR(m.std_dev, kNoise, 0.05);  // the noise behind the clamp, not the clamped spread
}

// The same data fitted as plain Gaussian samples: the clamped actions pull the means inside the
// box by about 0.1 and no number of updates removes that (it is the estimator's bias, not a
// slow fit: 0.12 after 500 updates, 0.11 after 1500). With censoring it is what makes the test
// above pass.
TEST(ApproximationFit, ClampedActionsAsGaussianSamplesBiasTheMean) {
  MaddpgLearner learner = make_learner(trainer_sized_config(/*censored=*/false));
  make_actors_near_the_bound(learner);
  fit(learner, 500);
  EXPECT_GT(measure(learner).distance, 0.08);
}

}  // namespace
}  // namespace formation::maddpg
