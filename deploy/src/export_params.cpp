// The environment parameters of an actor export (ActorExport::env_params, text key -> value)
// read back into envs::FormationParams. Numbers are written with 9 significant digits, which
// round-trips every float exactly. The trainer writes them with env_params_of itself; the export
// may carry more keys (the trainer's own), which are ignored.
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>

#include "formation/deploy/agent_model.h"
#include "formation/deploy/export_params.h"

namespace formation::deploy {
namespace {

std::string num(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  return buf;
}

float parse_float(const std::string& key, const std::string& text) {
  std::size_t used = 0;
  float v = 0.0F;
  try {
    v = std::stof(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) {
    throw std::invalid_argument("env parameter " + key + " = '" + text + "' is not a number");
  }
  return v;
}

int parse_int(const std::string& key, const std::string& text) {
  std::size_t used = 0;
  int v = 0;
  try {
    v = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) {
    throw std::invalid_argument("env parameter " + key + " = '" + text + "' is not an integer");
  }
  return v;
}

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> out;
  if (text.empty()) return out;
  std::string item;
  std::istringstream in(text);
  while (std::getline(in, item, sep)) out.push_back(item);
  return out;
}

std::string join(const std::vector<std::string>& items, char sep) {
  std::string out;
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (k > 0) out.push_back(sep);
    out.append(items[k]);
  }
  return out;
}

const char* graph_name(envs::GraphKind g) {
  switch (g) {
    case envs::GraphKind::ring:
      return "ring";
    case envs::GraphKind::complete:
      return "complete";
    case envs::GraphKind::line:
      return "line";
    case envs::GraphKind::star:
      return "star";
    case envs::GraphKind::custom:
      return "custom";
  }
  return "?";
}

const char* reference_name(envs::ReferenceKind k) {
  switch (k) {
    case envs::ReferenceKind::static_point:
      return "static";
    case envs::ReferenceKind::line:
      return "line";
    case envs::ReferenceKind::circle:
      return "circle";
  }
  return "?";
}

}  // namespace

std::map<std::string, std::string> env_params_of(const envs::FormationParams& p) {
  std::map<std::string, std::string> m;
  m["num_robots"] = std::to_string(p.num_robots);
  m["dt"] = num(p.dt);
  m["hand_offset"] = num(p.hand_offset);
  m["v_max"] = num(p.v_max);
  m["omega_max"] = num(p.omega_max);
  m["graph"] = graph_name(p.graph);
  std::vector<std::string> items;
  for (const envs::Edge& e : p.edges)
    items.push_back(std::to_string(e.a) + "," + std::to_string(e.b));
  m["edges"] = join(items, ';');
  items.clear();
  for (const envs::Vec2& f : p.offsets) items.push_back(num(f.x) + "," + num(f.y));
  m["offsets"] = join(items, ';');
  m["consensus_gain"] = num(p.consensus_gain);
  m["reference_gain"] = num(p.reference_gain);
  items.clear();
  for (int i : p.informed) items.push_back(std::to_string(i));
  m["informed"] = join(items, ',');
  m["reference.kind"] = reference_name(p.reference.kind);
  m["reference.x0"] = num(p.reference.x0);
  m["reference.y0"] = num(p.reference.y0);
  m["reference.theta0"] = num(p.reference.theta0);
  m["reference.vx"] = num(p.reference.vx);
  m["reference.vy"] = num(p.reference.vy);
  m["reference.radius"] = num(p.reference.radius);
  m["reference.angular_speed"] = num(p.reference.angular_speed);
  m["reference.phase"] = num(p.reference.phase);
  m["sensing_radius"] = num(p.sensing_radius);
  m["horizon"] = std::to_string(p.horizon);
  return m;
}

envs::FormationParams formation_params_from_export(const ActorExport& a) {
  envs::FormationParams p;
  auto get = [&a](const char* key) -> const std::string& { return env_param(a, key); };
  p.num_robots = parse_int("num_robots", get("num_robots"));
  p.dt = parse_float("dt", get("dt"));
  p.hand_offset = parse_float("hand_offset", get("hand_offset"));
  p.v_max = parse_float("v_max", get("v_max"));
  p.omega_max = parse_float("omega_max", get("omega_max"));
  const std::string graph = get("graph");
  if (graph == "ring")
    p.graph = envs::GraphKind::ring;
  else if (graph == "complete")
    p.graph = envs::GraphKind::complete;
  else if (graph == "line")
    p.graph = envs::GraphKind::line;
  else if (graph == "star")
    p.graph = envs::GraphKind::star;
  else if (graph == "custom")
    p.graph = envs::GraphKind::custom;
  else
    throw std::invalid_argument("env parameter graph = '" + graph +
                                "' is not one of ring, complete, line, star, custom");
  p.edges.clear();
  for (const std::string& e : split(get("edges"), ';')) {
    const std::vector<std::string> ab = split(e, ',');
    if (ab.size() != 2) throw std::invalid_argument("env parameter edges: '" + e + "' is not a,b");
    p.edges.push_back({parse_int("edges", ab[0]), parse_int("edges", ab[1])});
  }
  p.offsets.clear();
  for (const std::string& f : split(get("offsets"), ';')) {
    const std::vector<std::string> xy = split(f, ',');
    if (xy.size() != 2)
      throw std::invalid_argument("env parameter offsets: '" + f + "' is not x,y");
    p.offsets.push_back({parse_float("offsets", xy[0]), parse_float("offsets", xy[1])});
  }
  p.consensus_gain = parse_float("consensus_gain", get("consensus_gain"));
  p.reference_gain = parse_float("reference_gain", get("reference_gain"));
  p.informed.clear();
  for (const std::string& i : split(get("informed"), ','))
    p.informed.push_back(parse_int("informed", i));
  const std::string kind = get("reference.kind");
  if (kind == "static")
    p.reference.kind = envs::ReferenceKind::static_point;
  else if (kind == "line")
    p.reference.kind = envs::ReferenceKind::line;
  else if (kind == "circle")
    p.reference.kind = envs::ReferenceKind::circle;
  else
    throw std::invalid_argument("env parameter reference.kind = '" + kind +
                                "' is not one of static, line, circle");
  p.reference.x0 = parse_float("reference.x0", get("reference.x0"));
  p.reference.y0 = parse_float("reference.y0", get("reference.y0"));
  p.reference.theta0 = parse_float("reference.theta0", get("reference.theta0"));
  p.reference.vx = parse_float("reference.vx", get("reference.vx"));
  p.reference.vy = parse_float("reference.vy", get("reference.vy"));
  p.reference.radius = parse_float("reference.radius", get("reference.radius"));
  p.reference.angular_speed =
      parse_float("reference.angular_speed", get("reference.angular_speed"));
  p.reference.phase = parse_float("reference.phase", get("reference.phase"));
  p.sensing_radius = parse_float("sensing_radius", get("sensing_radius"));
  p.horizon = parse_int("horizon", get("horizon"));
  envs::validate(p);
  return p;
}

}  // namespace formation::deploy
