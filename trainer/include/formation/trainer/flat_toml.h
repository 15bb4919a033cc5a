// A reader for the flat subset of TOML that config.toml uses: `key = value` lines, `#` comments,
// values that are numbers, booleans, "strings" or one-line [arrays]. No tables: every key of the
// trainer is flat (CLI11 2.1.2 cannot read dotted names back, see cluster-notes §7), so a
// `[section]` line is an error rather than something silently misread.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace formation::trainer {

struct FlatTomlEntry {
  std::string key;
  std::string value;  // strings unquoted; arrays as comma-separated items
  int line = 0;       // 1-based line in the file
};

// Throws UsageError naming the file and line for a malformed line or a duplicated key.
std::vector<FlatTomlEntry> parse_flat_toml(const std::string& text, const std::string& file_name);
// Throws UsageError naming the file when it cannot be read.
std::vector<FlatTomlEntry> read_flat_toml(const std::filesystem::path& path);

// A TOML string literal with the characters that need it escaped.
std::string toml_quote(const std::string& text);

}  // namespace formation::trainer
