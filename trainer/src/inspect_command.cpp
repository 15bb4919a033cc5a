#include <cstdio>
#include <cstring>

#include "formation/core/checkpoint_file.h"
#include "formation/core/sha256.h"
#include "formation/trainer/commands.h"
#include "formation/trainer/errors.h"
#include "formation/trainer/full_checkpoint.h"
#include "json_text.h"

namespace formation::trainer {

ActorExport load_actors(const std::filesystem::path& path);  // eval_command.cpp

namespace {

// SHA-256 over every actor's parameters in robot order (little-endian floats as stored).
std::string weights_sha256(const ActorExport& a) {
  std::vector<std::byte> bytes;
  for (const auto& p : a.params) {
    const auto* b = reinterpret_cast<const std::byte*>(p.data());
    bytes.insert(bytes.end(), b, b + p.size() * sizeof(float));
  }
  return sha256_hex(bytes);
}

std::string shape_text(const MlpShape& s) {
  std::string out;
  for (std::size_t i = 0; i < s.sizes.size(); ++i)
    out += (i ? "x" : "") + std::to_string(s.sizes[i]);
  return out;
}

}  // namespace

int inspect_command(const std::filesystem::path& file, bool json) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw UsageError(file.string() + ": cannot read (valid: an actor.bin or a checkpoint file)");
  }
  CheckpointKind kind{};
  std::uint32_t version = 0;
  std::vector<std::pair<std::string, std::uint64_t>> sections;
  std::string config_toml;
  std::string fingerprint;
  TrainCounters counters;
  try {
    kind = peek_checkpoint_kind(file);
    const CheckpointReader reader(file, kind);
    version = reader.format_version();
    for (const std::string& name : reader.section_names()) {
      sections.emplace_back(name, reader.section_size(name));
    }
    if (kind == CheckpointKind::learner_state) {
      const CheckpointMeta meta = read_checkpoint_meta(file);
      config_toml = meta.config_toml;
      fingerprint = meta.build_fingerprint;
      counters = meta.counters;
    }
  } catch (const CheckpointError& e) {
    throw UsageError(e.what());
  }
  const ActorExport actors = load_actors(file);
  if (kind == CheckpointKind::actor_export) fingerprint = actors.build_fingerprint;
  const std::string file_sha = sha256_file_hex(file);
  const std::string weights_sha = weights_sha256(actors);

  if (json) {
    nlohmann::ordered_json j;
    j["file"] = file.string();
    j["format_version"] = version;
    j["kind"] = std::string(to_string(kind));
    j["build_fingerprint"] = fingerprint;
    j["num_robots"] = actors.num_robots;
    j["observation_dim"] = actors.observation_dim;
    j["observation_layout"] = actors.observation_layout;
    j["actor_shapes"] = nlohmann::ordered_json::array();
    for (const MlpShape& shape : actors.shapes) j["actor_shapes"].push_back(shape_text(shape));
    j["seed"] = actors.seed;
    j["iteration"] = actors.iteration;
    j["weights_sha256"] = weights_sha;
    j["file_sha256"] = file_sha;
    j["sections"] = nlohmann::ordered_json::object();  // in the file's order
    for (const auto& [name, size] : sections) j["sections"][name] = size;
    j["env_params"] = nlohmann::ordered_json::object();  // sorted by key
    for (const auto& [k, v] : actors.env_params) j["env_params"][k] = v;
    if (!config_toml.empty()) j["config"] = config_toml;
    std::printf("%s\n", json_text(j).c_str());
    return 0;
  }
  std::printf("file:              %s\n", file.c_str());
  std::printf("kind:              %s (format version %u)\n", std::string(to_string(kind)).c_str(),
              version);
  std::printf("build fingerprint: %s\n", fingerprint.c_str());
  std::printf("robots:            %d, observation %d (%s)\n", actors.num_robots,
              actors.observation_dim, actors.observation_layout.c_str());
  for (std::size_t i = 0; i < actors.shapes.size(); ++i) {
    std::printf("actor %zu:           %s, action scale %g\n", i,
                shape_text(actors.shapes[i]).c_str(), static_cast<double>(actors.action_scale[i]));
  }
  std::printf("seed, iteration:   %llu, %llu\n", static_cast<unsigned long long>(actors.seed),
              static_cast<unsigned long long>(actors.iteration));
  if (kind == CheckpointKind::learner_state) {
    std::printf("counters:          %lld env steps, %lld episodes, %lld updates\n",
                static_cast<long long>(counters.env_steps),
                static_cast<long long>(counters.episodes),
                static_cast<long long>(counters.updates));
  }
  std::printf("weights sha256:    %s\n", weights_sha.c_str());
  std::printf("file sha256:       %s\n", file_sha.c_str());
  std::printf("sections:\n");
  for (const auto& [name, size] : sections) {
    std::printf("  %-24s %llu bytes\n", name.c_str(), static_cast<unsigned long long>(size));
  }
  if (!config_toml.empty()) {
    std::printf("config:\n%s", config_toml.c_str());
  } else {
    std::printf("env params:\n");
    for (const auto& [k, v] : actors.env_params) std::printf("  %s = %s\n", k.c_str(), v.c_str());
  }
  return 0;
}

}  // namespace formation::trainer
