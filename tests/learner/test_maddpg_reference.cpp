// One MADDPG update against an independent naive double re-implementation: the critic loss
// (eq. 11-12, eq. 13 in inferred mode, local critics for ddpg; matd3: both critics on the target
// of the smaller target critic, with smoothed next actions), the actor loss (eq. 10) through
// the updated critic, the approximation loss, their gradients by finite differences in double,
// the Adam step computed by hand, and Polyak targets (matd3: actor and targets only on a delay
// update).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <vector>

#include "formation/lib/maddpg/maddpg.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

using testing::naive_forward;
using testing::to_double;

MaddpgConfig tiny_config(Algo algo, PolicyKnowledge mode) {
  MaddpgConfig c;
  c.num_agents = 3;
  c.obs_dim = 3;
  c.act_dim = 2;
  c.action_scale = 0.7F;
  c.actor_hidden = {5};
  c.critic_hidden = {6, 4};
  c.approx_hidden = {4};
  c.lr_actor = 0.01F;
  c.lr_critic = 0.02F;
  c.lr_approx = 0.03F;
  c.gamma = 0.9F;
  c.tau = 0.1F;
  c.batch_size = 10;
  c.block_size = 4;    // blocks of 4, 4, 2 rows
  c.grad_clip = 0.0F;  // clipping off so last_gradient is the raw gradient
  c.algo = algo;
  c.policy_knowledge = mode;
  c.entropy_lambda = 0.01F;
  c.approx_std_min = 0.05F;
  c.approx_std_max = 1.5F;
  c.seed = 4;  // every network, twin critics too, with enough live ReLUs for the Adam check
  return c;
}

// Central finite differences in double of f at p.
std::vector<double> finite_difference(const std::function<double(const std::vector<double>&)>& f,
                                      std::vector<double> p) {
  std::vector<double> g(p.size());
  const double h = 1e-6;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double keep = p[k];
    p[k] = keep + h;
    const double up = f(p);
    p[k] = keep - h;
    const double down = f(p);
    p[k] = keep;
    g[k] = (up - down) / (2 * h);
  }
  return g;
}

void expect_gradient_near(std::span<const float> got, const std::vector<double>& want,
                          const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t k = 0; k < want.size(); ++k) {
    ASSERT_NEAR(static_cast<double>(got[k]), want[k], 1e-5 + 1e-3 * std::abs(want[k]))
        << what << " parameter " << k;
  }
}

// Adam's first step from zero moments: p - lr * g / (|g| + eps) (bias correction cancels). With
// `enough_compared`, a third of the parameters must have a gradient well away from zero.
void expect_first_adam_step(const std::vector<double>& before, const std::vector<double>& grad,
                            const std::vector<float>& after, double lr, const char* what,
                            bool enough_compared = true) {
  double largest = 0.0;
  for (double g : grad) largest = std::max(largest, std::abs(g));
  std::size_t compared = 0;
  for (std::size_t k = 0; k < before.size(); ++k) {
    // The step is lr*sign(g): undefined to compare where float and double may disagree on
    // the sign of a gradient that is zero up to rounding.
    if (std::abs(grad[k]) < 1e-4 * largest) continue;
    const double want = before[k] - lr * grad[k] / (std::abs(grad[k]) + 1e-8);
    ASSERT_NEAR(static_cast<double>(after[k]), want, 1e-6) << what << " parameter " << k;
    ++compared;
  }
  if (enough_compared) {
    EXPECT_GE(3 * compared, before.size()) << what << ": too few well-conditioned parameters ("
                                           << compared << " of " << before.size() << ")";
  }
}

struct Sample {
  std::vector<double> obs_all, act_all, next_obs_all;  // per agent blocks
};

