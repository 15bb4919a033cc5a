// The environment's section of a checkpoint file (checkpoint_file.h): a FormationBatch's whole
// state, everything it needs to continue bit for bit (FormationBatch::saved_state).
//
// Section layout (cereal portable binary; every checkpoint written so far has it, so never
// reorder or drop a field; a new field goes at the end together with a format change):
//   num_robots i32, num_formations i32,
//   every array of for_each_state_array that is not a deploy effect's, in its order (u64
//   length, then the elements),
//   nonfinite_actions u64, initial_state_fallbacks u64,
//   then, only when some deploy effect's array is not empty (StateArrayInfo::deploy_effect),
//   every deploy effect's array in its order (u64 length, then the elements; 0 for an effect
//   that is off).
// So with every effect off (or only pose noise, which keeps no state) the section is the one
// written before the effects existed, byte for byte, and such a section loads into a batch whose
// effects keep no state; a batch whose effects do keep state refuses it naming the first array.
#pragma once

#include <string_view>

#include "formation/core/checkpoint_file.h"
#include "formation/envs/formation_batch.h"

namespace formation::envs {

// Adds section `section` holding batch.saved_state() (allocates a copy of the state).
void save_batch(CheckpointWriter& writer, const FormationBatch& batch,
                std::string_view section = "env.state");

// Reads section `section` into `batch` (built with the same params and number of formations).
// Throws CheckpointError naming the file, the section and what is wrong: sizes that differ from
// the batch's, and every check of FormationBatch::restore. On an error the batch is unchanged.
void load_batch(const CheckpointReader& reader, FormationBatch& batch,
                std::string_view section = "env.state");

}  // namespace formation::envs
