// One table drives every configurable value of a run: its command-line flag (--key), its key in
// config.toml, its valid range, its help text, and how it is written back. A value cannot have a
// flag without a key or be left out of the effective config: both come from the same entry.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "formation/trainer/errors.h"
#include "formation/trainer/flat_toml.h"

namespace formation::trainer {

template <class Config>
struct ParamSpec {
  std::string key;    // flag is --key, config key is key
  std::string group;  // "run", "env", "learner": the section comment in config.toml
  std::string help;
  std::string range;  // human text of the valid values, e.g. "(0, 1]" or "omp|tbb"
  // Parses text and stores it; throws UsageError("<where>: <key> ... valid range ...").
  std::function<void(Config&, const std::string& text, const std::string& where)> set;
  // The TOML literal of the current value (round-trips exactly through set).
  std::function<std::string(const Config&)> toml;
};

namespace param_detail {

[[noreturn]] inline void bad_value(const std::string& where, const std::string& key,
                                   const std::string& text, const std::string& range) {
  throw UsageError(where + ": " + key + " = '" + text + "' is invalid; valid: " + range);
}

template <class T>
std::string number_text(T value) {
  if constexpr (std::is_floating_point_v<T>) {
    char buffer[64];
    const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
    std::string s(buffer, result.ptr);
    // Keep floats recognisable as floats in TOML.
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
  } else {
    return std::to_string(value);
  }
}

template <class T>
bool parse_number(const std::string& text, T& out) {
  if (text.empty()) return false;
  const char* begin = text.data();
  const char* end = begin + text.size();
  if (*begin == '+') ++begin;
  const auto result = std::from_chars(begin, end, out);
  if (result.ec != std::errc() || result.ptr != end) return false;
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(out)) return false;
  }
  return true;
}

inline std::string range_text(double lo, double hi, bool lo_open, bool hi_open) {
  std::string s = lo_open ? "(" : "[";
  s += number_text(lo) + ", " + number_text(hi);
  s += hi_open ? ")" : "]";
  return s;
}

// snprintf instead of string concatenation: GCC 12 reports a false -Wrestrict on the latter.
inline std::string int_range_text(long long lo, long long hi) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "[%lld, %lld]", lo, hi);
  return buffer;
}
inline std::string count_text(std::size_t lo, std::size_t hi) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%zu..%zu", lo, hi);
  return buffer;
}

// Splits "a, b, c" or "[a, b, c]" into trimmed items (empty text: no items).
inline std::vector<std::string> split_list(const std::string& raw) {
  std::string text = raw;
  if (!text.empty() && text.front() == '[' && text.back() == ']') {
    text = text.substr(1, text.size() - 2);
  }
  std::vector<std::string> out;
  if (text.find_first_not_of(" \t") == std::string::npos) return out;
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ',')) {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    out.push_back(b == std::string::npos ? std::string() : item.substr(b, e - b + 1));
  }
  return out;
}

}  // namespace param_detail

// A floating-point value in the interval lo..hi (open or closed ends).
template <class Config, class Access>
ParamSpec<Config> real_param(std::string key, std::string group, std::string help, double lo,
                             double hi, bool lo_open, bool hi_open, Access access) {
  using T = std::remove_reference_t<decltype(access(std::declval<Config&>()))>;
  static_assert(std::is_floating_point_v<T>);
  std::string range = param_detail::range_text(lo, hi, lo_open, hi_open);
  ParamSpec<Config> spec{key, group, help, range, {}, {}};
  spec.set = [=](Config& c, const std::string& text, const std::string& where) {
    T value{};
    if (!param_detail::parse_number(text, value)) param_detail::bad_value(where, key, text, range);
    const double v = static_cast<double>(value);
    if (v < lo || v > hi || (lo_open && v == lo) || (hi_open && v == hi)) {
      param_detail::bad_value(where, key, text, range);
    }
    access(c) = value;
  };
  spec.toml = [=](const Config& c) {
    return param_detail::number_text(access(const_cast<Config&>(c)));
  };
  return spec;
}

// An integer in [lo, hi].
template <class Config, class Access>
ParamSpec<Config> int_param(std::string key, std::string group, std::string help, long long lo,
                            long long hi, Access access) {
  using T = std::remove_reference_t<decltype(access(std::declval<Config&>()))>;
  static_assert(std::is_integral_v<T>);
  std::string range = param_detail::int_range_text(lo, hi);
  ParamSpec<Config> spec{key, group, help, range, {}, {}};
  spec.set = [=](Config& c, const std::string& text, const std::string& where) {
    long long value = 0;
    if (!param_detail::parse_number(text, value) || value < lo || value > hi) {
      param_detail::bad_value(where, key, text, range);
    }
    access(c) = static_cast<T>(value);
  };
  spec.toml = [=](const Config& c) {
    return std::to_string(static_cast<long long>(access(const_cast<Config&>(c))));
  };
  return spec;
}

// An unsigned 64-bit integer (seeds).
template <class Config, class Access>
ParamSpec<Config> u64_param(std::string key, std::string group, std::string help, Access access) {
  std::string range = "[0, 18446744073709551615]";
  ParamSpec<Config> spec{key, group, help, range, {}, {}};
  spec.set = [=](Config& c, const std::string& text, const std::string& where) {
    std::uint64_t value = 0;
    if (!param_detail::parse_number(text, value)) param_detail::bad_value(where, key, text, range);
    access(c) = value;
  };
  spec.toml = [=](const Config& c) { return std::to_string(access(const_cast<Config&>(c))); };
  return spec;
}