// The first update of a learner of config c against the reference. Fresh critics end in a +-3e-3
// layer, so y is almost the reward alone; with rewards_zero y = gamma Q'(x', a') and a wrong next
// action (say, without matd3's smoothing) changes the gradients beyond the tolerance.
void expect_first_update_matches_reference(const MaddpgConfig& c, bool rewards_zero = false) {
  const Algo algo = c.algo;
  const PolicyKnowledge mode = c.policy_knowledge;
  MaddpgLearner learner = make_learner(c);
  const MaddpgLearner before = make_learner(c);  // the same seed: the same initial weights
  testing::OwnedMinibatch mb = testing::random_minibatch(c, 1);
  if (rewards_zero) std::fill(mb.reward.begin(), mb.reward.end(), 0.0F);
  // Some actions on the action box's bound, where act() clamps: the approximations' censored
  // samples (approx_censored).
  for (int j = 0; j < c.num_agents; ++j) {
    for (int k = 0; k < c.batch_size; k += 3) {
      const int e = (k / 3) % c.act_dim;
      mb.act[static_cast<std::size_t>((j * c.act_dim + e) * c.batch_size + k)] =
          (k / 3) % 2 == 0 ? c.action_scale : -c.action_scale;
    }
  }
  par::Executor ex({2, par::Backend::openmp});
  const UpdateMetrics metrics = update(learner, ex, mb.view());

  const int na = c.num_agents, od = c.obs_dim, ad = c.act_dim, nbatch = c.batch_size;
  const double scale = c.action_scale;
  const double std_min = c.approx_std_min, std_max = c.approx_std_max;
  const double lambda = c.entropy_lambda, gamma = c.gamma;
  const auto at = [](const std::vector<float>& v, int k) {
    return static_cast<double>(v[static_cast<std::size_t>(k)]);
  };
  const bool inferred = mode == PolicyKnowledge::inferred;
  const bool central = algo != Algo::ddpg;
  const bool twin = algo == Algo::matd3;
  const bool actor_step = !twin || c.policy_delay == 1;  // the first update, update_count 0
  const double clip = static_cast<double>(c.target_noise_clip) * scale;
  const auto obs = [&](const std::vector<float>& src, int j, int k) {
    std::vector<double> o(static_cast<std::size_t>(od));
    for (int f = 0; f < od; ++f) o[f] = src[static_cast<std::size_t>((j * od + f) * nbatch + k)];
    return o;
  };
  const auto stored_act = [&](int j, int k) {
    std::vector<double> a(static_cast<std::size_t>(ad));
    for (int e = 0; e < ad; ++e) a[e] = mb.act[static_cast<std::size_t>((j * ad + e) * nbatch + k)];
    return a;
  };
  // Every agent's stored observation and action of sample k.
  const auto stored_sample = [&](int k, std::vector<std::vector<double>>& o,
                                 std::vector<std::vector<double>>& a) {
    o.assign(static_cast<std::size_t>(na), {});
    a.assign(static_cast<std::size_t>(na), {});
    for (int j = 0; j < na; ++j) {
      o[j] = obs(mb.obs, j, k);
      a[j] = stored_act(j, k);
    }
  };
  // Critic input of agent i from per-agent observations and actions.
  const auto critic_input = [&](int i, const std::vector<std::vector<double>>& o,
                                const std::vector<std::vector<double>>& a) {
    std::vector<double> x;
    if (central) {
      for (int j = 0; j < na; ++j) x.insert(x.end(), o[j].begin(), o[j].end());
      for (int j = 0; j < na; ++j) x.insert(x.end(), a[j].begin(), a[j].end());
    } else {
      x = o[i];
      x.insert(x.end(), a[i].begin(), a[i].end());
    }
    return x;
  };
  // An actor's or approximation's action from its tanh outputs.
  const auto squash = [&](std::vector<double> t, int count) {
    t.resize(static_cast<std::size_t>(count));
    for (double& v : t) v = scale * v;
    return t;
  };

  double critic_loss_sum = 0.0;
  double actor_loss_sum = 0.0;
  for (int i = 0; i < na; ++i) {
    const AgentNets& old_nets = before.agents[i];
    const AgentNets& new_nets = learner.agents[i];

    // ---- approximation step (inferred) ----
    if (inferred) {
      for (int j = 0; j < na; ++j) {
        if (j == i) continue;
        const TrainedNet& ap = old_nets.approx[j];
        const auto loss = [&](const std::vector<double>& p) {
          double l = 0.0;
          for (int k = 0; k < nbatch; ++k) {
            const std::vector<double> t = naive_forward(ap.shape, p, obs(mb.obs, j, k));
            const std::vector<double> a = stored_act(j, k);
            for (int e = 0; e < ad; ++e) {
              const double mean = scale * t[e];
              const double sigma = std_min + 0.5 * (std_max - std_min) * (t[ad + e] + 1.0);
              if (std::abs(a[e]) >= scale) {
                // -log P(beyond the bound): the normal tail from the bound's side.
                const double z = (scale - (a[e] > 0 ? mean : -mean)) / sigma;
                l += -std::log(0.5 * std::erfc(z / std::sqrt(2.0))) - lambda * std::log(sigma);
                continue;
              }
              const double u = (a[e] - mean) / sigma;
              l += 0.5 * u * u + (1.0 - lambda) * std::log(sigma);
            }
          }
          return l / nbatch;
        };
        const std::vector<double> g = finite_difference(loss, to_double(ap.params));
        expect_gradient_near(last_gradient(learner, i, NetRole::approx, j), g, "approx");
        expect_first_adam_step(to_double(ap.params), g, new_nets.approx[j].params,
                               static_cast<double>(c.lr_approx), "approx params");
      }
    }

    // ---- critic ----
    std::vector<double> y(static_cast<std::size_t>(nbatch));
    for (int k = 0; k < nbatch; ++k) {
      std::vector<std::vector<double>> o_next(na), a_next(na);
      for (int j = 0; j < na; ++j) {
        o_next[j] = obs(mb.next_obs, j, k);
        if (inferred && j != i) {
          a_next[j] = squash(naive_forward(old_nets.approx[j].shape,
                                           to_double(old_nets.approx[j].target), o_next[j]),
                             ad);
        } else {
          const TrainedNet& actor = before.agents[j].actor;
          a_next[j] = squash(naive_forward(actor.shape, to_double(actor.target), o_next[j]), ad);
        }
        if (twin && c.target_noise_std > 0.0F) {
          std::vector<float> noise(static_cast<std::size_t>(ad));
          target_smoothing_noise(c, 0, j, k, noise);
          for (int e = 0; e < ad; ++e) {
            ASSERT_LE(std::abs(static_cast<double>(noise[e])), clip + 1e-7);
            a_next[j][e] = std::clamp(a_next[j][e] + static_cast<double>(noise[e]), -scale, scale);
          }
        }
      }
      double q_next = naive_forward(old_nets.critic.shape, to_double(old_nets.critic.target),
                                    critic_input(i, o_next, a_next))[0];
      if (twin) {
        q_next = std::min(q_next, naive_forward(old_nets.twin_critic.shape,
                                                to_double(old_nets.twin_critic.target),
                                                critic_input(i, o_next, a_next))[0]);
      }
      y[k] = at(mb.reward, i * nbatch + k) + gamma * (1.0 - at(mb.terminal, k)) * q_next;
    }
    // Both critics of matd3 fit the same y.
    const auto critic_loss = [&](const std::vector<double>& p) {
      double l = 0.0;
      for (int k = 0; k < nbatch; ++k) {
        std::vector<std::vector<double>> o, a;
        stored_sample(k, o, a);
        const double d = naive_forward(old_nets.critic.shape, p, critic_input(i, o, a))[0] - y[k];
        l += d * d;
      }
      return l / nbatch;
    };
    const auto expect_critic = [&](const TrainedNet& old_net, const TrainedNet& new_net,
                                   NetRole role, const char* what) {
      critic_loss_sum += critic_loss(to_double(old_net.params)) / (twin ? 2.0 : 1.0);
      const std::vector<double> gc = finite_difference(critic_loss, to_double(old_net.params));
      expect_gradient_near(last_gradient(learner, i, role), gc, what);
      // Without rewards most of the critics' gradient is in the last layer.
      expect_first_adam_step(to_double(old_net.params), gc, new_net.params,
                             static_cast<double>(c.lr_critic), what, !rewards_zero);
      // Polyak of the critic targets, for matd3 on the delay updates only.
      for (std::size_t k = 0; k < new_net.target.size(); ++k) {
        const double want = actor_step ? 0.9 * at(old_net.target, static_cast<int>(k)) +
                                             0.1 * at(new_net.params, static_cast<int>(k))
                                       : at(old_net.target, static_cast<int>(k));
        ASSERT_NEAR(at(new_net.target, static_cast<int>(k)), want, 1e-7) << what << " target";
      }
    };
    expect_critic(old_nets.critic, new_nets.critic, NetRole::critic, "critic");
    if (twin) {
      expect_critic(old_nets.twin_critic, new_nets.twin_critic, NetRole::twin_critic,
                    "twin critic");
    }
    if (!actor_step) {
      // Nothing of the actor moves.
      EXPECT_EQ(new_nets.actor.params, old_nets.actor.params);
      EXPECT_EQ(new_nets.actor.target, old_nets.actor.target);
      EXPECT_EQ(new_nets.actor.adam.step, 0);
      continue;
    }

    // ---- actor, through the updated critic ----
    const std::vector<double> critic_now = to_double(new_nets.critic.params);
    // The smoothness term (smoothness_weight > 0) is in the gradient, not in the metric.
    const auto actor_loss = [&](const std::vector<double>& p, bool with_smoothness) {
      double l = 0.0;
      for (int k = 0; k < nbatch; ++k) {
        std::vector<std::vector<double>> o, a;
        stored_sample(k, o, a);
        a[i] = squash(naive_forward(old_nets.actor.shape, p, o[i]), ad);
        l -= naive_forward(old_nets.critic.shape, critic_now, critic_input(i, o, a))[0];
        if (with_smoothness && c.smoothness_weight > 0.0F) {
          std::vector<float> eps(static_cast<std::size_t>(od));
          smoothness_noise(c, 0, i, k, eps);
          std::vector<double> perturbed = o[i];
          for (int f = 0; f < od; ++f) perturbed[f] += static_cast<double>(eps[f]);
          const std::vector<double> a_perturbed =
              squash(naive_forward(old_nets.actor.shape, p, perturbed), ad);
          for (int e = 0; e < ad; ++e) {
            const double d = a[i][e] - a_perturbed[e];
            l += static_cast<double>(c.smoothness_weight) * d * d;
          }
        }
      }
      return l / nbatch;
    };
    actor_loss_sum += actor_loss(to_double(old_nets.actor.params), false);
    const std::vector<double> ga = finite_difference(
        [&](const std::vector<double>& p) { return actor_loss(p, true); },
        to_double(old_nets.actor.params));
    expect_gradient_near(last_gradient(learner, i, NetRole::actor), ga, "actor");
    expect_first_adam_step(to_double(old_nets.actor.params), ga, new_nets.actor.params,
                           static_cast<double>(c.lr_actor), "actor params");

    // ---- Polyak of the actor target ----
    for (std::size_t k = 0; k < new_nets.actor.target.size(); ++k) {
      ASSERT_NEAR(at(new_nets.actor.target, static_cast<int>(k)),
                  0.9 * at(old_nets.actor.target, static_cast<int>(k)) +
                      0.1 * at(new_nets.actor.params, static_cast<int>(k)),
                  1e-7);
    }
  }
  EXPECT_NEAR(metrics.critic_loss, critic_loss_sum / na, 1e-5 * (1.0 + critic_loss_sum / na));
  if (actor_step) {
    EXPECT_NEAR(metrics.actor_loss, actor_loss_sum / na, 1e-5 * (1.0 + std::abs(actor_loss_sum)));
  } else {
    EXPECT_EQ(metrics.actor_loss, 0.0);  // no actor step yet
  }
  EXPECT_EQ(learner.update_count, 1);
}

