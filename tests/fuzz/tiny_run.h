// The tiny training run behind the trainer's checkpoint seeds (tests/fuzz/README.md): the
// config the full-checkpoint target builds its TrainerState from, as formation train's flags.
// The same run from the command line:
//   formation train --iterations 6 --formations 2 --batch-size 4 --block-size 4 ...
// with every key below as --key value.
#pragma once

#include <string_view>
#include <utility>

#include "formation/trainer/config.h"

namespace formation::fuzz {

inline constexpr std::pair<std::string_view, std::string_view> tiny_run_keys[] = {
    {"iterations", "6"},
    {"formations", "2"},
    {"batch-size", "4"},
    {"block-size", "4"},
    {"replay-capacity", "8"},
    {"warmup-iterations", "2"},
    {"log-every", "2"},
    {"checkpoint-every", "3"},
    {"actor-hidden", "3"},
    {"critic-hidden", "3"},
    {"approx-hidden", "2"},
    {"approx-window", "4"},
    {"eval-episodes", "1"},
    {"plot", "false"},
    {"threads", "1"},
    {"seed", "5"},
    {"algo", "matd3"},
    {"horizon", "4"},
    {"n-step", "2"},
    {"robots", "2"},
    {"offsets", "1, 0, -1, 0"},
    {"r-safe", "0.5"},
    {"initial-min-distance", "0.5"},
    {"initial-half-width", "2"},
};

inline trainer::TrainConfig tiny_run_config() {
  trainer::TrainConfig config;
  for (const auto& [key, value] : tiny_run_keys) {
    trainer::apply_value(config, key, value, "tiny run");
  }
  trainer::validate(config);
  return config;
}

}  // namespace formation::fuzz
