// The environment parameters an actor export carries for the robot (ActorExport::env_params).
#pragma once

#include <map>
#include <string>

#include "formation/envs/formation_params.h"

namespace formation::deploy {

// Keys: num_robots dt hand_offset v_max omega_max graph edges ("a,b;c,d") offsets ("x,y;...")
// consensus_gain reference_gain informed ("0,2") reference.{kind,x0,y0,theta0,vx,vy,radius,
// angular_speed,phase} sensing_radius horizon. Floats with 9 significant digits (exact).
std::map<std::string, std::string> env_params_of(const envs::FormationParams& params);

}  // namespace formation::deploy
