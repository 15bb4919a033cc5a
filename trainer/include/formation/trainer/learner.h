// What the training loop needs of a learning algorithm: act on a batch of observations, update
// from the replay buffer, its part of a checkpoint, and the trained actors for actor.bin. The
// loop (trainer_state.cpp) sees only this interface, so another algorithm plugs in with an
// adapter like maddpg_learner.cpp and no change to the loop (docs/extending.md).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/core/checkpoint_file.h"
#include "formation/core/mlp_shape.h"
#include "formation/lib/replay.h"
#include "formation/par/parallel.h"
#include "formation/par/rank_group.h"

namespace formation::trainer {

struct TrainConfig;

// The figures one update reports (means over agents); NaN where the algorithm has none.
struct LearnerMetrics {
  double critic_loss = 0.0;
  double actor_loss = 0.0;
  double approx_loss = 0.0;      // inferred policies: the approximations' loss
  double approx_distance = 0.0;  // inferred policies: distance to the policies they model
  // A diverged update: "non-finite <loss|gradient|weights> in <network>" naming the first such
  // network (e.g. "critic 2"); empty when every loss, gradient and weight is finite.
  std::string non_finite;
};

// Agent `agent`'s model of agent `other`'s policy (inferred policies): an MLP on o_other whose
// first two outputs times action_scale are the modelled mean action.
struct PolicyApproximation {
  int agent = 0;
  int other = 0;
  MlpShape shape;
  std::vector<float> params;
  float action_scale = 1.0F;
};

class Learner {
 public:
  virtual ~Learner() = default;

  // Actions for `num_instances` rows of observations (B x N x O -> B x N x A); with `explore`,
  // the exploration noise of iteration `iteration` (a pure function of it: resume-exact).
  virtual void act(const par::Executor& executor, std::span<const float> observations,
                   int num_instances, std::int64_t iteration, bool explore,
                   std::span<float> actions) = 0;

  // One gradient update from `replay`; `update_index` counts the run's updates (the minibatch
  // stream's counter). With ranks, every rank calls it on the same state and the result is
  // the same on every rank.
  virtual LearnerMetrics update(const par::Executor& executor, const replay::ReplayBuffer& replay,
                                std::int64_t update_index, const par::RankGroup* ranks) = 0;

  // Whether update `update_index` steps the actors (matd3's delayed actor steps): only those
  // updates' actor_loss and approx_distance enter the metrics. A pure function of the index, so
  // a resumed run's metric windows are the uninterrupted run's.
  virtual bool steps_actors(std::int64_t update_index) const = 0;

  // The exploration noise std at `iteration` (for the metrics).
  virtual double exploration_std(std::int64_t iteration) const = 0;

  virtual void save(CheckpointWriter& writer) const = 0;
  virtual void load(const CheckpointReader& reader) = 0;

  // The trained actors (shapes, weights, action scales); the env adds its part (describe()).
  virtual ActorExport export_actors() const = 0;

  // The learner's models of the other agents' policies, with the weights export_actors() takes
  // (online or target); none for a learner that does not model them.
  virtual std::vector<PolicyApproximation> export_approximations() const { return {}; }
};

// The learner of a run: MADDPG (known or inferred policies) or independent DDPG
// (maddpg_learner.cpp).
std::unique_ptr<Learner> make_learner(const TrainConfig& config);

}  // namespace formation::trainer
