// The full checkpoint (CheckpointKind::learner_state): everything a run needs to continue bit for
// bit. Sections:
//   "trainer.meta"    trainer format version, counters, effective config (TOML), fingerprint
//   "trainer.window"  the metric window since the last metrics line
//   the learner's    Learner::save (MADDPG: "learner.*", nets, targets, Adam, approximations)
//   "replay.*"        the replay buffer (ReplayBuffer::save)
//   the env's        BatchEnv::save (formation: "env.state", envs::save_batch)
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "formation/core/checkpoint_file.h"
#include "formation/trainer/trainer_state.h"

namespace formation::trainer {

inline constexpr std::uint32_t kTrainerCheckpointVersion = 1;

void save_full_checkpoint(const std::filesystem::path& path, const TrainerState& state);

struct CheckpointMeta {
  std::uint32_t version = 0;
  TrainCounters counters;
  std::string config_toml;
  std::string build_fingerprint;
};
// Reads only the meta section (after the file's full validation). Throws CheckpointError.
CheckpointMeta read_checkpoint_meta(const std::filesystem::path& path);
// The same from a file already opened and validated (CheckpointReader of kind learner_state).
CheckpointMeta read_checkpoint_meta(const CheckpointReader& reader);

// Restores `state` (built from the same config) from the file. Throws CheckpointError naming the
// file for any problem, including a config that does not match.
void load_full_checkpoint(const std::filesystem::path& path, TrainerState& state);
// The same from a file already opened and validated (CheckpointReader of kind learner_state).
void load_full_checkpoint(const CheckpointReader& reader, TrainerState& state);

}  // namespace formation::trainer
