// The environment parameters an actor export carries for the robot (ActorExport::env_params).
#pragma once

#include <map>
#include <string>

#include "formation/envs/formation_params.h"

namespace formation::deploy {

// Keys (the env section of the trainer's parameter table): robots dt hand-offset v-max omega-max
// graph edges offsets consensus-gain reference-gain informed reference reference-{x0,y0,theta0,
// vx,vy,radius,angular-speed,phase} sensing-radius horizon; lists "[a, b, ...]" flat.
std::map<std::string, std::string> env_params_of(const envs::FormationParams& params);

}  // namespace formation::deploy