template <class Config, class Access>
ParamSpec<Config> bool_param(std::string key, std::string group, std::string help, Access access) {
  std::string range = "true|false";
  ParamSpec<Config> spec{key, group, help, range, {}, {}};
  spec.set = [=](Config& c, const std::string& text, const std::string& where) {
    if (text == "true" || text == "1") {
      access(c) = true;
    } else if (text == "false" || text == "0") {
      access(c) = false;
    } else {
      param_detail::bad_value(where, key, text, range);
    }
  };
  spec.toml = [=](const Config& c) {
    return std::string(access(const_cast<Config&>(c)) ? "true" : "false");
  };
  return spec;
}

// One of a fixed set of names mapped to values of type E.
template <class Config, class E, class Access>
ParamSpec<Config> choice_param(std::string key, std::string group, std::string help,
                               std::vector<std::pair<std::string, E>> choices, Access access) {
  std::string range;
  for (const auto& [name, value] : choices) range += (range.empty() ? "" : "|") + name;
  ParamSpec<Config> spec{key, group, help, range, {}, {}};
  spec.set = [=](Config& c, const std::string& text, const std::string& where) {
    for (const auto& [name, value] : choices) {
      if (name == text) {
        access(c) = value;
        return;
      }
    }
    param_detail::bad_value(where, key, text, range);
  };
  spec.toml = [=](const Config& c) {
    const E current = access(const_cast<Config&>(c));
    for (const auto& [name, value] : choices) {
      if (value == current) return toml_quote(name);
    }
    return toml_quote("?");
  };
  return spec;
}

namespace param_detail {
// A comma-separated list (optionally in [ ]) of `Parsed` values in [lo, hi], stored as the
// config's vector type, with a length between min_count and max_count.
template <class Parsed, class Config, class Bound, class Access, class Text>
ParamSpec<Config> list_param(std::string key, std::string group, std::string help,
                             std::string range, Bound lo, Bound hi, std::size_t min_count,
                             std::size_t max_count, Access access, Text to_text) {
  using Vec = std::remove_reference_t<decltype(access(std::declval<Config&>()))>;
  using T = typename Vec::value_type;
  ParamSpec<Config> spec{key, group, help, range, {}, {}};
  spec.set = [=](Config& c, const std::string& raw, const std::string& where) {
    std::string text = raw;
    if (!text.empty() && text.front() == '[' && text.back() == ']') {
      text = text.substr(1, text.size() - 2);
    }
    Vec values;
    std::stringstream items(text);
    std::string item;
    while (std::getline(items, item, ',')) {
      const auto b = item.find_first_not_of(" \t");
      const auto e = item.find_last_not_of(" \t");
      item = b == std::string::npos ? std::string() : item.substr(b, e - b + 1);
      Parsed value{};
      if (!parse_number(item, value) || value < lo || value > hi) {
        bad_value(where, key, raw, range);
      }
      values.push_back(static_cast<T>(value));
    }
    if (values.size() < min_count || values.size() > max_count) {
      bad_value(where, key, raw, range);
    }
    access(c) = values;
  };
  spec.toml = [=](const Config& c) {
    std::string s = "[";
    bool first = true;
    for (const T v : access(const_cast<Config&>(c))) {
      s += (first ? "" : ", ") + to_text(v);
      first = false;
    }
    return s + "]";
  };
  return spec;
}
}  // namespace param_detail

// A list of floats (comma separated on the command line, a TOML array in the file), each in
// [lo, hi], with a length between min_count and max_count.
template <class Config, class Access>
ParamSpec<Config> real_list_param(std::string key, std::string group, std::string help, double lo,
                                  double hi, std::size_t min_count, std::size_t max_count,
                                  Access access) {
  using T = typename std::remove_reference_t<decltype(access(std::declval<Config&>()))>::value_type;
  std::string range = param_detail::count_text(min_count, max_count) + " numbers in " +
                      param_detail::range_text(lo, hi, false, false);
  return param_detail::list_param<T, Config>(std::move(key), std::move(group), std::move(help),
                                             std::move(range), lo, hi, min_count, max_count, access,
                                             [](T v) { return param_detail::number_text(v); });
}

// A list of integers, each in [lo, hi], with a length between min_count and max_count.
template <class Config, class Access>
ParamSpec<Config> int_list_param(std::string key, std::string group, std::string help, long long lo,
                                 long long hi, std::size_t min_count, std::size_t max_count,
                                 Access access) {
  using T = typename std::remove_reference_t<decltype(access(std::declval<Config&>()))>::value_type;
  std::string range = param_detail::count_text(min_count, max_count) + " integers in " +
                      param_detail::int_range_text(lo, hi);
  return param_detail::list_param<long long, Config>(
      std::move(key), std::move(group), std::move(help), std::move(range), lo, hi, min_count,
      max_count, access, [](T v) { return std::to_string(static_cast<long long>(v)); });
}

}  // namespace formation::trainer
