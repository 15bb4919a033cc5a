// The environment parameters of an actor export (ActorExport::env_params, text key -> value)
// read back into envs::FormationParams. Keys and value syntax follow the env section of the
// trainer's parameter table (`formation train --print-config`): numbers, bare or quoted words,
// flat lists "[a, b, c]". Floats are written with 9 significant digits, which round-trips them.
#include "formation/deploy/export_params.h"

#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/deploy/agent_model.h"

namespace formation::deploy {
namespace {

std::string num(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  return buf;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\"'");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\"'");
  return s.substr(b, e - b + 1);
}

float parse_float(const std::string& key, const std::string& raw) {
  const std::string text = trim(raw);
  std::size_t used = 0;
  float v = 0.0F;
  try {
    v = std::stof(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) {
    throw std::invalid_argument("env parameter " + key + " = '" + raw + "' is not a number");
  }
  return v;
}

int parse_int(const std::string& key, const std::string& raw) {
  const std::string text = trim(raw);
  std::size_t used = 0;
  int v = 0;
  try {
    v = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) {
    throw std::invalid_argument("env parameter " + key + " = '" + raw + "' is not an integer");
  }
  return v;
}

// "[a, b, c]" or "a, b, c" -> {"a", "b", "c"}; "[]" or "" -> {}.
std::vector<std::string> list_items(const std::string& raw) {
  std::string text = trim(raw);
  if (!text.empty() && text.front() == '[') text.erase(0, 1);
  if (!text.empty() && text.back() == ']') text.pop_back();
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = text.find(',', start);
    const std::string item = trim(text.substr(start, comma == std::string::npos ? std::string::npos
                                                                                : comma - start));
    if (!item.empty()) out.push_back(item);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string list_text(const std::vector<std::string>& items) {
  std::string out = "[";
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (k > 0) out.append(", ");
    out.append(items[k]);
  }
  out.push_back(']');
  return out;
}

const char* graph_name(envs::GraphKind g) {
  switch (g) {
    case envs::GraphKind::ring: return "ring";
    case envs::GraphKind::complete: return "complete";
    case envs::GraphKind::line: return "line";
    case envs::GraphKind::star: return "star";
    case envs::GraphKind::custom: return "custom";
  }
  return "?";
}

const char* reference_name(envs::ReferenceKind k) {
  switch (k) {
    case envs::ReferenceKind::static_point: return "static";
    case envs::ReferenceKind::line: return "line";
    case envs::ReferenceKind::circle: return "circle";
  }
  return "?";
}

}  // namespace

std::map<std::string, std::string> env_params_of(const envs::FormationParams& p) {
  std::map<std::string, std::string> m;
  m["robots"] = std::to_string(p.num_robots);
  m["dt"] = num(p.dt);
  m["hand-offset"] = num(p.hand_offset);
  m["v-max"] = num(p.v_max);
  m["omega-max"] = num(p.omega_max);
  m["graph"] = graph_name(p.graph);
  std::vector<std::string> items;
  for (const envs::Edge& e : p.edges) {
    items.push_back(std::to_string(e.a));
    items.push_back(std::to_string(e.b));
  }
  m["edges"] = list_text(items);
  items.clear();
  for (const envs::Vec2& f : p.offsets) {
    items.push_back(num(f.x));
    items.push_back(num(f.y));
  }
  m["offsets"] = list_text(items);
  m["consensus-gain"] = num(p.consensus_gain);
  m["reference-gain"] = num(p.reference_gain);
  items.clear();
  for (int i : p.informed) items.push_back(std::to_string(i));
  m["informed"] = list_text(items);
  m["reference"] = reference_name(p.reference.kind);
  m["reference-x0"] = num(p.reference.x0);
  m["reference-y0"] = num(p.reference.y0);
  m["reference-theta0"] = num(p.reference.theta0);
  m["reference-vx"] = num(p.reference.vx);
  m["reference-vy"] = num(p.reference.vy);
  m["reference-radius"] = num(p.reference.radius);
  m["reference-angular-speed"] = num(p.reference.angular_speed);
  m["reference-phase"] = num(p.reference.phase);
  m["sensing-radius"] = num(p.sensing_radius);
  m["horizon"] = std::to_string(p.horizon);
  return m;
}

envs::FormationParams formation_params_from_export(const ActorExport& a) {
  envs::FormationParams p;
  auto get = [&a](const char* key) -> const std::string& { return env_param(a, key); };
  auto real = [&](const char* key) { return parse_float(key, get(key)); };
  p.num_robots = parse_int("robots", get("robots"));
  p.dt = real("dt");
  p.hand_offset = real("hand-offset");
  p.v_max = real("v-max");
  p.omega_max = real("omega-max");
  const std::string graph = trim(get("graph"));
  if (graph == "ring") p.graph = envs::GraphKind::ring;
  else if (graph == "complete") p.graph = envs::GraphKind::complete;
  else if (graph == "line") p.graph = envs::GraphKind::line;
  else if (graph == "star") p.graph = envs::GraphKind::star;
  else if (graph == "custom") p.graph = envs::GraphKind::custom;
  else throw std::invalid_argument("env parameter graph = '" + graph +
                                   "' is not one of ring, complete, line, star, custom");
  const std::vector<std::string> edges = list_items(get("edges"));
  if (edges.size() % 2 != 0) {
    throw std::invalid_argument("env parameter edges = '" + get("edges") +
                                "' is not a list of index pairs a0, b0, a1, b1, ...");
  }
  p.edges.clear();
  for (std::size_t k = 0; k < edges.size(); k += 2) {
    p.edges.push_back({parse_int("edges", edges[k]), parse_int("edges", edges[k + 1])});
  }
  const std::vector<std::string> offsets = list_items(get("offsets"));
  if (offsets.size() % 2 != 0) {
    throw std::invalid_argument("env parameter offsets = '" + get("offsets") +
                                "' is not a list of pairs x0, y0, x1, y1, ...");
  }
  p.offsets.clear();
  for (std::size_t k = 0; k < offsets.size(); k += 2) {
    p.offsets.push_back({parse_float("offsets", offsets[k]), parse_float("offsets", offsets[k + 1])});
  }
  p.consensus_gain = real("consensus-gain");
  p.reference_gain = real("reference-gain");
  p.informed.clear();
  for (const std::string& i : list_items(get("informed"))) p.informed.push_back(parse_int("informed", i));
  const std::string kind = trim(get("reference"));
  if (kind == "static") p.reference.kind = envs::ReferenceKind::static_point;
  else if (kind == "line") p.reference.kind = envs::ReferenceKind::line;
  else if (kind == "circle") p.reference.kind = envs::ReferenceKind::circle;
  else throw std::invalid_argument("env parameter reference = '" + kind +
                                   "' is not one of static, line, circle");
  p.reference.x0 = real("reference-x0");
  p.reference.y0 = real("reference-y0");
  p.reference.theta0 = real("reference-theta0");
  p.reference.vx = real("reference-vx");
  p.reference.vy = real("reference-vy");
  p.reference.radius = real("reference-radius");
  p.reference.angular_speed = real("reference-angular-speed");
  p.reference.phase = real("reference-phase");
  p.sensing_radius = real("sensing-radius");
  p.horizon = parse_int("horizon", get("horizon"));
  envs::validate(p);
  return p;
}

}  // namespace formation::deploy
