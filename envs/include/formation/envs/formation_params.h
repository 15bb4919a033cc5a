// Every parameter of one formation (design.md §1) and the immutable model derived from it.
//
// FormationParams is plain data with the defaults of design.md; every [assumed] choice of the
// design card is one of its fields. validate() checks it and throws std::invalid_argument with a
// one-line message naming the key, the bad value and the valid range. make_model() validates and
// derives what the step needs (adjacency lists, degrees, informed gains, the reference table).
//
// Robots are numbered from 0 everywhere (edges, informed robots, messages).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace formation::envs {

struct Vec2 {
  float x = 0.0F;
  float y = 0.0F;
};

// Undirected communication graph G = (N, E).
enum class GraphKind : std::uint8_t {
  ring,      // 0-1-2-...-(N-1)-0 (the default; for N = 2 the single edge 0-1)
  complete,  // every pair
  line,      // 0-1-2-...-(N-1)
  star,      // robot 0 is the hub
  custom,    // FormationParams::edges
};

inline constexpr std::pair<std::string_view, GraphKind> graph_kind_names[] = {
    {"ring", GraphKind::ring},
    {"complete", GraphKind::complete},
    {"line", GraphKind::line},
    {"star", GraphKind::star},
    {"custom", GraphKind::custom}};
std::string_view to_string(GraphKind kind);

struct Edge {
  int a = 0;
  int b = 0;
};

// The formation reference s^r(t) = (x_c, y_c, theta_c) [assumed: static by default].
enum class ReferenceKind : std::uint8_t {
  static_point,  // (x0, y0, theta0) forever
  line,          // centre (x0 + vx t, y0 + vy t), heading theta0
  circle,        // centre (x0 + R cos(phase + w t), y0 + R sin(phase + w t)), heading theta0 + w t
};

inline constexpr std::pair<std::string_view, ReferenceKind> reference_kind_names[] = {
    {"static", ReferenceKind::static_point},
    {"line", ReferenceKind::line},
    {"circle", ReferenceKind::circle}};
std::string_view to_string(ReferenceKind kind);

struct ReferenceParams {
  ReferenceKind kind = ReferenceKind::static_point;
  float x0 = 0.0F;             // m: the point (static, line) or the circle's centre (circle)
  float y0 = 0.0F;             // m
  float theta0 = 0.0F;         // rad: formation heading at t = 0
  float vx = 0.0F;             // m/s, line only
  float vy = 0.0F;             // m/s, line only
  float radius = 2.0F;         // m, circle only
  float angular_speed = 0.1F;  // rad/s, circle only (w)
  float phase = 0.0F;          // rad, circle only: polar angle of the centre at t = 0
};

// The reference and its time derivative at one instant.
struct ReferencePoint {
  float x = 0.0F;
  float y = 0.0F;
  float theta = 0.0F;
  float vx = 0.0F;
  float vy = 0.0F;
  float omega = 0.0F;
};

// s^r(t) and its derivative, evaluated in double and rounded to float (off the hot path: the
// batch tabulates it once per episode step; the deploy node calls it with its clock).
ReferencePoint reference_at(const ReferenceParams& reference, double t);
// The reference at t with the average rate over [t, t + dt] as its velocity:
// (s^r(t + dt) ⊖ s^r(t)) / dt. The discrete consensus update feeds this rate forward, so
// estimates that agree with the reference keep agreeing with it exactly (no Euler lag on a
// circle). The batch's reference table holds these.
ReferencePoint reference_for_step(const ReferenceParams& reference, double t, double dt);

// Table II of the paper: the four slots around the formation centre.
std::vector<Vec2> table2_offsets();
// N slots evenly on a circle of `radius` (slot 0 on the +x axis): a default for N != 4.
std::vector<Vec2> circle_offsets(int num_robots, float radius);

// What the deploy path (deploy/) does between the policy and the wheels and between the world and
// the observation, as options of the model (docs/envs.md, "Deploy effects"). Every default is
// off, and with every option off the model is design.md's, bit for bit. deploy_effects.h holds
// their formulas.
struct DeployEffects {
  // The deploy safety gate (deploy/safety_gate.h, GateLimits): the twist after the hand-point
  // conversion and the omega limit is clamped to the speed limits and ramped from the gate's
  // previous output by at most accel * dt per step.
  bool gate = false;
  float gate_v_max = 0.7F;      // m/s
  float gate_omega_max = 1.0F;  // rad/s
  float gate_accel_max = 1.0F;  // m/s^2
  float gate_alpha_max = 2.0F;  // rad/s^2
  // The observation is computed from poses this many steps old (own and peers'), and the
  // neighbours' consensus estimates, which come in the same ROS message as their poses, are as
  // old. 0: off.
  int observation_delay_steps = 0;
  // Gaussian noise (std) on the poses the observation is computed from, not on the true state.
  float pose_noise_xy = 0.0F;     // m
  float pose_noise_theta = 0.0F;  // rad
  // Per robot and episode, uniform in [min, max]: a scale on the applied (v, omega) and a
  // latency in steps (the twist applied is the one commanded that many steps before).
  float actuation_scale_min = 1.0F;
  float actuation_scale_max = 1.0F;
  int actuation_latency_min_steps = 0;
  int actuation_latency_max_steps = 0;
};

