#include "formation/envs/formation_params.h"

#include "formation/envs/formation_params_schema.h"
#include "formation/envs/robot_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string>

namespace formation::envs {

namespace {

std::string num(double value) { return format_value(value); }

[[noreturn]] void fail(const std::string& message) { throw std::invalid_argument(message); }

}  // namespace

std::string format_value(double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", value);
  // Prefer the short form when it round-trips in float (what the user typed, mostly).
  char short_buf[64];
  std::snprintf(short_buf, sizeof short_buf, "%g", value);
  if (static_cast<float>(std::strtod(short_buf, nullptr)) == static_cast<float>(value)) {
    return short_buf;
  }
  return buf;
}

namespace {

std::string edge_text(const Edge& e) {
  std::string text = "(";  // built up piecewise: GCC 12 warns falsely on "(" + std::string
  text += std::to_string(e.a);
  text += ", ";
  text += std::to_string(e.b);
  text += ")";
  return text;
}

// Edges of a built-in kind; custom edges are returned as given (validated separately).
std::vector<Edge> built_in_edges(GraphKind kind, int n) {
  std::vector<Edge> edges;
  switch (kind) {
    case GraphKind::ring:
      for (int i = 0; i + 1 < n; ++i) edges.push_back({i, i + 1});
      if (n > 2) edges.push_back({n - 1, 0});
      break;
    case GraphKind::complete:
      for (int i = 0; i < n; ++i) {
        for (int j = i + 1; j < n; ++j) edges.push_back({i, j});
      }
      break;
    case GraphKind::line:
      for (int i = 0; i + 1 < n; ++i) edges.push_back({i, i + 1});
      break;
    case GraphKind::star:
      for (int i = 1; i < n; ++i) edges.push_back({0, i});
      break;
    case GraphKind::custom:
      break;
  }
  return edges;
}

void validate_edges(const std::vector<Edge>& edges, int n) {
  if (edges.empty()) fail("edges: empty (a custom graph needs at least one edge)");
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const Edge& edge = edges[e];
    for (int end : {edge.a, edge.b}) {
      if (end < 0 || end >= n) {
        fail("edges: edge " + edge_text(edge) + " names robot " + std::to_string(end) +
             ", outside the valid range 0.." + std::to_string(n - 1));
      }
    }
    if (edge.a == edge.b) fail("edges: edge " + edge_text(edge) + " is a self loop");
    for (std::size_t f = 0; f < e; ++f) {
      const Edge& other = edges[f];
      if ((other.a == edge.a && other.b == edge.b) || (other.a == edge.b && other.b == edge.a)) {
        fail("edges: edge " + edge_text(edge) + " appears twice");
      }
    }
  }
}

// The first robot not reachable from robot 0, or -1 when the graph is connected.
int first_unreachable(const std::vector<Edge>& edges, int n) {
  if (n < 1) return -1;
  std::vector<std::uint8_t> reached(static_cast<std::size_t>(n), 0);
  reached[0] = 1;
  for (bool grew = true; grew;) {
    grew = false;
    for (const Edge& e : edges) {
      const auto a = static_cast<std::size_t>(e.a);
      const auto b = static_cast<std::size_t>(e.b);
      if (reached[a] != reached[b]) {
        reached[a] = reached[b] = 1;
        grew = true;
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    if (reached[static_cast<std::size_t>(i)] == 0) return i;
  }
  return -1;
}

}  // namespace

std::string_view to_string(GraphKind kind) { return schema::name_of(graph_kind_names, kind); }

std::string_view to_string(ReferenceKind kind) {
  return schema::name_of(reference_kind_names, kind);
}

ReferencePoint reference_at(const ReferenceParams& r, double t) {
  ReferencePoint p;
  switch (r.kind) {
    case ReferenceKind::static_point:
      p = {r.x0, r.y0, r.theta0, 0.0F, 0.0F, 0.0F};
      break;
    case ReferenceKind::line:
      p = {static_cast<float>(static_cast<double>(r.x0) + static_cast<double>(r.vx) * t),
           static_cast<float>(static_cast<double>(r.y0) + static_cast<double>(r.vy) * t),
           r.theta0,
           r.vx,
           r.vy,
           0.0F};
      break;
    case ReferenceKind::circle: {
      const double w = static_cast<double>(r.angular_speed);
      const double angle = static_cast<double>(r.phase) + w * t;
      const double rad = static_cast<double>(r.radius);
      const double heading = std::remainder(static_cast<double>(r.theta0) + w * t, 2.0 * M_PI);
      p = {static_cast<float>(static_cast<double>(r.x0) + rad * std::cos(angle)),
           static_cast<float>(static_cast<double>(r.y0) + rad * std::sin(angle)),
           static_cast<float>(heading),
           static_cast<float>(-rad * w * std::sin(angle)),
           static_cast<float>(rad * w * std::cos(angle)),
           r.angular_speed};
      break;
    }
  }
  // remainder() may return exactly -pi; the model's angles live in (-pi, pi].
  if (p.theta <= -3.14159265358979323846F) p.theta += 6.28318530717958647692F;
  return p;
}

ReferencePoint reference_for_step(const ReferenceParams& reference, double t, double dt) {
  ReferencePoint now = reference_at(reference, t);
  if (reference.kind == ReferenceKind::static_point) return now;
  const ReferencePoint later = reference_at(reference, t + dt);
  double turn = static_cast<double>(later.theta) - static_cast<double>(now.theta);
  turn = std::remainder(turn, 2.0 * M_PI);
  now.vx = static_cast<float>((static_cast<double>(later.x) - static_cast<double>(now.x)) / dt);
  now.vy = static_cast<float>((static_cast<double>(later.y) - static_cast<double>(now.y)) / dt);
  now.omega = static_cast<float>(turn / dt);
  return now;
}

std::vector<Vec2> table2_offsets() {
  return {{1.5F, 1.5F}, {-1.5F, 1.5F}, {1.5F, -1.5F}, {-1.5F, -1.5F}};
}

std::vector<Vec2> circle_offsets(int num_robots, float radius) {
  std::vector<Vec2> offsets;
  for (int i = 0; i < num_robots; ++i) {
    const double a = 2.0 * M_PI * i / num_robots;
    offsets.push_back({static_cast<float>(static_cast<double>(radius) * std::cos(a)),
                       static_cast<float>(static_cast<double>(radius) * std::sin(a))});
  }
  return offsets;
}

std::vector<Edge> graph_edges(const FormationParams& params) {
  if (params.graph == GraphKind::custom) return params.edges;
  return built_in_edges(params.graph, params.num_robots);
}

void validate(const FormationParams& p) {
  schema::check_ranges(p, [](const auto& params, auto&& visit) { for_each_param(params, visit); });
  const int n = p.num_robots;
  // One step turns at most 1 rad (57 degrees): the integration's small-angle polynomials
  // (robot_model.h) are exact to float rounding there, and a P3DX turns far less.
  if (!(static_cast<double>(p.dt) * static_cast<double>(p.omega_max) <= 1.0)) {
    fail("omega-max: dt * omega-max = " +
         num(static_cast<double>(p.dt) * static_cast<double>(p.omega_max)) +
         " is outside the valid range (0, 1] (at most 1 rad of turn per step)");
  }
  const DeployEffects& fx = p.deploy;
  if (fx.actuation_scale_min > fx.actuation_scale_max) {
    fail("actuation-scale-min: " + num(fx.actuation_scale_min) +
         " is outside the valid range (0, actuation-scale-max = " + num(fx.actuation_scale_max) +
         "]");
  }
  // A scale above 1 turns the robot faster than omega-max: the same bound on the turn per step.
  const double scaled_turn = static_cast<double>(p.dt) * static_cast<double>(p.omega_max) *
                             static_cast<double>(fx.actuation_scale_max);
  if (!(scaled_turn <= 1.0)) {
    fail("actuation-scale-max: dt * omega-max * actuation-scale-max = " + num(scaled_turn) +
         " is outside the valid range (0, 1] (at most 1 rad of turn per step)");
  }
  if (fx.actuation_latency_min_steps > fx.actuation_latency_max_steps) {
    fail("actuation-latency-min-steps: " + std::to_string(fx.actuation_latency_min_steps) +
         " is outside the valid range [0, actuation-latency-max-steps = " +
         std::to_string(fx.actuation_latency_max_steps) + "]");
  }

  if (static_cast<int>(p.offsets.size()) != n) {
    fail("offsets: " + std::to_string(p.offsets.size()) +
         " entries for robots = " + std::to_string(n) + " (need exactly one per robot)");
  }
  for (int i = 0; i < n; ++i) {
    const Vec2& fi = p.offsets[static_cast<std::size_t>(i)];
    for (int j = 0; j < i; ++j) {
      const Vec2& fj = p.offsets[static_cast<std::size_t>(j)];
      if (fi.x == fj.x && fi.y == fj.y) {
        fail("offsets: robots " + std::to_string(j) + " and " + std::to_string(i) +
             " share the offset (" + num(fi.x) + ", " + num(fi.y) + ") (offsets must be distinct)");
      }
    }
  }

  if (p.graph == GraphKind::custom) {
    validate_edges(p.edges, n);
  } else if (!p.edges.empty()) {
    fail("edges: " + std::to_string(p.edges.size()) +
         " entries given but graph is not custom (edges are read only for graph = custom)");
  }
  const std::vector<Edge> edges = graph_edges(p);
  const int lost = first_unreachable(edges, n);
  if (lost >= 0) {
    fail("graph: disconnected (robot " + std::to_string(lost) +
         " cannot reach robot 0); the communication graph must be connected");
  }

  for (std::size_t a = 0; a < p.informed.size(); ++a) {
    const int i = p.informed[a];
    if (i >= n) {
      fail("informed: robot " + std::to_string(i) + " is outside the valid range 0.." +
           std::to_string(n - 1));
    }
    for (std::size_t b = 0; b < a; ++b) {
      if (p.informed[b] == i) fail("informed: robot " + std::to_string(i) + " is listed twice");
    }
  }
  // Stability: the update s <- (I - dt (kappa L + kappa0 B)) s + ... has a nonnegative iteration
  // matrix with rows summing to at most 1 when dt (kappa deg_i + kappa0 b_i) < 1 for every robot:
  // each new estimate is then a convex combination of its own, its neighbours' and the
  // reference, so the estimates converge without overshoot (and the wrapped heading differences
  // stay meaningful). It implies the weaker spectral bound dt lambda_max(kappa L + kappa0 B) < 2.
  std::vector<int> degree(static_cast<std::size_t>(n), 0);
  for (const Edge& e : edges) {
    ++degree[static_cast<std::size_t>(e.a)];
    ++degree[static_cast<std::size_t>(e.b)];
  }
  for (int i = 0; i < n; ++i) {
    const bool informed = std::find(p.informed.begin(), p.informed.end(), i) != p.informed.end();
    const double rate =
        static_cast<double>(p.dt) *
        (static_cast<double>(p.consensus_gain) * degree[static_cast<std::size_t>(i)] +
         (informed ? static_cast<double>(p.reference_gain) : 0.0));
    if (!(rate < 1.0)) {
      fail("consensus-gain: dt * (consensus-gain * degree + reference-gain * informed) = " +
           num(rate) + " for robot " + std::to_string(i) + " (degree " +
           std::to_string(degree[static_cast<std::size_t>(i)]) +
           ") is outside the stable range [0, 1)");
    }
  }

  const ReferenceParams& r = p.reference;
  if (r.kind == ReferenceKind::circle) {
    if (!(r.radius > 0.0F)) {
      fail("reference-radius: " + num(r.radius) +
           " is outside the valid range (0, 1e+06] (reference = circle)");
    }
    if (!(std::fabs(r.angular_speed) * p.dt < 1.0F)) {
      fail("reference-angular-speed: " + num(r.angular_speed) +
           " is outside the valid range |w| * dt < 1");
    }
  }

  if (p.r_col > p.r_safe) {
    fail("r-col: " + num(p.r_col) + " is outside the valid range (0, r-safe = " + num(p.r_safe) +
         "]");
  }
  // A start with every pair >= initial-min-distance must exist: a square grid of
  // ceil(sqrt(N))^2 points with that spacing fits in the box.
  const int per_side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const double needed = 0.5 * static_cast<double>(p.initial_min_distance) * (per_side - 1);
  if (static_cast<double>(p.initial_half_width) < needed) {
    fail("initial-half-width: " + num(p.initial_half_width) + " is outside the valid range [" +
         num(needed) + ", 10000] for robots = " + std::to_string(n) +
         " and initial-min-distance = " + num(p.initial_min_distance));
  }
  // Every attempt draws 3N words from the episode's lane, which owns 2^20 Philox blocks
  // (4 words each, see kEpisodeCounterShift): the attempts must fit, or episodes would overlap.
  const int max_attempts = std::min(100000, (4 << 20) / (3 * n));
  if (p.max_initial_attempts > max_attempts) {
    fail("max-initial-attempts: " + std::to_string(p.max_initial_attempts) +
         " is outside the valid range [1, " + std::to_string(max_attempts) +
         "] for robots = " + std::to_string(n));
  }
}

std::map<std::string, std::string> param_texts(const FormationParams& params) {
  std::map<std::string, std::string> texts;
  for_each_param(params, [&](const auto& spec, const auto& field) {
    texts.emplace(spec.key, schema::value_text(spec, field));
  });
  return texts;
}

FormationParams params_from_texts(const std::map<std::string, std::string>& texts,
                                  const std::string& where) {
  FormationParams params;
  std::size_t known = 0;
  std::vector<std::string_view> may_be_missing;
  for_each_deploy_effect_param(
      params.deploy, [&](const auto& spec, const auto&) { may_be_missing.push_back(spec.key); });
  for (const std::string_view key : keys_added_after_first_exports) may_be_missing.push_back(key);
  for_each_param(params, [&](const auto& spec, auto& field) {
    const auto it = texts.find(std::string(spec.key));
    if (it == texts.end()) {
      if (std::find(may_be_missing.begin(), may_be_missing.end(), spec.key) !=
          may_be_missing.end()) {
        return;  // written before the key existed: the default, off
      }
      fail(where + ": " + std::string(spec.key) + ": missing");
    }
    ++known;
    try {
      schema::parse_value(spec, field, it->second);
    } catch (const schema::InvalidValue& e) {
      fail(where + ": " + e.what());
    }
  });
  if (known != texts.size()) {
    for (const auto& entry : texts) {
      const std::string& key = entry.first;  // a structured binding: Clang 14 cannot capture it
      bool in_schema = false;
      for_each_param(params, [&](const auto& spec, const auto&) { in_schema |= spec.key == key; });
      if (!in_schema) fail(where + ": unknown environment key '" + key.substr(0, 64) + "'");
    }
  }
  try {
    validate(params);
  } catch (const std::invalid_argument& e) {
    fail(where + ": " + e.what());
  }
  return params;
}

FormationModel make_model(const FormationParams& params) {
  validate(params);
  FormationModel m;
  m.params = params;
  m.num_robots = params.num_robots;
  const int n = params.num_robots;
  m.observation_dim = observation_dim(params);
  m.edges = graph_edges(params);
  std::vector<std::vector<int>> adjacency(static_cast<std::size_t>(n));
  for (const Edge& e : m.edges) {
    adjacency[static_cast<std::size_t>(e.a)].push_back(e.b);
    adjacency[static_cast<std::size_t>(e.b)].push_back(e.a);
  }
  m.neighbour_begin.push_back(0);
  for (auto& list : adjacency) {
    std::sort(list.begin(), list.end());
    m.degree.push_back(static_cast<int>(list.size()));
    m.neighbours.insert(m.neighbours.end(), list.begin(), list.end());
    m.neighbour_begin.push_back(static_cast<int>(m.neighbours.size()));
  }
  m.informed.assign(static_cast<std::size_t>(n), 0);
  for (int i : params.informed) m.informed[static_cast<std::size_t>(i)] = 1;
  for (int i = 0; i < n; ++i) {
    m.informed_gain.push_back(m.informed[static_cast<std::size_t>(i)] ? params.reference_gain
                                                                      : 0.0F);
  }
  for (int t = 0; t <= params.horizon; ++t) {
    m.reference_table.push_back(reference_for_step(
        params.reference, static_cast<double>(t) * static_cast<double>(params.dt),
        static_cast<double>(params.dt)));
  }
  return m;
}

}  // namespace formation::envs
