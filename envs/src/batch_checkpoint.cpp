#include "formation/envs/batch_checkpoint.h"

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace formation::envs {

void save_batch(CheckpointWriter& writer, const FormationBatch& batch, std::string_view section) {
  const FormationState state = batch.saved_state();  // with the last actions
  writer.add_section(section, [&](SectionWriter& w) {
    w.value(static_cast<std::int32_t>(state.num_robots));
    w.value(static_cast<std::int32_t>(state.num_formations));
    bool effect_state = false;
    for_each_state_array(state, [&](const StateArrayInfo& info, const auto& v) {
      using T = typename std::decay_t<decltype(v)>::value_type;
      if (info.deploy_effect()) {
        effect_state = effect_state || !v.empty();
      } else {
        w.values<T>(std::span<const T>(v));
      }
    });
    w.value(state.nonfinite_actions);
    w.value(state.initial_state_fallbacks);
    if (!effect_state) return;  // the section as it was before the deploy effects existed
    for_each_state_array(state, [&](const StateArrayInfo& info, const auto& v) {
      using T = typename std::decay_t<decltype(v)>::value_type;
      if (info.deploy_effect()) w.values<T>(std::span<const T>(v));
    });
  });
}

void load_batch(const CheckpointReader& reader, FormationBatch& batch, std::string_view section) {
  FormationState state = batch.saved_state();  // every array sized for this batch
  reader.read_section(section, [&](SectionReader& r) {
    const auto robots = r.value<std::int32_t>();
    const auto formations = r.value<std::int32_t>();
    if (robots != state.num_robots || formations != state.num_formations) {
      r.fail("env state of " + std::to_string(robots) + " robots x " + std::to_string(formations) +
                 " formations",
             std::to_string(state.num_robots) + " x " + std::to_string(state.num_formations));
    }
    for_each_state_array(state, [&](const StateArrayInfo& info, auto& v) {
      using T = typename std::decay_t<decltype(v)>::value_type;
      if (!info.deploy_effect()) r.values_exact<T>(std::span<T>(v), info.name);
    });
    r.value(state.nonfinite_actions);
    r.value(state.initial_state_fallbacks);
    // No tail: saved with every deploy effect's state empty (restore() refuses it if this
    // batch's effects have state).
    const bool tail = r.remaining() > 0;
    for_each_state_array(state, [&](const StateArrayInfo& info, auto& v) {
      using T = typename std::decay_t<decltype(v)>::value_type;
      if (!info.deploy_effect()) return;
      if (tail) {
        r.values_exact<T>(std::span<T>(v), info.name);
      } else {
        v.clear();
      }
    });
  });
  // After the section was read to its end, so that a malformed section leaves the batch as it was.
  try {
    batch.restore(state);
  } catch (const std::invalid_argument& e) {
    throw CheckpointError(reader.name() + ": section '" + std::string(section) + "': " + e.what());
  }
}

}  // namespace formation::envs
