// MADDPG (known or inferred policies), MATD3 and independent DDPG behind the loop's Learner
// interface.
// The minibatches are drawn here: uniformly from the whole buffer (with n-step returns when
// n-step > 1), and in the inferred mode with approx-window > 0 a second one from the newest
// transitions for the approximations.
#include "formation/envs/robot_model.h"
#include "formation/lib/maddpg/maddpg.h"
#include "formation/trainer/config.h"
#include "formation/trainer/learner.h"

namespace formation::trainer {
namespace {

// The approximations fit their own latest samples (inferred maddpg or matd3, approx-window > 0).
bool fits_latest_samples(const maddpg::MaddpgConfig& c) {
  return c.policy_knowledge == maddpg::PolicyKnowledge::inferred && c.algo != maddpg::Algo::ddpg &&
         c.approx_window > 0;
}

class MaddpgLearnerAdapter final : public Learner {
 public:
  MaddpgLearnerAdapter(const TrainConfig& c, const replay::ReplayLayout& layout)
      : learner_(maddpg::make_learner(learner_config(c), c.run.kernel_isa)),
        seed_(c.run.seed),
        n_step_{c.learner.n_step, c.learner.gamma, c.run.formations},
        export_weights_(c.run.export_actor),
        latest_(fits_latest_samples(c.learner)),
        minibatch_(layout, c.learner.batch_size),
        indices_(static_cast<std::size_t>(c.learner.batch_size)),
        approx_samples_(layout, latest_ ? c.learner.batch_size : 0),
        approx_indices_(static_cast<std::size_t>(latest_ ? c.learner.batch_size : 0)) {}

  void act(const par::Executor& executor, std::span<const float> observations, int num_instances,
           std::int64_t iteration, bool explore, std::span<float> actions) override {
    maddpg::act(learner_, executor, observations.data(), num_instances, iteration, explore,
                actions.data());
  }

  LearnerMetrics update(const par::Executor& executor, const replay::ReplayBuffer& replay,
                        std::int64_t update_index, const par::RankGroup* ranks) override {
    const auto counter = static_cast<std::uint64_t>(update_index);
    replay.sample_indices(seed_, counter, indices_);
    const bool n_step = n_step_.steps > 1;
    if (n_step) {
      replay.gather_n_step(indices_, n_step_, executor, minibatch_.view());
    } else {
      replay.gather(indices_, executor, minibatch_.view());
    }
    if (latest_) {
      replay.sample_recent_indices(seed_, counter, learner_.config.approx_window, approx_indices_);
      replay.gather(approx_indices_, executor, approx_samples_.view());
    }
    maddpg::MinibatchView view = latest_ ? maddpg::minibatch_view(minibatch_, approx_samples_)
                                         : maddpg::minibatch_view(minibatch_);
    if (n_step) view.discount = minibatch_.discount.data();
    const maddpg::UpdateMetrics m = maddpg::update(learner_, executor, view, ranks);
    LearnerMetrics out{m.critic_loss, m.actor_loss, m.approx_loss, m.approx_distance, {}};
    if (!m.non_finite_network.empty()) {
      out.non_finite = "non-finite " + m.non_finite_quantity + " in " + m.non_finite_network;
    }
    return out;
  }

  bool steps_actors(std::int64_t update_index) const override {
    return maddpg::steps_actors(learner_.config, update_index);
  }

  double exploration_std(std::int64_t iteration) const override {
    return static_cast<double>(maddpg::noise_std(learner_.config, iteration));
  }

  void save(CheckpointWriter& writer) const override { maddpg::save_learner(learner_, writer); }
  void load(const CheckpointReader& reader) override { maddpg::load_learner(learner_, reader); }

  ActorExport export_actors() const override {
    return maddpg::export_actors(learner_, export_weights_);
  }

  std::vector<PolicyApproximation> export_approximations() const override {
    std::vector<PolicyApproximation> out;
    const maddpg::MaddpgConfig& c = learner_.config;
    if (c.policy_knowledge != maddpg::PolicyKnowledge::inferred || c.algo != maddpg::Algo::maddpg)
      return out;
    const bool target = export_weights_ == maddpg::ExportWeights::target;
    for (int i = 0; i < c.num_agents; ++i) {
      for (int j = 0; j < c.num_agents; ++j) {
        if (j == i) continue;
        const maddpg::TrainedNet& net =
            learner_.agents[static_cast<std::size_t>(i)].approx[static_cast<std::size_t>(j)];
        out.push_back({i, j, net.shape, target ? net.target : net.params, c.action_scale});
      }
    }
    return out;
  }

 private:
  maddpg::MaddpgLearner learner_;
  std::uint64_t seed_;
  // Every iteration adds the B formations' transitions in one batch, so a formation's next
  // transition is B slots on.
  replay::NStepReturn n_step_;
  maddpg::ExportWeights export_weights_;
  bool latest_;
  replay::Minibatch minibatch_;
  std::vector<std::int64_t> indices_;
  replay::Minibatch approx_samples_;  // the approximations' latest samples (else 0 rows)
  std::vector<std::int64_t> approx_indices_;
};

}  // namespace

std::unique_ptr<Learner> make_learner(const TrainConfig& config) {
  const replay::ReplayLayout layout{config.env.num_robots, envs::observation_dim(config.env), 2,
                                    config.run.replay_capacity};
  return std::make_unique<MaddpgLearnerAdapter>(config, layout);
}

}  // namespace formation::trainer
