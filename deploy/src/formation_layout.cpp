#include "formation/deploy/formation_layout.h"

#include <stdexcept>

#include "formation/core/actor_export.h"
#include "formation/deploy/agent_model.h"

namespace formation::deploy {

FormationLayout load_formation_layout(const std::string& checkpoint) {
  if (checkpoint.empty()) throw std::invalid_argument("checkpoint: no file given");
  const ActorExport actors = load_actor_export(checkpoint);  // CheckpointError names the file
  const envs::FormationModel model = envs::make_model(formation_params_from_export(actors));
  // The controller's load check (robot count, observation layout): a viewer must not draw a
  // formation the deploy nodes would refuse. Robot 0 exists in every fleet.
  check_export_for_robot(actors, model, 0, 0, checkpoint);
  FormationLayout layout;
  layout.robots = model.num_robots;
  layout.hand_offset = model.params.hand_offset;
  for (const envs::Vec2& f : model.params.offsets) layout.offsets.push_back({f.x, f.y});
  return layout;
}

}  // namespace formation::deploy
