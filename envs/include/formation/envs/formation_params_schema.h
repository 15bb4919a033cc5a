// The schema of FormationParams (formation/core/param_schema.h): every field's key, help, unit and
// valid range, in one list. The trainer's flags and config keys, validate()'s range checks, the
// env section of actor.bin and the robot's loading of it all come from here, so each key has one
// spelling everywhere.
//
// Adding an environment parameter: a field in FormationParams (with its default) and one line
// here; cross-field rules go into validate() (formation_params.cpp).
#pragma once

#include <map>
#include <string>
#include <string_view>

#include "formation/core/param_schema.h"
#include "formation/envs/formation_params.h"

namespace formation::envs {

inline constexpr int max_robots = 64;
// Bound of observation-delay-steps and of the actuation latency: the state holds that many poses,
// estimates and commands per robot. One second at the default dt, more than ROS adds.
inline constexpr int max_effect_steps = 10;

// Keys that came after actor exports had been written: an export without one was trained with
// it off, so params_from_texts reads a missing one as its default (off). They are the deploy
// effects' (DeployEffects, below), near-error-gain and peer-headings. Every other key must be
// present.
inline constexpr std::string_view keys_added_after_first_exports[] = {"near-error-gain",
                                                                      "peer-headings"};

// The keys of the deploy effects (DeployEffects).
template <class D, class Visit>  // D: DeployEffects or const DeployEffects
void for_each_deploy_effect_param(D& d, Visit&& visit) {
  using schema::closed;
  using schema::open;
  using S = schema::Real;
  // The gate's ranges are deploy/'s GateLimits ranges (P3DX absolute limits and sanity bounds),
  // so a trained gate is always one the robot's gate accepts.
  visit(schema::Flag{"gate", "train behind the deploy safety gate (speed clamps and ramps)"},
        d.gate);
  visit(S{"gate-v-max", "gate: speed clamp |v|", "m/s", 0, 2.2, open, closed}, d.gate_v_max);
  visit(S{"gate-omega-max", "gate: turn-rate clamp |omega|", "rad/s", 0, 8.7, open, closed},
        d.gate_omega_max);
  visit(S{"gate-accel-max", "gate: |dv| per second", "m/s^2", 0, 10, open, closed},
        d.gate_accel_max);
  visit(S{"gate-alpha-max", "gate: |d omega| per second", "rad/s^2", 0, 20, open, closed},
        d.gate_alpha_max);
  visit(schema::Int{"observation-delay-steps",
                    "observed poses (own, peers') and peers' estimates are this many steps old",
                    "steps", 0, max_effect_steps},
        d.observation_delay_steps);
  visit(S{"pose-noise-xy", "std of the noise on observed x, y", "m", 0, 1}, d.pose_noise_xy);
  visit(S{"pose-noise-theta", "std of the noise on observed headings", "rad", 0, 1},
        d.pose_noise_theta);
  visit(S{"actuation-scale-min", "per-episode scale on the applied (v, omega): lowest", "", 0, 2,
          open, closed},
        d.actuation_scale_min);
  visit(S{"actuation-scale-max", "per-episode scale on the applied (v, omega): highest", "", 0, 2,
          open, closed},
        d.actuation_scale_max);
  visit(schema::Int{"actuation-latency-min-steps", "per-episode command latency: lowest", "steps",
                    0, max_effect_steps},
        d.actuation_latency_min_steps);
  visit(schema::Int{"actuation-latency-max-steps", "per-episode command latency: highest", "steps",
                    0, max_effect_steps},
        d.actuation_latency_max_steps);
}

template <class P, class Visit>  // P: FormationParams or const FormationParams
void for_each_param(P& p, Visit&& visit) {
  using schema::closed;
  using schema::open;
  using S = schema::Real;
  constexpr double robot_index_max = max_robots - 1;
  constexpr double pi_float = static_cast<double>(3.14159265358979323846F);
  visit(schema::Int{"robots", "robots per formation (N)", "", 2, max_robots}, p.num_robots);
  visit(S{"dt", "step length", "s", 0, 10, open, closed}, p.dt);
  visit(S{"hand-offset", "hand point ahead of the axle, d", "m", 0, 10, open, closed},
        p.hand_offset);
  visit(S{"v-max", "bound on the hand-point speed ||a||", "m/s", 0, 100, open, closed}, p.v_max);
  visit(S{"omega-max", "turn-rate bound", "rad/s", 0, 100, open, closed}, p.omega_max);
  visit(schema::Choice<GraphKind>{"graph", "communication graph", graph_kind_names}, p.graph);
  visit(schema::List{"edges", "edges of a custom graph as a0, b0, a1, b1, ... (0-based)", "", 0,
                     robot_index_max, 0, 4096},
        p.edges);
  visit(schema::List{"offsets", "formation slots f_i as x0, y0, x1, y1, ... (Table II)", "m", -1000,
                     1000, 2, max_robots},
        p.offsets);
  visit(S{"consensus-gain", "consensus gain kappa", "1/s", 0, 1000, open, closed},
        p.consensus_gain);
  visit(
      S{"reference-gain", "reference gain kappa0 of informed robots", "1/s", 0, 1000, open, closed},
      p.reference_gain);
  visit(schema::List{"informed", "robots that observe the reference (0-based)", "", 0,
                     robot_index_max, 1, max_robots},
        p.informed);
  visit(schema::Choice<ReferenceKind>{"reference", "formation reference motion",
                                      reference_kind_names},
        p.reference.kind);
  visit(S{"reference-x0", "reference point / circle centre x", "m", -1e6, 1e6}, p.reference.x0);
  visit(S{"reference-y0", "reference point / circle centre y", "m", -1e6, 1e6}, p.reference.y0);
  visit(S{"reference-theta0", "formation heading at t = 0", "rad", -pi_float, pi_float},
        p.reference.theta0);
  visit(S{"reference-vx", "line reference velocity x", "m/s", -100, 100}, p.reference.vx);
  visit(S{"reference-vy", "line reference velocity y", "m/s", -100, 100}, p.reference.vy);
  visit(S{"reference-radius", "circle reference radius", "m", 0, 1e6}, p.reference.radius);
  visit(S{"reference-angular-speed", "circle reference speed w", "rad/s", -100, 100},
        p.reference.angular_speed);
  visit(S{"reference-phase", "circle reference phase", "rad", -100, 100}, p.reference.phase);
  visit(S{"error-weight", "reward weight of the formation error", "1/m", 0, 1e6}, p.error_weight);
  visit(S{"collision-weight", "reward penalty per robot inside r-safe (c_col)", "", 0, 1e6},
        p.collision_weight);
  visit(S{"control-weight", "reward weight of ||a||^2 (c_u)", "s^2/m^2", 0, 1e6}, p.control_weight);
  visit(
      S{"precision-weight", "reward weight of min(e, precision-radius) (w_p, ours)", "1/m", 0, 1e6},
      p.precision_weight);
  visit(
      S{"precision-radius", "error below which the precision term acts", "m", 0, 1e6, open, closed},
      p.precision_radius);
  visit(S{"r-safe", "reward's safety distance between axles", "m", 0, 100, open, closed}, p.r_safe);
  visit(S{"r-col", "collision distance between axles, at most r-safe", "m", 0, 100, open, closed},
        p.r_col);
  visit(schema::Int{"horizon", "steps per episode (T)", "", 1, 1000000}, p.horizon);
  visit(S{"initial-half-width", "initial positions in a square of side 2x", "m", 0, 1e4, open,
          closed},
        p.initial_half_width);
  visit(S{"initial-min-distance", "initial axle centres at least this far apart", "m", 0, 1e4, open,
          closed},
        p.initial_min_distance);
  visit(schema::Int{"max-initial-attempts", "rejection rounds for a start", "", 1, 100000},
        p.max_initial_attempts);
  visit(S{"sensing-radius", "robots farther away read as (0, 0); 0 = all", "m", 0, 1e6},
        p.sensing_radius);
  visit(S{"near-error-gain", "observation: adds clamp(k (p_d - h), -1, 1); 0 = off", "1/m", 0, 1e4},
        p.near_error_gain);
  visit(schema::Flag{"peer-headings", "observation: adds each other robot's cos, sin of heading"},
        p.peer_headings);
  visit(S{"formation-threshold", "'in formation' below this error", "m", 0, 100, open, closed},
        p.formation_threshold);
  for_each_deploy_effect_param(p.deploy, visit);
}

// Every key with its value as TOML literal text: actor.bin's env section.
std::map<std::string, std::string> param_texts(const FormationParams& params);

// The inverse: every key of the schema must be present (a deploy-effect key may be missing: it
// reads as off), no other key may be, and the result passes validate(). Throws
// std::invalid_argument "<where>: <key> ...".
FormationParams params_from_texts(const std::map<std::string, std::string>& texts,
                                  const std::string& where);

}  // namespace formation::envs