class ReferenceUpdate : public ::testing::TestWithParam<testing::Mode> {};

// matd3 with the default policy_delay 2: the first update steps the critics only.
TEST_P(ReferenceUpdate, MatchesNaiveDoubleReimplementation) {
  expect_first_update_matches_reference(tiny_config(GetParam().first, GetParam().second));
}

// matd3's first update with an actor step, on blocks of 4, 4, 2 and of 3, 3, 3, 1 rows: the
// smoothing noise of a sample (and so the target) does not depend on the block it falls in.
class Matd3ReferenceUpdate : public ::testing::TestWithParam<testing::Mode> {};

TEST_P(Matd3ReferenceUpdate, WithAnActorStepMatchesForEveryBlockSize) {
  for (int block : {4, 3, 10}) {
    MaddpgConfig c = tiny_config(GetParam().first, GetParam().second);
    c.policy_delay = 1;
    c.block_size = block;
    c.target_noise_std = 0.4F;  // clip 0.5 * 0.7: some draws are clipped
    SCOPED_TRACE("block " + std::to_string(block));
    expect_first_update_matches_reference(c, /*rewards_zero=*/true);
  }
}

// The actors' smoothness term, on blocks of 4, 4, 2 and of 3, 3, 3, 1 rows and one block: the
// perturbation of a sample does not depend on the block it falls in.
class SmoothnessReferenceUpdate : public ::testing::TestWithParam<testing::Mode> {};

