// Fuzz target: config.toml as formation train --config and --resume read it (apply_toml_text
// over the defaults, then the cross-field validate), and the effective config written back
// (to_toml) as a checkpoint stores it and eval reads it (config_from_toml_text). Expected for
// bad input: UsageError. Anything else is a finding, and so is an accepted config whose written
// form does not load back to the same values.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "formation/trainer/config.h"
#include "formation/trainer/errors.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace formation::trainer;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  TrainConfig config;
  try {
    apply_toml_text(config, text, "config.toml");
    validate(config);
  } catch (const UsageError&) {
    return 0;
  }
  const TrainConfig reloaded = config_from_toml_text(to_toml(config), "written config.toml");
  if (value_texts(reloaded) != value_texts(config)) std::abort();
  return 0;
}
