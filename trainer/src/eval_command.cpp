#include <cstdio>
#include <stdexcept>

#include "formation/core/checkpoint_file.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/trainer/commands.h"
#include "formation/trainer/errors.h"
#include "formation/trainer/evaluation.h"
#include "formation/trainer/full_checkpoint.h"
#include "formation/trainer/trainer_state.h"
#include "json_fields.h"
#include "json_text.h"

namespace formation::trainer {

// actor.bin, or the actors (and approximations) of a full checkpoint, rebuilt from its stored
// config and learner.
LoadedPolicies load_policies(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw UsageError(path.string() + ": cannot read (valid: an actor.bin or a checkpoint file)");
  }
  try {
    const CheckpointKind kind = peek_checkpoint_kind(path);
    if (kind == CheckpointKind::actor_export) return {load_actor_export(path), std::nullopt};
    const CheckpointMeta meta = read_checkpoint_meta(path);
    TrainConfig config = config_from_toml_text(meta.config_toml, path.string());
    config.run.threads = 1;
    config.run.replay_capacity = config.run.replay_capacity;  // must match the stored buffer
    TrainerState state(config);
    load_full_checkpoint(path, state);
    LoadedPolicies loaded{make_actor_export(state), state.learner->export_approximations()};
    if (loaded.approximations->empty()) loaded.approximations.reset();
    // The checks load_actor_export makes of actor.bin (finite weights among them), so a
    // checkpoint of a diverged learner is refused like its actor.bin would be.
    try {
      validate(loaded.actors);
    } catch (const std::invalid_argument& e) {
      throw UsageError(path.string() + ": " + e.what());
    }
    return loaded;
  } catch (const CheckpointError& e) {
    throw UsageError(e.what());
  }
}

ActorExport load_actors(const std::filesystem::path& path) { return load_policies(path).actors; }

int eval_command(const EvalRequest& request) {
  const LoadedPolicies loaded = load_policies(request.checkpoint);
  const ActorExport& actors = loaded.actors;
  envs::FormationParams params;
  try {
    params = envs::params_from_texts(actors.env_params, request.checkpoint.string());
    std::map<std::string, std::string> texts = actors.env_params;
    for (const std::string& o : request.env_overrides) {
      const auto eq = o.find('=');
      if (eq == std::string::npos || eq == 0) {
        throw UsageError("--set '" + o + "' is invalid; valid: KEY=VALUE with an environment key");
      }
      const std::string key = o.substr(0, eq);
      if (texts.count(key) == 0) {
        throw UsageError("--set: '" + key + "' is not an environment key (formation train --help)");
      }
      texts[key] = o.substr(eq + 1);
    }
    if (!request.env_overrides.empty()) params = envs::params_from_texts(texts, "--set");
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  std::FILE* csv = nullptr;
  TrajectorySink sink;
  if (request.trajectories) {
    csv = std::fopen(request.trajectories->c_str(), "w");
    if (csv == nullptr) {
      throw UsageError(request.trajectories->string() +
                       ": cannot write the trajectories (valid: a writable file path)");
    }
    std::fputs(
        "controller,episode,step,t,robot,x,y,theta,hand_x,hand_y,desired_x,desired_y,v,"
        "omega,error\n",
        csv);
    sink.file = csv;
    sink.episodes = request.trajectory_episodes;
  }
  const par::Executor executor(par::ExecutorConfig{request.threads, request.backend});
  const bool learned_first = request.controller == ControllerChoice::learned;
  std::vector<ControllerFigures> figures;
  // The chosen controller writes the trajectories; the others are the comparison.
  // The learned rollout also measures the approximations on its observations.
  ApproximationCheck check;
  if (loaded.approximations) check.approximations = &*loaded.approximations;
  ApproximationCheck* const checked = loaded.approximations ? &check : nullptr;
  if (learned_first) {
    figures.push_back(evaluate_controller(executor, params, &actors, EvalController::learned,
                                          request.episodes, request.seed, {}, csv ? &sink : nullptr,
                                          checked));
  }
  figures.push_back(evaluate_controller(executor, params, &actors, EvalController::analytic,
                                        request.episodes, request.seed, {},
                                        (!learned_first && csv) ? &sink : nullptr));
  figures.push_back(evaluate_controller(executor, params, &actors,
                                        EvalController::analytic_avoidance, request.episodes,
                                        request.seed));
  if (!learned_first) {
    figures.push_back(evaluate_controller(executor, params, &actors, EvalController::learned,
                                          request.episodes, request.seed, {}, nullptr, checked));
  }
  if (csv != nullptr) std::fclose(csv);

  if (request.json) {
    nlohmann::ordered_json j;
    j["checkpoint"] = request.checkpoint.string();
    j["episodes"] = request.episodes;
    j["seed"] = request.seed;
    j["iteration"] = actors.iteration;
    j["primary"] = learned_first ? "learned" : "analytic";
    if (checked != nullptr) {
      j["approx_distance"] = check.mean_distance();
    } else {
      j["approx_distance"] = nullptr;
    }
    for (const ControllerFigures& f : figures) j[f.controller] = f;
    std::printf("%s\n", json_text(j).c_str());
  } else {
    std::printf("formation eval: %s (iteration %llu), %d held-out episodes, seed %llu\n",
                request.checkpoint.c_str(), static_cast<unsigned long long>(actors.iteration),
                request.episodes, static_cast<unsigned long long>(request.seed));
    for (const ControllerFigures& f : figures) std::printf("%s\n", figures_text(f).c_str());
    if (checked != nullptr) {
      std::printf("policy approximations: mean distance %.4f m/s to the actors they model\n",
                  check.mean_distance());
    }
  }
  return 0;
}

}  // namespace formation::trainer