TEST_P(SmoothnessReferenceUpdate, MatchesForEveryBlockSize) {
  for (int block : {4, 3, 10}) {
    MaddpgConfig c = tiny_config(GetParam().first, GetParam().second);
    c.policy_delay = 1;
    c.block_size = block;
    c.smoothness_weight = 0.5F;
    c.smoothness_std = 0.3F;
    SCOPED_TRACE("block " + std::to_string(block));
    expect_first_update_matches_reference(c);
  }
}

TEST(SmoothnessNoise, IsKeyedBySampleAgentAndUpdateWithTheConfiguredStd) {
  MaddpgConfig c = tiny_config(Algo::maddpg, PolicyKnowledge::known);
  c.obs_dim = 4096;
  c.smoothness_std = 0.25F;
  std::vector<float> a(4096), b(4096);
  smoothness_noise(c, 7, 1, 3, a);
  smoothness_noise(c, 7, 1, 3, b);
  EXPECT_EQ(a, b);
  double sum = 0.0, sq = 0.0;
  for (float v : a) {
    sum += static_cast<double>(v);
    sq += static_cast<double>(v) * static_cast<double>(v);
  }
  EXPECT_NEAR(sum / 4096, 0.0, 0.02);
  EXPECT_NEAR(std::sqrt(sq / 4096), 0.25, 0.02);
  for (const auto& [update, agent, row] : {std::array<int, 3>{8, 1, 3}, {7, 2, 3}, {7, 1, 4}}) {
    smoothness_noise(c, update, agent, row, b);
    EXPECT_NE(a, b) << update << " " << agent << " " << row;
    // No overlap with the next (update, agent) pair's counters: the last entries differ too.
    EXPECT_NE(a.back(), b.back());
  }
  std::vector<float> short_span(10);
  EXPECT_THROW(smoothness_noise(c, 0, 0, 0, short_span), std::invalid_argument);
}

