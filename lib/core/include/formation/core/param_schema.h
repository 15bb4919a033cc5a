// The vocabulary of a parameter schema: how a layer describes each configurable field of its
// parameter struct once (key, help, unit, valid range), and the generic operations every user of
// a schema shares (text of a value, parsing text into a field, range checks, range text).
//
// A layer owns its schema as a visitor over its struct, in the style of envs::for_each_state_array:
//
//   template <class P, class Visit>  // P: the struct or const struct
//   void for_each_param(P& params, Visit&& visit) {
//     visit(schema::Real{"dt", "step length", "s", 0, 10, schema::open, schema::closed},
//     params.dt);
//     ...
//   }
//
// Everything else is derived from that one list: validation of the ranges, command-line flags,
// config-file keys, --help, the written config, actor.bin's env section, the resume comparison.
// A key has one spelling (kebab-case) everywhere. Cross-field rules (r-col <= r-safe, a connected
// graph) stay in the layer's own validate(), which calls check_ranges() first.
//
// Text forms are TOML literals: numbers in their shortest round-trip form, strings quoted, lists
// as [a, b, ...] (pairs flattened: [x0, y0, x1, y1, ...]). parse_value() also takes the bare
// forms a command line gives: unquoted names, "a, b, c" without brackets.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace formation::schema {

// A value the schema refuses. what(): "<key> = '<text>' is invalid; valid: <range>" or
// "<key>: <value> is outside the valid range <range>".
struct InvalidValue : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

enum class End : std::uint8_t { closed, open };
inline constexpr End closed = End::closed;
inline constexpr End open = End::open;

// A floating-point field (float or double) in lo..hi.
struct Real {
  std::string_view key, help, unit;
  double lo, hi;
  End lo_end = closed, hi_end = closed;
};

// An integer field (int, int64_t, uint64_t) in [lo, hi].
struct Int {
  std::string_view key, help, unit;
  long long lo, hi;
};

// The name of an enum value in a Choice's name table ("?" for a value outside it).
template <class E, std::size_t N>
constexpr std::string_view name_of(const std::pair<std::string_view, E> (&names)[N], E value) {
  for (const auto& [name, v] : names) {
    if (v == value) return name;
  }
  return "?";
}

// A bool field: true|false.
struct Flag {
  std::string_view key, help;
};

// An enum field: one of a fixed list of names.
template <class E>
struct Choice {
  std::string_view key, help;
  std::span<const std::pair<std::string_view, E>> names;
};

// A std::vector field of numbers, or of two-number aggregates (an (x, y) point, an (a, b) edge)
// written flattened. lo..hi bounds every number; min_items..max_items counts the vector's
// elements (pairs, for a vector of pairs).
struct List {
  std::string_view key, help, unit;
  double lo, hi;
  std::size_t min_items, max_items;
};

// ---- helpers of the generic operations (param_schema.cpp) -------------------------------------
namespace detail {

std::string real_text(double value, bool single_precision);   // TOML: "2.0", "0.1"
std::string shown_real(double value, bool single_precision);  // messages: "2", "0.1", "nan"
std::string range_text(const Real& spec);
std::string range_text(const Int& spec);
std::string list_range_text(const List& spec, bool integers, bool pairs);
bool parse_real(std::string_view text, double& out);  // finite numbers only
bool parse_integer(std::string_view text, long long& out);
bool in_range(const Real& spec, double value);
std::vector<std::string_view> split_items(std::string_view text);  // "a, b" or "[a, b]"
std::string_view unquote(std::string_view text);                   // "x" -> x
std::string quote(std::string_view text);                          // x -> "x" (TOML escapes)
[[noreturn]] void invalid_text(std::string_view key, std::string_view text,
                               const std::string& range);
[[noreturn]] void out_of_range(std::string_view key, const std::string& value,
                               const std::string& range);

// A list's item that is not a number is a two-number aggregate (Vec2, Edge), read and written
// through structured bindings.
template <class T>
inline constexpr bool is_pair_v = !std::is_arithmetic_v<T>;

template <class P>
auto first_of(P& pair) {
  auto& [a, b] = pair;
  return a;
}

template <class T>
using item_t = std::remove_cvref_t<decltype(std::declval<T&>()[0])>;

template <class T>
constexpr bool list_of_integers() {
  using Item = item_t<T>;
  if constexpr (is_pair_v<Item>) {
    return std::is_integral_v<decltype(first_of(std::declval<Item&>()))>;
  } else {
    return std::is_integral_v<Item>;
  }
}

// A number as TOML text (floats keep a fraction: "2.0") or, `shown`, as messages print it ("2").
template <class T>
std::string number_text(T value, bool shown = false) {
  if constexpr (std::is_floating_point_v<T>) {
    const bool single = std::is_same_v<T, float>;
    return shown ? shown_real(static_cast<double>(value), single)
                 : real_text(static_cast<double>(value), single);
  } else {
    return std::to_string(value);
  }
}

template <class T>
bool parse_number(std::string_view text, double lo, double hi, T& out) {
  if constexpr (std::is_floating_point_v<T>) {
    double v = 0;
    if (!parse_real(text, v)) return false;
    out = static_cast<T>(v);
    return static_cast<double>(out) >= lo && static_cast<double>(out) <= hi;
  } else {
    long long v = 0;
    if (!parse_integer(text, v)) return false;
    if (static_cast<double>(v) < lo || static_cast<double>(v) > hi) return false;
    out = static_cast<T>(v);
    return true;
  }
}

}  // namespace detail

