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

FormationBatch stepped_batch(int formations) {
  FormationBatch batch(FormationParams{}, formations, 11);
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
