// The formation task behind the loop's BatchEnv interface: envs::FormationBatch as is.
#include "formation/envs/batch_checkpoint.h"
#include "formation/envs/formation_batch.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/envs/robot_model.h"
#include "formation/trainer/batch_env.h"
#include "formation/trainer/config.h"

namespace formation::trainer {
namespace {

class FormationEnv final : public BatchEnv {
 public:
  explicit FormationEnv(const TrainConfig& c)
      : batch_(c.env, c.run.formations, c.run.seed, rng::Stream::initial_state,
               c.run.env_block_size) {}

  int num_instances() const override { return batch_.num_formations(); }
  int num_agents() const override { return batch_.num_robots(); }
  int observation_dim() const override { return batch_.observation_dim(); }
  int action_dim() const override { return 2; }

  void step(const par::Executor& executor, std::span<const float> actions) override {
    batch_.step(executor, actions);
  }

  std::span<const float> observations() const override { return batch_.observations(); }
  std::span<const float> rewards() const override { return batch_.rewards(); }
  std::span<const float> next_observations() const override { return batch_.next_observations(); }
  std::span<const std::uint8_t> episode_end() const override { return batch_.episode_end(); }
  std::span<const std::uint8_t> terminal() const override { return batch_.terminal(); }
  std::span<const std::int32_t> safety_violations() const override {
    return batch_.collision_pairs();
  }
  EpisodeRecord completed_episode(int instance) const override {
    const envs::EpisodeSummary e = batch_.completed_episode(instance);
    return {e.mean_return, e.final_error, e.collided};
  }

  void save(CheckpointWriter& writer) const override {
    envs::save_batch(writer, batch_, "env.state");
  }
  void load(const CheckpointReader& reader) override {
    envs::load_batch(reader, batch_, "env.state");
  }

  void describe(ActorExport& actors) const override {
    actors.observation_layout = envs::observation_layout(batch_.params());
    actors.env_params = envs::param_texts(batch_.params());
  }

 private:
  envs::FormationBatch batch_;
};

}  // namespace

std::unique_ptr<BatchEnv> make_env(const TrainConfig& config) {
  return std::make_unique<FormationEnv>(config);
}

}  // namespace formation::trainer