// ---- the valid range as text (--help, messages, the written config's comments) -----------------
inline std::string range_text(const Real& spec) { return detail::range_text(spec); }
inline std::string range_text(const Int& spec) { return detail::range_text(spec); }
inline std::string range_text(const Flag&) { return "true|false"; }
template <class E>
std::string range_text(const Choice<E>& spec) {
  std::string out;
  for (const auto& [name, value] : spec.names) {
    if (!out.empty()) out += '|';
    out += name;
  }
  return out;
}
template <class T>
std::string range_text(const List& spec, const T&) {
  return detail::list_range_text(spec, detail::list_of_integers<T>(),
                                 detail::is_pair_v<detail::item_t<T>>);
}
// The uniform form: range_text(spec, field) for every kind of spec.
template <class Spec, class T>
std::string range_text(const Spec& spec, const T&) {
  return range_text(spec);
}

// ---- a value as TOML literal text
// ----------------------------------------------------------------
template <class T>
std::string value_text(const Real&, const T& value) {
  return detail::number_text(value);
}
template <class T>
std::string value_text(const Int&, const T& value) {
  return detail::number_text(value);
}
inline std::string value_text(const Flag&, bool value) { return value ? "true" : "false"; }
template <class E>
std::string value_text(const Choice<E>& spec, E value) {
  for (const auto& [name, v] : spec.names) {
    if (v == value) return detail::quote(name);
  }
  return detail::quote(std::to_string(static_cast<long long>(value)));
}
template <class T>
std::string value_text(const List&, const T& values) {
  std::string out = "[";
  for (const auto& item : values) {
    if (out.size() > 1) out += ", ";
    if constexpr (detail::is_pair_v<detail::item_t<T>>) {
      const auto& [a, b] = item;
      out += detail::number_text(a) + ", " + detail::number_text(b);
    } else {
      out += detail::number_text(item);
    }
  }
  return out + "]";
}

