// A controller's figures as the JSON object of `formation eval --json`, which sweep.json reuses
// for every seed and baseline. Private to the trainer, like json_text.h.
#pragma once

#include <nlohmann/json.hpp>

#include "formation/trainer/evaluation.h"

namespace formation::trainer {

nlohmann::ordered_json figures_json(const ControllerFigures& f);

}  // namespace formation::trainer
