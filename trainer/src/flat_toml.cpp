#include "formation/trainer/flat_toml.h"

#include <fstream>
#include <set>
#include <sstream>

#include "formation/trainer/errors.h"

namespace formation::trainer {
namespace {

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return {};
  const auto end = s.find_last_not_of(" \t\r");
  return s.substr(begin, end - begin + 1);
}

// Removes a trailing comment that is not inside a string.
std::string strip_comment(const std::string& line) {
  bool in_string = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '\\' && in_string) {
      ++i;
    } else if (c == '"') {
      in_string = !in_string;
    } else if (c == '#' && !in_string) {
      return line.substr(0, i);
    }
  }
  return line;
}

bool is_bare_key_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '_';
}

[[noreturn]] void fail(const std::string& file, int line, const std::string& what) {
  throw UsageError(file + ":" + std::to_string(line) + ": " + what);
}

std::string unquote(const std::string& value, const std::string& file, int line) {
  std::string out;
  for (std::size_t i = 1; i + 1 < value.size(); ++i) {
    char c = value[i];
    if (c == '\\') {
      if (i + 2 >= value.size()) fail(file, line, "bad escape in string " + value);
      const char e = value[++i];
      switch (e) {
        case 'n':
          c = '\n';
          break;
        case 't':
          c = '\t';
          break;
        case '"':
          c = '"';
          break;
        case '\\':
          c = '\\';
          break;
        default:
          fail(file, line, std::string("unsupported escape \\") + e + " in string");
      }
    } else if (c == '"') {
      fail(file, line, "unexpected quote inside string " + value);
    }
    out.push_back(c);
  }
  return out;
}

std::string parse_value(const std::string& raw, const std::string& file, int line) {
  if (raw.empty()) fail(file, line, "missing value after '='");
  if (raw.front() == '"') {
    if (raw.size() < 2 || raw.back() != '"') fail(file, line, "unterminated string " + raw);
    return unquote(raw, file, line);
  }
  if (raw.front() == '[') {
    if (raw.back() != ']') fail(file, line, "arrays must be written on one line: " + raw);
    const std::string inner = trim(raw.substr(1, raw.size() - 2));
    std::string joined;
    std::stringstream items(inner);
    std::string item;
    bool first = true;
    while (std::getline(items, item, ',')) {
      item = trim(item);
      if (item.empty()) {
        if (items.eof()) break;  // trailing comma
        fail(file, line, "empty array item in " + raw);
      }
      if (item.front() == '"') item = parse_value(item, file, line);
      if (!first) joined += ",";
      joined += item;
      first = false;
    }
    return joined;
  }
  for (char c : raw) {
    if (c == ' ' || c == '\t' || c == '=' || c == '"') {
      fail(file, line, "malformed value '" + raw + "' (quote strings)");
    }
  }
  return raw;
}

}  // namespace

std::vector<FlatTomlEntry> parse_flat_toml(const std::string& text, const std::string& file_name) {
  std::vector<FlatTomlEntry> entries;
  std::set<std::string> seen;
  std::stringstream lines(text);
  std::string raw_line;
  int line_no = 0;
  while (std::getline(lines, raw_line)) {
    ++line_no;
    const std::string line = trim(strip_comment(raw_line));
    if (line.empty()) continue;
    if (line.front() == '[') {
      fail(file_name, line_no,
           "tables like " + line + " are not supported: every key is flat (e.g. critic-lr = 0.01)");
    }
    const auto eq = line.find('=');
    if (eq == std::string::npos)
      fail(file_name, line_no, "expected 'key = value', got '" + line + "'");
    const std::string key = trim(line.substr(0, eq));
    if (key.empty()) fail(file_name, line_no, "missing key before '='");
    for (char c : key) {
      if (!is_bare_key_char(c)) {
        fail(file_name, line_no, "key '" + key + "' may only use letters, digits, '-' and '_'");
      }
    }
    if (!seen.insert(key).second) fail(file_name, line_no, "key '" + key + "' is given twice");
    entries.push_back({key, parse_value(trim(line.substr(eq + 1)), file_name, line_no), line_no});
  }
  return entries;
}

std::vector<FlatTomlEntry> read_flat_toml(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::error_code ec;
  if (!in || std::filesystem::is_directory(path, ec)) {
    throw UsageError(path.string() + ": cannot read the config file (a readable TOML file)");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_flat_toml(buffer.str(), path.string());
}

std::string toml_quote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        out.push_back(c);
    }
  }
  return out + "\"";
}

}  // namespace formation::trainer
