#include <cstdio>
#include <cstring>

#include "formation/core/checkpoint_file.h"
#include "formation/core/sha256.h"
#include "formation/trainer/commands.h"
#include "formation/trainer/errors.h"
#include "formation/trainer/full_checkpoint.h"

namespace formation::trainer {

ActorExport load_actors(const std::filesystem::path& path);  // eval_command.cpp

namespace {

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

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
    std::string s = "{\"file\":" + json_string(file.string());
    s += ",\"format_version\":" + std::to_string(version);
    s += ",\"kind\":\"" + std::string(to_string(kind)) + "\"";
    s += ",\"build_fingerprint\":" + json_string(fingerprint);
    s += ",\"num_robots\":" + std::to_string(actors.num_robots);
    s += ",\"observation_dim\":" + std::to_string(actors.observation_dim);
    s += ",\"observation_layout\":" + json_string(actors.observation_layout);
    s += ",\"actor_shapes\":[";
    for (std::size_t i = 0; i < actors.shapes.size(); ++i) {
      s += (i ? "," : "") + json_string(shape_text(actors.shapes[i]));
    }
    s += "],\"seed\":" + std::to_string(actors.seed);
    s += ",\"iteration\":" + std::to_string(actors.iteration);
    s += ",\"weights_sha256\":\"" + weights_sha + "\"";
    s += ",\"file_sha256\":\"" + file_sha + "\"";
    s += ",\"sections\":{";
    for (std::size_t i = 0; i < sections.size(); ++i) {
      s += (i ? "," : "") + json_string(sections[i].first) + ":" +
           std::to_string(sections[i].second);
    }
    s += "},\"env_params\":{";
    bool first = true;
    for (const auto& [k, v] : actors.env_params) {
      s += (first ? "" : ",") + json_string(k) + ":" + json_string(v);
      first = false;
    }
    s += "}";
    if (!config_toml.empty()) s += ",\"config\":" + json_string(config_toml);
    std::printf("%s}\n", s.c_str());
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
