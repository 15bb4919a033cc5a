// config.toml: written from the schemas, read with toml++. Every key is flat (a table would be a
// second spelling of a key), so a table is an error rather than something silently misread.
#include <toml++/toml.h>

#include <algorithm>
#include <fstream>
#include <string>

#include "formation/trainer/config.h"
#include "formation/trainer/errors.h"

namespace formation::trainer {
namespace {

std::string position(const std::string& file_name, const toml::source_region& source) {
  return file_name + ":" + std::to_string(source.begin.line);
}

// A scalar as the text schema::parse_value reads (strings unquoted, numbers in round-trip form).
bool scalar_text(const toml::node& node, std::string& text) {
  if (const auto* s = node.as_string()) {
    text = s->get();
  } else if (const auto* i = node.as_integer()) {
    text = std::to_string(i->get());
  } else if (const auto* f = node.as_floating_point()) {
    text = schema::detail::real_text(f->get(), false);
  } else if (const auto* b = node.as_boolean()) {
    text = b->get() ? "true" : "false";
  } else {
    return false;
  }
  return true;
}

// A value as text: a scalar, or an array of scalars as "a, b, c".
std::string value_text(const toml::node& node, const std::string& where, std::string_view key) {
  std::string text;
  if (scalar_text(node, text)) return text;
  if (const auto* array = node.as_array()) {
    std::string items;
    for (const toml::node& item : *array) {
      if (!scalar_text(item, text)) {
        throw UsageError(where + ": " + std::string(key) +
                         ": an array may hold numbers only (valid: [a, b, ...])");
      }
      items += (items.empty() ? "" : ", ") + text;
    }
    return items;
  }
  throw UsageError(where + ": " + std::string(key) +
                   ": a table is not a value; every key is flat (valid: key = value)");
}

}  // namespace

void apply_toml_text(TrainConfig& config, std::string_view text, const std::string& file_name) {
  toml::table table;
  try {
    table = toml::parse(text, file_name);
  } catch (const toml::parse_error& e) {
    throw UsageError(position(file_name, e.source()) + ": " + std::string(e.description()));
  }
  // In file order, so that the first bad line is the one reported.
  std::vector<std::pair<std::string, const toml::node*>> entries;
  for (const auto& [key, node] : table) entries.emplace_back(std::string(key.str()), &node);
  std::stable_sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) {
    return a.second->source().begin.line < b.second->source().begin.line;
  });
  for (const auto& [key, node] : entries) {
    const std::string where = position(file_name, node->source());
    apply_value(config, key, value_text(*node, where, key), where);
  }
}

void apply_toml_file(TrainConfig& config, const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  if (!in || std::filesystem::is_directory(path, ec)) {
    throw UsageError(path.string() + ": cannot read the config file (valid: a readable TOML file)");
  }
  // Read in bounded steps: a path such as /dev/zero must end in a message, not in all memory. A
  // config of every key is a few KiB; the limit is the checkpoint's for its stored config.
  constexpr std::size_t max_bytes = std::size_t{1} << 20;
  std::string text(max_bytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > max_bytes) {
    throw UsageError(path.string() + ": the config file is larger than " +
                     std::to_string(max_bytes) + " bytes (valid: a TOML file of at most " +
                     std::to_string(max_bytes) + " bytes)");
  }
  apply_toml_text(config, text, path.string());
}

std::string to_toml(const TrainConfig& config) {
  std::string out = "# formation train: effective configuration (loads back with --config)\n";
  std::string_view group;
  for (const KeyDescription& k : describe_keys(config)) {
    if (to_string(k.group) != group) {
      group = to_string(k.group);
      out += "\n# ---- " + std::string(group) + "\n";
    }
    out += k.key + " = " + k.value + "  # " + k.range + "\n";
  }
  return out;
}

TrainConfig config_from_toml_text(std::string_view text, const std::string& file_name) {
  TrainConfig config;
  set_keys_older_configs_lack(config);
  apply_toml_text(config, text, file_name);
  validate(config);
  return config;
}

}  // namespace formation::trainer