struct FormationParams {
  // Keys, units and valid ranges: formation_params_schema.h.
  int num_robots = 4;        // N
  float dt = 0.1F;           // s, step length [assumed]
  float hand_offset = 0.6F;  // m, d: the hand point lies d ahead of the axle centre
  float v_max = 1.0F;        // m/s, bound on ||a_i|| (eq. 17)
  float omega_max = 1.0F;    // rad/s, |theta_{t+1} - theta_t| <= dt * omega_max (eq. 18) [assumed]

  GraphKind graph = GraphKind::ring;
  std::vector<Edge> edges;  // GraphKind::custom only

  std::vector<Vec2> offsets = table2_offsets();  // f_i, one per robot (Table II)

  float consensus_gain = 2.0F;      // kappa
  float reference_gain = 2.0F;      // kappa0
  std::vector<int> informed = {0};  // robots with b_i = 1: they observe s^r directly

  ReferenceParams reference;

  // Reward r_i = -error_weight e_i - precision_weight min(e_i, precision_radius)
  //              - collision_weight #{j : ||p_j - p_i|| < r_safe} - control_weight ||a_i||^2
  // [assumed form]. The precision term (ours, off by default) steepens the error's slope inside
  // precision_radius only: near its slot a learned policy otherwise sees Q differences too small
  // for its critic to resolve, while far-off trade-offs (detours around other robots) stay as
  // they are.
  float error_weight = 1.0F;
  float precision_weight = 0.0F;
  float precision_radius = 0.2F;  // m
  float collision_weight = 1.0F;  // c_col
  float control_weight = 0.01F;   // c_u
  float r_safe = 0.6F;            // m, reward's safety zone (axle centres)
  float r_col = 0.4F;             // m, a collision (axle centres); r_col <= r_safe

  int horizon = 100;                // T, steps per episode [assumed]
  float initial_half_width = 3.0F;  // m: initial axle positions uniform in a square of side 2*this
  // m: initial axle centres at least this far apart (design.md: r_safe = 0.6). Its own key, so a
  // trainer may widen the reward's zone without making the starts easier.
  float initial_min_distance = 0.6F;
  int max_initial_attempts = 1000;   // rejection rounds for a start with all pairs >= that
  float sensing_radius = 0.0F;       // m: 0 = unlimited; robots farther away read as (0, 0)
  // Observation: k > 0 adds clamp(k (p^d - h), -1, 1) as two more fields (robot_model.h), the
  // error at a scale that resolves the last centimetres before the slot. 0: off (12 fields).
  float near_error_gain = 0.0F;  // 1/m
  // Observation: adds each other robot's (cos, sin) of its heading, where it drives
  // (robot_model.h).
  bool peer_headings = false;
  float formation_threshold = 0.1F;  // m: "in formation" when the mean error drops below this

  DeployEffects deploy;  // all off by default
};

// The shortest text that reads back as the same float ("0.1", "-3", "inf", "nan"): how every
// error message of the environment prints a value.
std::string format_value(double value);

// Throws std::invalid_argument("<key>: <value> ... <valid range>") on the first bad field: the
// schema's ranges (formation_params_schema.h), then the rules across fields.
void validate(const FormationParams& params);

// The edge list the graph kind denotes (custom: params.edges as given).
std::vector<Edge> graph_edges(const FormationParams& params);

// Derived, read-only model. Build it with make_model(); never modify it afterwards.
struct FormationModel {
  FormationParams params;
  int num_robots = 0;
  int observation_dim = 0;
  std::vector<Edge> edges;
  // Adjacency in CSR form: robot i's neighbours are
  // neighbours[neighbour_begin[i] .. neighbour_begin[i + 1]), in increasing index order.
  std::vector<int> neighbour_begin;
  std::vector<int> neighbours;
  std::vector<int> degree;
  std::vector<std::uint8_t> informed;  // b_i
  std::vector<float> informed_gain;    // kappa0 * b_i
  // reference_table[t] = reference_for_step(params.reference, t * dt, dt) for t = 0..horizon.
  std::vector<ReferencePoint> reference_table;
};

// validate(params), then derive.
FormationModel make_model(const FormationParams& params);

}  // namespace formation::envs
