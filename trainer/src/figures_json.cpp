#include "figures_json.h"

namespace formation::trainer {

// The keys of docs/trainer.md, in that order (tests/trainer/test_json_keys.cpp pins them).
nlohmann::ordered_json figures_json(const ControllerFigures& f) {
  nlohmann::ordered_json j;
  j["controller"] = f.controller;
  j["episodes"] = f.episodes;
  j["mean_final_error"] = f.mean_final_error;
  j["p95_final_error"] = f.p95_final_error;
  j["fraction_under_0_2"] = f.fraction_under_0_2;
  j["collision_fraction"] = f.collision_fraction;
  j["min_distance"] = f.min_distance;
  j["fraction_in_formation"] = f.fraction_in_formation;
  j["time_to_formation_mean"] = f.time_to_formation_mean;
  j["time_to_formation_median"] = f.time_to_formation_median;
  j["time_to_formation_p95"] = f.time_to_formation_p95;
  j["mean_return"] = f.mean_return;
  return j;
}

}  // namespace formation::trainer
