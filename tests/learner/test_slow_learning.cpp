// A fixed-seed learning test on a task written here: two point robots with single-integrator
// dynamics p' = p + dt a, each rewarded -||g_i - p_i|| for reaching its own fixed goal. Every
// mode must bring the robots close to their goals; one fixed seed, no retry.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "formation/core/rng.h"
#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/replay.h"

namespace formation::maddpg {
namespace {

constexpr int kAgents = 2;
constexpr int kObs = 4;  // goal - position (2), other robot - position (2)
constexpr float kDt = 0.2F;
constexpr int kHorizon = 30;
constexpr float kGoal[kAgents][2] = {{1.0F, 0.5F}, {-0.5F, -1.0F}};

struct PointRobots {
  int formations;
  std::vector<float> x, y;  // [agent * formations + k]
  std::vector<int> step;

  PointRobots(int b) : formations(b), x(kAgents * b), y(kAgents * b), step(b, 0) {}

  void reset(int k, rng::Lane& lane) {
    for (int i = 0; i < kAgents; ++i) {
      x[i * formations + k] = lane.next_uniform(-2.0F, 2.0F);
      y[i * formations + k] = lane.next_uniform(-2.0F, 2.0F);
    }
    step[k] = 0;
  }
  void observe(float* obs) const {
    for (int i = 0; i < kAgents; ++i) {
      const int j = 1 - i;
      for (int k = 0; k < formations; ++k) {
        const float px = x[i * formations + k], py = y[i * formations + k];
        obs[(i * kObs + 0) * formations + k] = kGoal[i][0] - px;
        obs[(i * kObs + 1) * formations + k] = kGoal[i][1] - py;
        obs[(i * kObs + 2) * formations + k] = x[j * formations + k] - px;
        obs[(i * kObs + 3) * formations + k] = y[j * formations + k] - py;
      }
    }
  }
  double distance(int i, int k) const {
    const double dx = static_cast<double>(kGoal[i][0] - x[i * formations + k]);
    const double dy = static_cast<double>(kGoal[i][1] - y[i * formations + k]);
    return std::sqrt(dx * dx + dy * dy);
  }
  void apply(const float* act, float* rew) {
    for (int i = 0; i < kAgents; ++i) {
      for (int k = 0; k < formations; ++k) {
        x[i * formations + k] += kDt * act[(i * 2 + 0) * formations + k];
        y[i * formations + k] += kDt * act[(i * 2 + 1) * formations + k];
        rew[i * formations + k] = -static_cast<float>(distance(i, k));
      }
    }
  }
};

// Mean final distance to the goals of the deterministic policy on 100 fresh starts.
double evaluate(MaddpgLearner& learner, const par::Executor& ex) {
  const int b = 100;
  PointRobots env(b);
  rng::Lane lane(123, rng::Stream::evaluation, 0);
  for (int k = 0; k < b; ++k) env.reset(k, lane);
  std::vector<float> obs(kAgents * kObs * b), act(kAgents * 2 * b), rew(kAgents * b);
  for (int t = 0; t < kHorizon; ++t) {
    env.observe(obs.data());
    maddpg::act(learner, ex, obs.data(), b, 0, false, act.data());
    env.apply(act.data(), rew.data());
  }
  double sum = 0.0;
  for (int i = 0; i < kAgents; ++i)
    for (int k = 0; k < b; ++k) sum += env.distance(i, k);
  return sum / (kAgents * b);
}

double train(Algo algo, PolicyKnowledge mode) {
  MaddpgConfig c;
  c.num_agents = kAgents;
  c.obs_dim = kObs;
  c.batch_size = 256;
  c.block_size = 128;
  c.lr_actor = 1e-3F;
  c.lr_critic = 1e-3F;
  c.lr_approx = 1e-3F;
  c.noise_std_initial = 0.5F;
  c.noise_std_final = 0.1F;
  c.noise_decay_steps = 600;
  c.algo = algo;
  c.policy_knowledge = mode;
  c.max_act_batch = 100;
  c.seed = 2024;
  MaddpgLearner learner = make_learner(c);
  par::Executor ex({1, par::Backend::openmp});
  const int b = 64;
  replay::ReplayBuffer buffer({kAgents, kObs, 2, 100000});
  replay::Minibatch minibatch(buffer.layout(), c.batch_size);
  std::vector<std::int64_t> indices(static_cast<std::size_t>(c.batch_size));
  PointRobots env(b);
  rng::Lane lane(c.seed, rng::Stream::initial_state, 0);
  for (int k = 0; k < b; ++k) env.reset(k, lane);
  std::vector<float> obs(kAgents * kObs * b), next(obs.size()), act(kAgents * 2 * b),
      rew(kAgents * b);
  const std::vector<std::uint8_t> terminal(b, 0);  // time limits bootstrap
  for (std::int64_t step = 0; step < 900; ++step) {
    env.observe(obs.data());
    maddpg::act(learner, ex, obs.data(), b, step, true, act.data());
    env.apply(act.data(), rew.data());
    env.observe(next.data());
    buffer.add_batch({obs, act, rew, next, terminal, b, {}});
    for (int k = 0; k < b; ++k) {
      if (++env.step[k] == kHorizon) env.reset(k, lane);
    }
    if (buffer.size() < 1024) continue;
    buffer.sample_indices(c.seed, static_cast<std::uint64_t>(learner.update_count), indices);
    buffer.gather(indices, ex, minibatch.view());
    update(learner, ex, minibatch_view(minibatch));
  }
  return evaluate(learner, ex);
}

// Standing still leaves the robots ~1.7 m from their goals on average.
constexpr double kThreshold = 0.1;

TEST(Learning, MaddpgKnownReachesTheGoals) {
  const double d = train(Algo::maddpg, PolicyKnowledge::known);
  RecordProperty("final_distance", std::to_string(d));
  EXPECT_LT(d, kThreshold);
}

TEST(Learning, MaddpgInferredReachesTheGoals) {
  const double d = train(Algo::maddpg, PolicyKnowledge::inferred);
  RecordProperty("final_distance", std::to_string(d));
  EXPECT_LT(d, kThreshold);
}

TEST(Learning, DdpgReachesTheGoals) {
  const double d = train(Algo::ddpg, PolicyKnowledge::known);
  RecordProperty("final_distance", std::to_string(d));
  EXPECT_LT(d, kThreshold);
}

// Half the actor steps of the others (policy-delay 2) in the same 900 env steps.
TEST(Learning, Matd3KnownReachesTheGoals) {
  const double d = train(Algo::matd3, PolicyKnowledge::known);
  RecordProperty("final_distance", std::to_string(d));
  EXPECT_LT(d, kThreshold);
}

}  // namespace
}  // namespace formation::maddpg
