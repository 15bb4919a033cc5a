// Fuzz target: the lib's learner checkpoint (maddpg::load_checkpoint: load_learner, then the
// replay buffer's load) into the learner and buffer of tiny_learner.h. The input is a checkpoint
// file, read as it is and repaired (checkpoint_repair.h). Expected for bad input:
// CheckpointError. Anything else is a finding.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "checkpoint_repair.h"
#include "formation/core/checkpoint_file.h"
#include "formation/lib/maddpg/maddpg.h"
#include "formation/lib/replay.h"
#include "tiny_learner.h"

namespace {

using namespace formation;

struct Target {
  maddpg::MaddpgLearner learner = maddpg::make_learner(fuzz::tiny_learner_config());
  replay::ReplayBuffer buffer{fuzz::tiny_replay_layout()};
};

void read_checkpoint(std::vector<std::byte> bytes, Target& target) {
  try {
    const CheckpointReader reader(std::move(bytes), "fuzz.bin", CheckpointKind::learner_state);
    maddpg::load_learner(target.learner, reader);
    target.buffer.load(reader);
  } catch (const CheckpointError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Built once (its sizes are fixed; a failed load leaves only its contents unspecified).
  static Target target;
  read_checkpoint(fuzz::as_bytes(data, size), target);
  read_checkpoint(fuzz::repaired_checkpoint(data, size), target);
  return 0;
}
