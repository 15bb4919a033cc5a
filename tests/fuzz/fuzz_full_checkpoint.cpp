// Fuzz target: the trainer's full checkpoint as --resume and formation eval read it. The input
// is a checkpoint file; it is read as it is and repaired (checkpoint_repair.h). Expected for bad
// input: CheckpointError (and UsageError for a stored config formation eval cannot run with).
// Anything else (another exception, a crash, a sanitizer report) is a finding.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "checkpoint_repair.h"
#include "formation/core/checkpoint_file.h"
#include "formation/trainer/config.h"
#include "formation/trainer/errors.h"
#include "formation/trainer/full_checkpoint.h"
#include "formation/trainer/trainer_state.h"
#include "tiny_run.h"

namespace {

using namespace formation;

void read_checkpoint(std::vector<std::byte> bytes, trainer::TrainerState& state) {
  try {
    const CheckpointReader reader(std::move(bytes), "fuzz.bin", CheckpointKind::learner_state);
    // formation eval: the stored config first (it sizes the state eval builds), ...
    const trainer::CheckpointMeta meta = trainer::read_checkpoint_meta(reader);
    try {
      (void)trainer::config_from_toml_text(meta.config_toml, "fuzz.bin");
    } catch (const trainer::UsageError&) {
    }
    // ... then, as --resume, everything into the state of the run's config. The tiny run's own
    // state: a file of another config stops at the config comparison.
    trainer::load_full_checkpoint(reader, state);
  } catch (const CheckpointError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Built once: a failed load leaves the state's contents unspecified but its sizes fixed, and
  // every load checks the file against the sizes, not against the contents.
  static trainer::TrainerState state(fuzz::tiny_run_config());
  read_checkpoint(fuzz::as_bytes(data, size), state);
  read_checkpoint(fuzz::repaired_checkpoint(data, size), state);
  return 0;
}
