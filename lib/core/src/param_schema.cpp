#include "formation/core/param_schema.h"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace formation::schema::detail {
namespace {

std::string_view trim(std::string_view text) {
  const auto begin = text.find_first_not_of(" \t");
  if (begin == std::string_view::npos) return {};
  const auto end = text.find_last_not_of(" \t");
  return text.substr(begin, end - begin + 1);
}

// Shortest text of a bound: "0", "10", "1e+06" (no forced ".0": it is read by people); a bound
// that is a float (pi rounded to float) in float's shortest form.
std::string bound_text(double value) {
  return shown_real(value, static_cast<double>(static_cast<float>(value)) == value);
}

}  // namespace

std::string real_text(double value, bool single_precision) {
  std::string text = shown_real(value, single_precision);
  // A TOML float needs a fraction or an exponent: 2 would read back as an integer.
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

std::string shown_real(double value, bool single_precision) {
  char buffer[64];
  const auto result =
      single_precision ? std::to_chars(buffer, buffer + sizeof(buffer), static_cast<float>(value))
                       : std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

std::string range_text(const Real& spec) {
  std::string text = spec.lo_end == open ? "(" : "[";
  text += bound_text(spec.lo) + ", " + bound_text(spec.hi);
  text += spec.hi_end == open ? ")" : "]";
  return text;
}

std::string range_text(const Int& spec) {
  // snprintf instead of concatenation: GCC 12 reports a false -Wrestrict on the latter.
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "[%lld, %lld]", spec.lo, spec.hi);
  return buffer;
}

std::string list_range_text(const List& spec, bool integers, bool pairs) {
  char count[64];
  std::snprintf(count, sizeof(count), "%zu..%zu ", spec.min_items, spec.max_items);
  std::string text = count;
  text += pairs ? (integers ? "pairs of integers" : "pairs of numbers")
                : (integers ? "integers" : "numbers");
  text += " in [" + bound_text(spec.lo) + ", " + bound_text(spec.hi) + "]";
  return text;
}

bool parse_real(std::string_view text, double& out) {
  text = trim(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), out);
  return result.ec == std::errc() && result.ptr == text.data() + text.size() && std::isfinite(out);
}

bool parse_integer(std::string_view text, long long& out) {
  text = trim(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), out);
  return result.ec == std::errc() && result.ptr == text.data() + text.size();
}

bool in_range(const Real& spec, double value) {
  // Written so that NaN is outside every range.
  const bool above_lo = spec.lo_end == open ? value > spec.lo : value >= spec.lo;
  const bool below_hi = spec.hi_end == open ? value < spec.hi : value <= spec.hi;
  return above_lo && below_hi;
}

std::vector<std::string_view> split_items(std::string_view text) {
  text = trim(text);
  if (text.size() >= 2 && text.front() == '[' && text.back() == ']') {
    text = trim(text.substr(1, text.size() - 2));
  }
  std::vector<std::string_view> items;
  if (text.empty()) return items;
  while (true) {
    const auto comma = text.find(',');
    items.push_back(trim(text.substr(0, comma)));
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);
  }
  return items;
}

std::string_view unquote(std::string_view text) {
  text = trim(text);
  if (text.size() >= 2 && text.front() == '"' && text.back() == '"') {
    return text.substr(1, text.size() - 2);
  }
  return text;
}

std::string quote(std::string_view text) {
  std::string out = "\"";
  for (const char c : text) {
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
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof(buffer), "\\u%04x", static_cast<unsigned>(c));
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

void invalid_text(std::string_view key, std::string_view text, const std::string& range) {
  // Long or multi-line input is shortened: the message stays one line.
  std::string shown(text.substr(0, 80));
  for (char& c : shown) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  if (text.size() > 80) shown += "...";
  throw InvalidValue(std::string(key) + " = '" + shown + "' is invalid; valid: " + range);
}

void out_of_range(std::string_view key, const std::string& value, const std::string& range) {
  throw InvalidValue(std::string(key) + ": " + value + " is outside the valid range " + range);
}

}  // namespace formation::schema::detail
