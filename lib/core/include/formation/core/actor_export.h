// The actor export: the file deploy/ reads (CheckpointKind::actor_export). It holds the trained
// actors only, plus what the robot needs to run them exactly as in training: the observation
// layout, the action scale and the environment parameters (dt, d, v_max, omega_max, offsets,
// graph, consensus gains, informed robots, sensing radius, ...).
//
// Actor output: the network's last layer must be tanh; the action of robot i is
//   a_i = action_scale[i] * mlp_i(o_i)      (each component in [-scale, scale])
// and the robot then applies the environment's limits (norm clip to v_max, turn-rate limit).
//
// Sections (format version 1, cereal portable binary in checkpoint_file.h framing):
//   "meta"     num_robots, observation_dim, observation_layout, build_fingerprint, seed, iteration
//   "env"      env_params: count, then (key, value) string pairs in key order: the env schema's
//              keys (envs/formation_params_schema.h) and their TOML text, each key once (files
//              of earlier builds, which stored each key twice, load as if written once)
//   "actor.<i>" for i in 0..num_robots-1: layer sizes, activations, action_scale, parameters
// The file is byte-identical for the same content (std::map iterates in key order).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/mlp_inference.h"
#include "formation/core/mlp_shape.h"

namespace formation {

struct ActorExport {
  int num_robots = 0;
  int observation_dim = 0;         // input size of every actor
  std::string observation_layout;  // the env's documented layout string (versioned by the env)
  std::vector<MlpShape> shapes;    // one per robot; output size 2, last activation tanh
  std::vector<std::vector<float>> params;  // one per robot, param_count(shapes[i]) floats
  std::vector<float> action_scale;         // one per robot (v_max), > 0 and finite
  // Every environment parameter, key -> TOML text (the env's schema owns the keys and their
  // parsing: envs::param_texts, envs::params_from_texts).
  std::map<std::string, std::string> env_params;
  std::string build_fingerprint;  // build_info::fingerprint of the trainer that wrote it
  std::uint64_t seed = 0;         // training seed
  std::uint64_t iteration = 0;    // training iteration the actors come from
};

// Limits used by validation and by the bounded reader.
inline constexpr int actor_export_max_robots = 1024;
inline constexpr int actor_export_max_observation_dim = 65536;
inline constexpr std::size_t actor_export_max_string = 1 << 20;
inline constexpr std::size_t actor_export_max_env_params = 4096;
inline constexpr int actor_action_dim = 2;

// Throws std::invalid_argument naming the robot and what is wrong: num_robots in 1..1024,
// observation_dim in 1..65536, one shape/params/scale per robot, validate(shape), input size ==
// observation_dim, output size == 2, last activation tanh, params.size() == param_count(shape),
// every weight finite, every scale finite and > 0.
void validate(const ActorExport& actors);

// validate() then write atomically (atomic_file.h). Throws std::invalid_argument for invalid
// content, FileWriteError for I/O failures.
void save_actor_export(const std::filesystem::path& path, const ActorExport& actors);
// The file's bytes (what save_actor_export writes).
std::vector<std::byte> actor_export_bytes(const ActorExport& actors);
// Reads and fully validates. Any problem throws CheckpointError naming the file.
ActorExport load_actor_export(const std::filesystem::path& path);
// The same from bytes in memory; `name` stands for the path in messages.
ActorExport actor_export_from_bytes(std::vector<std::byte> bytes, std::string name);

// The value of env_params[key]; throws std::invalid_argument naming the missing key.
const std::string& env_param(const ActorExport& actors, std::string_view key);

// Robot i's policy: forward_one plus the action scale. Allocation-free per call.
class ActorPolicy {
 public:
  ActorPolicy(const ActorExport& actors, int robot);
  // observation: observation_dim floats; action: 2 floats.
  void act(std::span<const float> observation, std::span<float> action);
  const MlpInference& network() const { return net_; }
  float action_scale() const { return scale_; }

 private:
  MlpInference net_;
  float scale_;
};

}  // namespace formation
