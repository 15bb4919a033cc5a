// Walks every key of every schema (run, env, learner) and checks what the schemas promise:
//  - a value outside the key's range is refused with the key's name and its range;
//  - a changed value round-trips through config.toml;
//  - a changed env value (every env key is robot-side) survives actor.bin.
// The values are made from each key's own spec, so a key added to a schema is covered without
// editing this file.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/trainer/config.h"
#include "formation/trainer/errors.h"

namespace formation::trainer {
namespace {

const TrainConfig kDefaults;
const envs::FormationParams kEnvDefaults;

// Texts outside the spec's range (each must be refused).
std::vector<std::string> outside_texts(const schema::Real& s) {
  std::vector<std::string> out = {"nan", "abc", ""};
  if (std::isfinite(s.hi)) out.push_back(schema::detail::shown_real(s.hi * 2 + 1, false));
  out.push_back(schema::detail::shown_real(s.lo >= 0 ? -1 - s.lo : s.lo * 2 - 1, false));
  if (s.lo_end == schema::open) out.push_back(schema::detail::shown_real(s.lo, false));
  return out;
}
std::vector<std::string> outside_texts(const schema::Int& s) {
  std::vector<std::string> out = {"1.5", "x", ""};
  if (s.hi < std::numeric_limits<long long>::max()) out.push_back(std::to_string(s.hi + 1));
  out.push_back(s.lo > std::numeric_limits<long long>::min() ? std::to_string(s.lo - 1)
                                                             : "-99999999999999999999");
  return out;
}
std::vector<std::string> outside_texts(const schema::Flag&) { return {"maybe", "2", ""}; }
template <class E>
std::vector<std::string> outside_texts(const schema::Choice<E>&) {
  return {"no-such-name", ""};
}
std::vector<std::string> outside_texts(const schema::List& s) {
  std::vector<std::string> out = {"[1, x]"};
  // Items just outside the bounds (as pairs where the list holds pairs: 2 numbers fit both).
  out.push_back("[" + schema::detail::shown_real(s.hi * 2 + 1, false) + ", 0]");
  out.push_back("[" + schema::detail::shown_real(s.lo - 1, false) + ", 0]");
  std::string too_many = "[";
  for (std::size_t k = 0; k < 2 * s.max_items + 2; ++k) too_many += (k ? ", 0" : "0");
  out.push_back(too_many + "]");
  return out;
}

// A valid value different from `field`, as text, from the key's spec. `variant` picks one of a
// few candidates (cross-field rules may refuse one).
template <class T>
std::string changed_text(const schema::Real& s, const T& field, int variant) {
  const double fractions[] = {0.37, 0.05, 0.011, 0.0013, 0.6, 0.501, 0.0001};
  const double lo = s.lo, hi = s.hi;
  double v = lo + (hi - lo) * fractions[variant % 7];
  if (static_cast<T>(v) == field) v = lo + (hi - lo) * 0.5;
  return schema::detail::real_text(v, std::is_same_v<T, float>);
}
template <class T>
std::string changed_text(const schema::Int& s, const T& field, int variant) {
  const long long candidates[] = {s.lo + 1, s.lo + 2, s.lo + 7, s.lo + (s.hi - s.lo) / 3, s.lo};
  long long v = candidates[variant % 5];
  if (v > s.hi) v = s.hi;
  if (static_cast<T>(v) == field) v = v == s.lo ? s.lo + 1 : s.lo;
  return std::to_string(v);
}
inline std::string changed_text(const schema::Flag&, bool field, int) {
  return field ? "false" : "true";
}
template <class E>
std::string changed_text(const schema::Choice<E>& s, E field, int variant) {
  std::vector<std::string_view> others;
  for (const auto& [name, value] : s.names) {
    if (value != field) others.push_back(name);
  }
  return std::string(others[static_cast<std::size_t>(variant) % others.size()]);
}
template <class T>
std::string changed_text(const schema::List& s, const T& field, int variant) {
  T changed = field;
  using Item = schema::detail::item_t<T>;
  if (changed.empty()) changed.resize(1);
  auto& first = changed.front();
  if constexpr (schema::detail::is_pair_v<Item>) {
    auto& [a, b] = first;
    using A = std::remove_cvref_t<decltype(a)>;
    using B = std::remove_cvref_t<decltype(b)>;
    a = static_cast<A>(static_cast<double>(a) == s.lo ? s.lo + 1 : s.lo);
    if (variant % 2 == 1) b = static_cast<B>(static_cast<double>(b) == s.hi ? s.lo : s.hi);
  } else {
    first = static_cast<Item>(static_cast<double>(first) == s.lo + 1 ? s.lo + 2 : s.lo + 1);
    if (variant % 2 == 1 && changed.size() < s.max_items) changed.push_back(first);
  }
  return schema::value_text(s, changed);
}

std::string usage_error_of(TrainConfig& c, const std::string& key, const std::string& text) {
  try {
    apply_value(c, key, text, "--" + key);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

TEST(SchemaWalk, EveryKeyRefusesValuesOutsideItsRangeNamingTheKeyAndRange) {
  int keys = 0;
  for_each_train_param(kDefaults, [&](ParamGroup, const auto& spec, const auto& field) {
    ++keys;
    const std::string key(spec.key);
    for (const std::string& bad : outside_texts(spec)) {
      TrainConfig c;
      const std::string before = value_texts(c).at(key);
      const std::string message = usage_error_of(c, key, bad);
      EXPECT_NE(message.find("--" + key + ": " + key + " = '"), std::string::npos)
          << key << " = '" << bad << "' gave: " << message;
      EXPECT_NE(message.find(schema::range_text(spec, field)), std::string::npos) << message;
      EXPECT_EQ(value_texts(c).at(key), before) << key << ": a refused value changed the field";
    }
  });
  EXPECT_GT(keys, 60);
}

TEST(SchemaWalk, EveryKeyChangedRoundTripsThroughToml) {
  for_each_train_param(kDefaults, [&](ParamGroup, const auto& spec, const auto& field) {
    const std::string key(spec.key);
    TrainConfig c;
    const std::string text = changed_text(spec, field, 0);
    apply_value(c, key, text, "test");
    const std::string written = value_texts(c).at(key);
    ASSERT_NE(written, value_texts(TrainConfig{}).at(key)) << key << ": " << text;
    TrainConfig loaded;
    apply_toml_text(loaded, to_toml(c), "written.toml");
    EXPECT_EQ(value_texts(loaded), value_texts(c)) << key;
    EXPECT_EQ(to_toml(loaded), to_toml(c)) << key;
  });
}

// An actor export carrying `params`, as the trainer writes it.
ActorExport export_with(const envs::FormationParams& params) {
  ActorExport a;
  a.num_robots = params.num_robots;
  a.observation_dim = 2 * params.num_robots + 4;
  a.observation_layout = "test";
  for (int i = 0; i < a.num_robots; ++i) {
    const MlpShape shape{{a.observation_dim, 2}, {Activation::tanh}};
    a.shapes.push_back(shape);
    a.params.emplace_back(static_cast<std::size_t>(param_count(shape)), 0.25F);
    a.action_scale.push_back(params.v_max);
  }
  a.env_params = envs::param_texts(params);
  return a;
}

TEST(SchemaWalk, EveryEnvKeyChangedSurvivesActorBin) {
  int keys = 0;
  envs::for_each_param(kEnvDefaults, [&](const auto& spec, const auto& field) {
    ++keys;
    const std::string key(spec.key);
    // Keys whose change needs a context to pass the cross-field rules.
    envs::FormationParams base;
    if (key == "edges") {
      base.graph = envs::GraphKind::custom;
      base.edges = {{0, 1}, {1, 2}, {2, 3}, {3, 0}};
    }
    if (key == "robots") base.offsets = envs::circle_offsets(3, 2.0F);
    if (key == "actuation-latency-min-steps") base.deploy.actuation_latency_max_steps = 10;
    bool tried = false;
    for (int variant = 0; variant < 7 && !tried; ++variant) {
      std::map<std::string, std::string> texts = envs::param_texts(base);
      std::string text = changed_text(spec, field, variant);
      if (key == "edges") text = "[0, 1, 1, 2, 2, 3, 3, 0, 0, 2]";
      if (key == "robots") text = "3";
      texts[key] = text;
      envs::FormationParams changed;
      try {
        changed = envs::params_from_texts(texts, "test");
      } catch (const std::invalid_argument&) {
        continue;  // refused by a cross-field rule: try another value
      }
      tried = true;
      const ActorExport loaded =
          actor_export_from_bytes(actor_export_bytes(export_with(changed)), "actor.bin");
      const envs::FormationParams back = envs::params_from_texts(loaded.env_params, "actor.bin");
      EXPECT_EQ(envs::param_texts(back), envs::param_texts(changed)) << key;
      EXPECT_NE(envs::param_texts(back).at(key), envs::param_texts(base).at(key)) << key;
    }
    EXPECT_TRUE(tried) << key << ": no changed value passed validate()";
  });
  EXPECT_GT(keys, 30);
}

TEST(SchemaWalk, ActorBinStoresEachEnvKeyOnce) {
  const ActorExport a = export_with(envs::FormationParams{});
  std::size_t keys = 0;
  envs::for_each_param(kEnvDefaults, [&](const auto& spec, const auto&) {
    ++keys;
    EXPECT_EQ(a.env_params.count(std::string(spec.key)), 1U) << spec.key;
  });
  EXPECT_EQ(a.env_params.size(), keys);
}

TEST(SchemaWalk, KeysAreUniqueAcrossSchemas) {
  std::map<std::string, int> seen;
  for_each_train_param(kDefaults, [&](ParamGroup, const auto& spec, const auto&) {
    EXPECT_EQ(++seen[std::string(spec.key)], 1) << spec.key << " is spelled twice";
  });
}

}  // namespace
}  // namespace formation::trainer
