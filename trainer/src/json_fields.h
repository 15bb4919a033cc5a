// The JSON objects of the trainer's outputs: which fields, under which keys (the field names), in
// which order. docs/trainer.md documents them and tests/trainer/test_json_keys.cpp pins them.
// Private to the trainer, like json_text.h.
#pragma once

#include <nlohmann/json.hpp>

#include "formation/trainer/evaluation.h"
#include "formation/trainer/metrics.h"
#include "formation/trainer/sweep_summary.h"

// to_json(ordered_json&, const Type&) writing the listed fields in the listed order (nlohmann's
// own NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE targets the key-sorted nlohmann::json only).
#define FORMATION_ORDERED_JSON_FIELDS(Type, ...)                                       \
  inline void to_json(nlohmann::ordered_json& nlohmann_json_j,                          \
                      const Type& nlohmann_json_t) {                                    \
    NLOHMANN_JSON_EXPAND(NLOHMANN_JSON_PASTE(NLOHMANN_JSON_TO, __VA_ARGS__))            \
  }

namespace formation::trainer {

// One metrics.jsonl line.
FORMATION_ORDERED_JSON_FIELDS(MetricsLine, iteration, env_steps, episodes, interval_episodes,
                              episode_reward, formation_error, collision_fraction,
                              collisions_per_episode, critic_loss, actor_loss, approx_loss,
                              approx_distance, noise_std, steps_per_second)

// A controller's figures: `formation eval --json`, and every seed and baseline of sweep.json.
FORMATION_ORDERED_JSON_FIELDS(ControllerFigures, controller, episodes, mean_final_error,
                              p95_final_error, fraction_under_0_2, collision_fraction,
                              min_distance, fraction_in_formation, time_to_formation_mean,
                              time_to_formation_median, time_to_formation_p95, mean_return)

// A figure's spread over the seeds of a sweep.
FORMATION_ORDERED_JSON_FIELDS(Spread, count, mean, std, min, median, max)

}  // namespace formation::trainer
