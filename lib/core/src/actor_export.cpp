#include "formation/core/actor_export.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "formation/core/atomic_file.h"
#include "formation/core/checkpoint_file.h"
#include "formation/core/mlp_shape_io.h"

namespace formation {
namespace {

std::string robot_text(std::size_t i) { return "actor export: robot " + std::to_string(i) + ": "; }

// Exports written before the env schema carried every env key twice: as the robot's own
// snake_case keys and as "train.<key>" with the schema's key and TOML text. The second set is
// the schema's; the first is dropped.
std::map<std::string, std::string> current_env_keys(std::map<std::string, std::string> params) {
  constexpr std::string_view old_prefix = "train.";
  const bool old_layout = std::any_of(params.begin(), params.end(), [&](const auto& entry) {
    return entry.first.starts_with(old_prefix);
  });
  if (!old_layout) return params;
  std::map<std::string, std::string> current;
  for (auto& [key, value] : params) {
    if (key.starts_with(old_prefix))
      current.emplace(key.substr(old_prefix.size()), std::move(value));
  }
  return current;
}

// The "meta" section's fields in file order, for writing (Export = const ActorExport) and for
// reading (ActorExport): num_robots and observation_dim (int: 4 bytes), the two strings, seed,
// iteration.
template <class Section, class Export>
void meta_fields(Section& section, Export& a) {
  section.object(a.num_robots, a.observation_dim,
                 bounded(a.observation_layout, actor_export_max_string, "observation_layout"),
                 bounded(a.build_fingerprint, actor_export_max_string, "build_fingerprint"), a.seed,
                 a.iteration);
}

}  // namespace

void validate(const ActorExport& actors) {
  if (actors.num_robots < 1 || actors.num_robots > actor_export_max_robots) {
    throw std::invalid_argument("actor export: num_robots " + std::to_string(actors.num_robots) +
                                " is outside the valid range 1.." +
                                std::to_string(actor_export_max_robots));
  }
  if (actors.observation_dim < 1 || actors.observation_dim > actor_export_max_observation_dim) {
    throw std::invalid_argument(
        "actor export: observation_dim " + std::to_string(actors.observation_dim) +
        " is outside the valid range 1.." + std::to_string(actor_export_max_observation_dim));
  }
  const auto n = static_cast<std::size_t>(actors.num_robots);
  if (actors.shapes.size() != n || actors.params.size() != n || actors.action_scale.size() != n) {
    throw std::invalid_argument("actor export: " + std::to_string(actors.shapes.size()) +
                                " shapes, " + std::to_string(actors.params.size()) +
                                " parameter vectors and " +
                                std::to_string(actors.action_scale.size()) + " action scales for " +
                                std::to_string(n) + " robots (expected one of each per robot)");
  }
  if (actors.observation_layout.size() > actor_export_max_string ||
      actors.build_fingerprint.size() > actor_export_max_string) {
    throw std::invalid_argument(
        "actor export: observation_layout or build_fingerprint longer than " +
        std::to_string(actor_export_max_string) + " bytes");
  }
  if (actors.env_params.size() > actor_export_max_env_params) {
    throw std::invalid_argument("actor export: " + std::to_string(actors.env_params.size()) +
                                " env parameters (at most " +
                                std::to_string(actor_export_max_env_params) + ")");
  }
  for (const auto& [key, value] : actors.env_params) {
    if (key.empty() || key.size() > actor_export_max_string ||
        value.size() > actor_export_max_string) {
      throw std::invalid_argument("actor export: env parameter '" + key.substr(0, 64) +
                                  "' has an empty or too long key or value (1.." +
                                  std::to_string(actor_export_max_string) + " bytes)");
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const MlpShape& shape = actors.shapes[i];
    try {
      validate(shape);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(robot_text(i) + e.what());
    }
    if (shape.input_size() != actors.observation_dim) {
      throw std::invalid_argument(
          robot_text(i) + "actor input size " + std::to_string(shape.input_size()) +
          " differs from observation_dim " + std::to_string(actors.observation_dim));
    }
    if (shape.output_size() != actor_action_dim) {
      throw std::invalid_argument(robot_text(i) + "actor output size " +
                                  std::to_string(shape.output_size()) + " (expected " +
                                  std::to_string(actor_action_dim) + ")");
    }
    if (shape.activations.back() != Activation::tanh) {
      throw std::invalid_argument(robot_text(i) +
                                  "the last activation is not tanh (expected a tanh head)");
    }
    const std::vector<float>& p = actors.params[i];
    if (static_cast<std::int64_t>(p.size()) != param_count(shape)) {
      throw std::invalid_argument(
          robot_text(i) + std::to_string(p.size()) +
          " parameters (expected param_count(shape) = " + std::to_string(param_count(shape)) + ")");
    }
    for (std::size_t k = 0; k < p.size(); ++k) {
      if (!std::isfinite(p[k])) {
        throw std::invalid_argument(robot_text(i) + "parameter " + std::to_string(k) + " is " +
                                    std::to_string(p[k]) + " (expected a finite value)");
      }
    }
    const float scale = actors.action_scale[i];
    if (!std::isfinite(scale) || !(scale > 0.0F)) {
      throw std::invalid_argument(robot_text(i) + "action_scale " + std::to_string(scale) +
                                  " (expected finite and > 0)");
    }
  }
}

std::vector<std::byte> actor_export_bytes(const ActorExport& actors) {
  validate(actors);
  CheckpointWriter writer(CheckpointKind::actor_export);
  writer.add_section("meta", [&](SectionWriter& w) { meta_fields(w, actors); });
  // cereal's std::map: the entry count, then each key and value, in key order.
  writer.add_section("env", [&](SectionWriter& w) { w.object(actors.env_params); });
  for (std::size_t i = 0; i < actors.shapes.size(); ++i) {
    writer.add_section("actor." + std::to_string(i), [&](SectionWriter& w) {
      write_mlp_shape(w, actors.shapes[i]);
      w.value(actors.action_scale[i]);
      w.floats(actors.params[i]);
    });
  }
  return writer.bytes();
}

void save_actor_export(const std::filesystem::path& path, const ActorExport& actors) {
  write_file_atomically(path, actor_export_bytes(actors));
}

namespace {
ActorExport parse_actor_export(const CheckpointReader& reader) {
  ActorExport a;
  reader.read_section("meta", [&](SectionReader& r) {
    meta_fields(r, a);
    if (a.num_robots < 1 || a.num_robots > actor_export_max_robots) {
      r.fail("num_robots is " + std::to_string(a.num_robots),
             "1.." + std::to_string(actor_export_max_robots));
    }
    if (a.observation_dim < 1 || a.observation_dim > actor_export_max_observation_dim) {
      r.fail("observation_dim is " + std::to_string(a.observation_dim),
             "1.." + std::to_string(actor_export_max_observation_dim));
    }
  });
  reader.read_section("env", [&](SectionReader& r) {
    // cereal's std::map encoding, read entry by entry: each string bounded, and the keys checked
    // to be sorted and unique (cereal's map loader keeps the first of two equal keys silently).
    // Each entry takes at least two 8-byte length prefixes.
    const std::uint64_t n = r.length(16, actor_export_max_env_params, "env parameter count");
    for (std::uint64_t k = 0; k < n; ++k) {
      std::string key = r.string(actor_export_max_string, "env parameter key");
      std::string value = r.string(actor_export_max_string, "env parameter value");
      if (!a.env_params.empty() && !(a.env_params.rbegin()->first < key)) {
        r.fail("env parameter '" + key.substr(0, 64) + "' is out of order or repeated",
               "keys unique and sorted");
      }
      a.env_params.emplace_hint(a.env_params.end(), std::move(key), std::move(value));
    }
    a.env_params = current_env_keys(std::move(a.env_params));
  });
  const auto n = static_cast<std::size_t>(a.num_robots);
  if (reader.section_names().size() != 2 + n) {
    reader.fail(std::to_string(reader.section_names().size()) + " sections for " +
                    std::to_string(n) + " robots",
                "expected meta, env and one actor.<i> per robot: " + std::to_string(2 + n));
  }
  a.shapes.resize(n);
  a.params.resize(n);
  a.action_scale.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    reader.read_section("actor." + std::to_string(i), [&](SectionReader& r) {
      a.shapes[i] = read_mlp_shape(r);
      try {
        validate(a.shapes[i]);
      } catch (const std::invalid_argument& e) {
        r.fail(e.what(), "a valid MLP shape");
      }
      a.action_scale[i] = r.value<float>();
      const auto expected = static_cast<std::size_t>(param_count(a.shapes[i]));
      a.params[i].resize(0);
      r.floats(a.params[i], expected, "parameters");
      if (a.params[i].size() != expected) {
        r.fail(std::to_string(a.params[i].size()) + " parameters",
               "param_count(shape) = " + std::to_string(expected));
      }
    });
  }
  try {
    validate(a);
  } catch (const std::invalid_argument& e) {
    // validate()'s messages already end with the expected value in parentheses.
    throw CheckpointError(reader.name() + ": " + e.what());
  }
  return a;
}

}  // namespace

ActorExport load_actor_export(const std::filesystem::path& path) {
  return parse_actor_export(CheckpointReader(path, CheckpointKind::actor_export));
}

ActorExport actor_export_from_bytes(std::vector<std::byte> bytes, std::string name) {
  return parse_actor_export(
      CheckpointReader(std::move(bytes), std::move(name), CheckpointKind::actor_export));
}

const std::string& env_param(const ActorExport& actors, std::string_view key) {
  const auto it = actors.env_params.find(std::string(key));
  if (it == actors.env_params.end()) {
    throw std::invalid_argument("actor export: env parameter '" + std::string(key) +
                                "' is missing (written by the trainer from the env config)");
  }
  return it->second;
}

namespace {
std::size_t checked_robot(const ActorExport& actors, int robot) {
  const std::size_t n =
      std::min({actors.shapes.size(), actors.params.size(), actors.action_scale.size()});
  if (robot < 0 || static_cast<std::size_t>(robot) >= n) {
    throw std::invalid_argument("actor export: robot " + std::to_string(robot) +
                                " is outside the valid range 0.." +
                                std::to_string(static_cast<long long>(n) - 1));
  }
  return static_cast<std::size_t>(robot);
}
}  // namespace

ActorPolicy::ActorPolicy(const ActorExport& actors, int robot)
    : net_([&] {
        const std::size_t i = checked_robot(actors, robot);
        return MlpInference(actors.shapes[i], actors.params[i], 1);
      }()),
      scale_(actors.action_scale[static_cast<std::size_t>(robot)]) {}

void ActorPolicy::act(std::span<const float> observation, std::span<float> action) {
  net_.forward_one(observation, action);
  for (float& a : action) a *= scale_;
}

}  // namespace formation