// Per-entry scales multiply that entry's draw and change no other.
TEST(SmoothnessNoise, InputScalesMultiplyTheirEntriesOnly) {
  MaddpgConfig c = tiny_config(Algo::maddpg, PolicyKnowledge::known);
  c.smoothness_std = 0.25F;
  const auto od = static_cast<std::size_t>(c.obs_dim);
  std::vector<float> plain(od), scaled(od);
  smoothness_noise(c, 3, 0, 5, plain);
  c.smoothness_input_scale.assign(od, 1.0F);
  c.smoothness_input_scale[1] = 10.0F;
  c.smoothness_input_scale[od - 1] = 0.0F;
  c.validate();
  smoothness_noise(c, 3, 0, 5, scaled);
  for (std::size_t f = 0; f < od; ++f) {
    const float want = f == 1        ? (c.smoothness_std * 10.0F) * (plain[f] / c.smoothness_std)
                       : f == od - 1 ? 0.0F
                                     : plain[f];
    EXPECT_FLOAT_EQ(scaled[f], want) << f;
  }
  EXPECT_NE(scaled[1], plain[1]);
  c.smoothness_input_scale.pop_back();
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Modes, SmoothnessReferenceUpdate, testing::all_modes(),
                         testing::mode_name);
INSTANTIATE_TEST_SUITE_P(Modes, ReferenceUpdate, testing::all_modes(), testing::mode_name);
INSTANTIATE_TEST_SUITE_P(Modes, Matd3ReferenceUpdate, testing::matd3_modes(), testing::mode_name);

}  // namespace
}  // namespace formation::maddpg
