// The env's checkpoint section (batch_checkpoint.h): its bytes are the documented layout (every
// trainer checkpoint written so far has it), and what does not fit the batch is refused with
// the file and section named, leaving the batch as it was. That a restored batch continues bit
// for bit is in the shared env test set (env_conformance.h).
#include "formation/envs/batch_checkpoint.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace formation::envs {
namespace {

// The section written field by field from the layout in batch_checkpoint.h.
void write_by_hand(SectionWriter& w, const FormationState& s) {
  w.value(static_cast<std::int32_t>(s.num_robots));
  w.value(static_cast<std::int32_t>(s.num_formations));
  w.values<float>(s.robot_x);
  w.values<float>(s.robot_y);
  w.values<float>(s.robot_theta);
  w.values<float>(s.estimate_x);
  w.values<float>(s.estimate_y);
  w.values<float>(s.estimate_theta);
  w.values<float>(s.last_action_x);
  w.values<float>(s.last_action_y);
  w.values<float>(s.last_v);
  w.values<float>(s.last_omega);
  w.values<std::int32_t>(s.episode_step);
  w.values<std::uint64_t>(s.episode_index);
  w.values<float>(s.episode_return);
  w.values<float>(s.episode_min_distance);
  w.values<std::uint8_t>(s.episode_collided);
  w.values<float>(s.episode_time_to_formation);
  w.value(s.nonfinite_actions);
  w.value(s.initial_state_fallbacks);
}

// The deploy effects' arrays in for_each_state_array's order: the section's tail.
void write_effects_by_hand(SectionWriter& w, const FormationState& s) {
  w.values<float>(s.gate_v);
  w.values<float>(s.gate_omega);
  w.values<float>(s.pose_history_x);
  w.values<float>(s.pose_history_y);
  w.values<float>(s.pose_history_theta);
  w.values<float>(s.estimate_history_x);
  w.values<float>(s.estimate_history_y);
  w.values<float>(s.estimate_history_theta);
  w.values<float>(s.command_v);
  w.values<float>(s.command_omega);
  w.values<std::int32_t>(s.actuation_latency);
  w.values<float>(s.actuation_scale);
}

FormationParams every_deploy_effect() {
  FormationParams p;
  p.deploy.gate = true;
  p.deploy.observation_delay_steps = 2;
  p.deploy.pose_noise_xy = 0.01F;
  p.deploy.actuation_scale_min = 0.9F;
  p.deploy.actuation_latency_max_steps = 1;
  return p;
}

FormationBatch stepped_batch(int formations, const FormationParams& params = FormationParams{}) {
  FormationBatch batch(params, formations, 11);
  batch.set_record_twist(true);
  const par::Executor executor;
  std::vector<float> actions(static_cast<std::size_t>(batch.action_size()), 0.3F);
  actions.at(1) = NAN;
  for (int t = 0; t < 5; ++t) batch.step(executor, actions);
  return batch;
}

std::string error_of(const std::vector<std::byte>& bytes, FormationBatch& batch) {
  try {
    load_batch(CheckpointReader(bytes, "ckpt.bin", CheckpointKind::learner_state), batch);
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(BatchCheckpoint, BytesAreTheDocumentedLayout) {
  const FormationBatch batch = stepped_batch(3);
  CheckpointWriter ours(CheckpointKind::learner_state);
  save_batch(ours, batch);
  CheckpointWriter by_hand(CheckpointKind::learner_state);
  by_hand.add_section("env.state",
                      [&](SectionWriter& w) { write_by_hand(w, batch.saved_state()); });
  EXPECT_EQ(ours.bytes(), by_hand.bytes());
  EXPECT_EQ(batch.state().nonfinite_actions, 5U);  // the counters are not all zero
}

TEST(BatchCheckpoint, TheDeployEffectsStateIsTheSectionsTail) {
  const FormationBatch batch = stepped_batch(3, every_deploy_effect());
  CheckpointWriter ours(CheckpointKind::learner_state);
  save_batch(ours, batch);
  CheckpointWriter by_hand(CheckpointKind::learner_state);
  by_hand.add_section("env.state", [&](SectionWriter& w) {
    write_by_hand(w, batch.saved_state());
    write_effects_by_hand(w, batch.saved_state());
  });
  EXPECT_EQ(ours.bytes(), by_hand.bytes());
  EXPECT_EQ(batch.state().pose_history_x.size(), 24U);  // 2 slots x 4 robots x 3 formations
  EXPECT_EQ(batch.state().actuation_latency.size(), 12U);
  EXPECT_EQ(batch.state().command_v.size(), 12U);
  // And it loads back, every array included.
  FormationBatch loaded(every_deploy_effect(), 3, 11);
  load_batch(CheckpointReader(ours.bytes(), "ckpt.bin", CheckpointKind::learner_state), loaded);
  CheckpointWriter again(CheckpointKind::learner_state);
  save_batch(again, loaded);
  EXPECT_EQ(again.bytes(), ours.bytes());
}

// A section without the tail (every checkpoint written before the deploy effects existed, and
// every one written with them off) loads into a batch whose effects keep no state; a batch
// whose effects keep state refuses it naming the first array it misses.
TEST(BatchCheckpoint, ASectionWithoutTheEffectsStateLoadsOnlyWhereNoEffectKeepsState) {
  const FormationBatch saved = stepped_batch(3);
  CheckpointWriter writer(CheckpointKind::learner_state);
  writer.add_section("env.state", [&](SectionWriter& w) { write_by_hand(w, saved.saved_state()); });
  const std::vector<std::byte> old_bytes = writer.bytes();

  FormationParams noise_only;
  noise_only.deploy.pose_noise_theta = 0.01F;  // stateless: drawn from the counters
  FormationBatch noisy(noise_only, 3, 11);
  load_batch(CheckpointReader(old_bytes, "ckpt.bin", CheckpointKind::learner_state), noisy);
  EXPECT_EQ(noisy.state().robot_x, saved.state().robot_x);
  CheckpointWriter again(CheckpointKind::learner_state);
  save_batch(again, noisy);
  EXPECT_EQ(again.bytes(), old_bytes);

  FormationBatch with_state = stepped_batch(3, every_deploy_effect());
  const std::vector<float> before(with_state.observations().begin(),
                                  with_state.observations().end());
  EXPECT_EQ(error_of(old_bytes, with_state),
            "ckpt.bin: section 'env.state': env state: gate_v has 0 values, expected 12 (the state "
            "of a deploy effect: saved with other effects?)");
  EXPECT_EQ(std::vector<float>(with_state.observations().begin(), with_state.observations().end()),
            before);
  // And a tail where this batch expects none.
  CheckpointWriter effects(CheckpointKind::learner_state);
  save_batch(effects, with_state);
  FormationBatch plain = stepped_batch(3);
  EXPECT_NE(error_of(effects.bytes(), plain).find("gate_v"), std::string::npos)
      << error_of(effects.bytes(), plain);
}

TEST(BatchCheckpoint, LoadsIntoAnotherBatchUnderAnyName) {
  const FormationBatch saved = stepped_batch(3);
  CheckpointWriter writer(CheckpointKind::learner_state);
  save_batch(writer, saved, "eval.env");
  FormationBatch loaded(FormationParams{}, 3, 11);
  load_batch(CheckpointReader(writer.bytes(), "ckpt.bin", CheckpointKind::learner_state), loaded,
             "eval.env");
  CheckpointWriter again(CheckpointKind::learner_state);
  save_batch(again, loaded, "eval.env");
  EXPECT_EQ(again.bytes(), writer.bytes());  // every field, counters included
  EXPECT_EQ(std::vector<float>(loaded.observations().begin(), loaded.observations().end()),
            std::vector<float>(saved.observations().begin(), saved.observations().end()));
}

TEST(BatchCheckpoint, RefusesWhatDoesNotFitAndLeavesTheBatchAlone) {
  const FormationBatch saved = stepped_batch(3);
  CheckpointWriter writer(CheckpointKind::learner_state);
  save_batch(writer, saved);
  const std::vector<std::byte> bytes = writer.bytes();

  FormationBatch other = stepped_batch(5);
  const std::vector<float> before(other.observations().begin(), other.observations().end());
  EXPECT_EQ(error_of(bytes, other),
            "ckpt.bin: section 'env.state': env state of 4 robots x 3 formations (4 x 5)");

  FormationState bad = saved.saved_state();
  bad.robot_theta[4] = 4.0F;
  CheckpointWriter bad_writer(CheckpointKind::learner_state);
  bad_writer.add_section("env.state", [&](SectionWriter& w) { write_by_hand(w, bad); });
  FormationBatch target = stepped_batch(3);
  const std::vector<float> target_before(target.observations().begin(),
                                         target.observations().end());
  EXPECT_EQ(error_of(bad_writer.bytes(), target),
            "ckpt.bin: section 'env.state': env state: robot_theta[4] = 4 is outside the valid "
            "range [-pi, pi]");
  EXPECT_EQ(std::vector<float>(target.observations().begin(), target.observations().end()),
            target_before);
  EXPECT_EQ(std::vector<float>(other.observations().begin(), other.observations().end()), before);

  EXPECT_NE(
      error_of(CheckpointWriter(CheckpointKind::learner_state).bytes(), target).find("env.state"),
      std::string::npos);
}

}  // namespace
}  // namespace formation::envs