// ---- text into a field (range-checked; throws InvalidValue, the field unchanged) ---------------
template <class T>
void parse_value(const Real& spec, T& field, std::string_view text) {
  double v = 0;
  if (!detail::parse_real(text, v)) detail::invalid_text(spec.key, text, range_text(spec));
  const auto value = static_cast<T>(v);
  if (!detail::in_range(spec, static_cast<double>(value))) {
    detail::invalid_text(spec.key, text, range_text(spec));
  }
  field = value;
}
template <class T>
void parse_value(const Int& spec, T& field, std::string_view text) {
  long long v = 0;
  if (!detail::parse_integer(text, v) || v < spec.lo || v > spec.hi) {
    detail::invalid_text(spec.key, text, range_text(spec));
  }
  field = static_cast<T>(v);
}
inline void parse_value(const Flag& spec, bool& field, std::string_view text) {
  if (text == "true" || text == "1") {
    field = true;
  } else if (text == "false" || text == "0") {
    field = false;
  } else {
    detail::invalid_text(spec.key, text, "true|false");
  }
}
template <class E>
void parse_value(const Choice<E>& spec, E& field, std::string_view text) {
  const std::string_view name = detail::unquote(text);
  for (const auto& [n, value] : spec.names) {
    if (n == name) {
      field = value;
      return;
    }
  }
  detail::invalid_text(spec.key, text, range_text(spec));
}
template <class T>
void parse_value(const List& spec, T& field, std::string_view text) {
  using Item = detail::item_t<T>;
  const std::string range = range_text(spec, field);
  const std::vector<std::string_view> items = detail::split_items(text);
  T values;
  if constexpr (detail::is_pair_v<Item>) {
    if (items.size() % 2 != 0) detail::invalid_text(spec.key, text, range);
    for (std::size_t k = 0; k < items.size(); k += 2) {
      Item item{};
      auto& [a, b] = item;
      if (!detail::parse_number(items[k], spec.lo, spec.hi, a) ||
          !detail::parse_number(items[k + 1], spec.lo, spec.hi, b)) {
        detail::invalid_text(spec.key, text, range);
      }
      values.push_back(item);
    }
  } else {
    for (const std::string_view item_text : items) {
      Item item{};
      if (!detail::parse_number(item_text, spec.lo, spec.hi, item)) {
        detail::invalid_text(spec.key, text, range);
      }
      values.push_back(item);
    }
  }
  if (values.size() < spec.min_items || values.size() > spec.max_items) {
    detail::invalid_text(spec.key, text, range);
  }
  field = std::move(values);
}

// ---- range checks of a typed value (validate(); throws InvalidValue naming the key) -----------
template <class T>
void check_range(const Real& spec, const T& value) {
  if (!detail::in_range(spec, static_cast<double>(value))) {
    detail::out_of_range(spec.key, detail::number_text(value, true), range_text(spec));
  }
}
template <class T>
void check_range(const Int& spec, const T& value) {
  const bool below = std::is_signed_v<T> ? static_cast<long long>(value) < spec.lo
                                         : static_cast<unsigned long long>(value) <
                                               static_cast<unsigned long long>(spec.lo);
  const bool above =
      static_cast<unsigned long long>(value) > static_cast<unsigned long long>(spec.hi) &&
      !(std::is_signed_v<T> && value < 0);
  if (below || above) detail::out_of_range(spec.key, detail::number_text(value, true), range_text(spec));
}
inline void check_range(const Flag&, bool) {}
template <class E>
void check_range(const Choice<E>& spec, E value) {
  for (const auto& [name, v] : spec.names) {
    if (v == value) return;
  }
  detail::out_of_range(spec.key, std::to_string(static_cast<long long>(value)), range_text(spec));
}
template <class T>
void check_range(const List& spec, const T& values) {
  const std::string range = range_text(spec, values);
  if (values.size() < spec.min_items || values.size() > spec.max_items) {
    detail::out_of_range(spec.key, std::to_string(values.size()) + " items", range);
  }
  const auto check = [&](auto number) {
    const auto v = static_cast<double>(number);
    if (!(v >= spec.lo && v <= spec.hi)) {
      detail::out_of_range(spec.key, detail::number_text(number, true), range);
    }
  };
  for (const auto& item : values) {
    if constexpr (detail::is_pair_v<detail::item_t<T>>) {
      const auto& [a, b] = item;
      check(a);
      check(b);
    } else {
      check(item);
    }
  }
}

// Every field of a schema within its range (the first one outside throws InvalidValue).
template <class P, class ForEach>
void check_ranges(const P& params, ForEach&& for_each_param) {
  for_each_param(params, [](const auto& spec, const auto& field) { check_range(spec, field); });
}

// The key of any spec.
template <class Spec>
std::string_view key_of(const Spec& spec) {
  return spec.key;
}
// The help text of any spec, with its unit when it has one: "step length (s)".
template <class Spec>
std::string help_of(const Spec& spec) {
  std::string out(spec.help);
  if constexpr (requires { spec.unit; }) {
    if (!spec.unit.empty()) out += " (" + std::string(spec.unit) + ")";
  }
  return out;
}

}  // namespace formation::schema
