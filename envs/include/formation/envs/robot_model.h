// The robot-side model of design.md §1 as small inline functions over scalars.
//
// These functions are THE implementation: the batched step (FormationBatch), the scalar
// reference step and the deploy node on the robots all call them, so the three compute the same
// bits for the same inputs (one build, -ffp-contract=off, no fast-math). They are branch-free
// (selects, no early returns) and call no libm function but sqrt, so GCC vectorizes the batch's
// loops over formations that inline them (the batch's translation units add -fno-math-errno and
// -fno-trapping-math, which change no result: the scalar reference is built without them and
// matches bit for bit). Angles in radians, lengths in metres.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>

#include "formation/core/fastmath.h"
#include "formation/envs/formation_params.h"

namespace formation::envs {

struct Pose {
  float x = 0.0F;  // axle centre
  float y = 0.0F;
  float theta = 0.0F;  // heading, wrapped to (-pi, pi]
};

struct Twist {
  float v = 0.0F;      // m/s along the heading
  float omega = 0.0F;  // rad/s
};

// A robot's estimate s_i^r = (x_c, y_c, theta_c) of the formation reference.
struct Estimate {
  float x = 0.0F;
  float y = 0.0F;
  float theta = 0.0F;
};

// h = p + d (cos theta, sin theta).
inline Vec2 hand_point(float x, float y, float cos_theta, float sin_theta, float hand_offset) {
  return {x + hand_offset * cos_theta, y + hand_offset * sin_theta};
}

// True when both components are finite. A non-finite action is applied as zero (and counted).
inline bool action_is_finite(float ax, float ay) { return std::isfinite(ax) && std::isfinite(ay); }

// Scale a down to norm v_max when it is longer, keeping its direction (eq. 17). Exact for
// ||a|| <= v_max; otherwise ||result|| = v_max to within 2 ulp. Robust to huge finite components:
// the direction is normalised by max(|ax|, |ay|) first so that nothing overflows.
inline Vec2 clip_action_norm(float ax, float ay, float v_max) {
  const float norm2 = ax * ax + ay * ay;  // may be +inf for huge components: still "too long"
  const bool too_long = norm2 > v_max * v_max;
  const float largest = std::fabs(ax) > std::fabs(ay) ? std::fabs(ax) : std::fabs(ay);
  const float scale_by = too_long ? largest : 1.0F;  // > 0 whenever too_long
  const float ux = ax / scale_by;
  const float uy = ay / scale_by;
  const float shrink = v_max / std::sqrt(ux * ux + uy * uy);
  return {too_long ? ux * shrink : ax, too_long ? uy * shrink : ay};
}

// The applied action: non-finite -> (0, 0), then the norm clip.
inline Vec2 applied_action(float ax, float ay, float v_max) {
  const bool finite = action_is_finite(ax, ay);
  return clip_action_norm(finite ? ax : 0.0F, finite ? ay : 0.0F, v_max);
}

// The inverse of the offset-point transform: the (v, omega) whose hand point moves with
// velocity a at this instant. v = c a_x + s a_y, omega = (-s a_x + c a_y) / d.
inline Twist hand_point_to_twist(Vec2 a, float cos_theta, float sin_theta, float hand_offset) {
  return {cos_theta * a.x + sin_theta * a.y, (cos_theta * a.y - sin_theta * a.x) / hand_offset};
}

// |omega| <= omega_max, i.e. |theta_{t+1} - theta_t| <= dt * omega_max (eq. 18). Selects, not
// std::fmin/fmax (a libm call that keeps the loop scalar); omega is never NaN here because the
// action is finite after applied_action() and d > 0.
inline float clamp_omega(float omega, float omega_max) {
  const float upper = omega > omega_max ? omega_max : omega;
  return upper < -omega_max ? -omega_max : upper;
}

// The twist sent to the wheels for hand-point command a (already applied_action()).
inline Twist limited_twist(Vec2 a, float cos_theta, float sin_theta, float hand_offset,
                           float omega_max) {
  const Twist t = hand_point_to_twist(a, cos_theta, sin_theta, hand_offset);
  return {t.v, clamp_omega(t.omega, omega_max)};
}

// sin(u) / u and cos(u) for a small angle |u| <= 1 by their Taylor polynomials (through u^8;
// truncation below 3e-7 at |u| = 1, below float rounding for |u| <= 0.5). No range reduction:
// the half turn of one step is small (validate() requires dt * omega_max <= 1, so
// |u| <= 0.5), and these cost a fraction of a full sincos.
inline float small_angle_sinc(float u) {
  const float z = u * u;
  return 1.0F +
         z * (-1.0F / 6.0F + z * (1.0F / 120.0F + z * (-1.0F / 5040.0F + z * (1.0F / 362880.0F))));
}
inline float small_angle_cos(float u) {
  const float z = u * u;
  return 1.0F + z * (-0.5F + z * (1.0F / 24.0F + z * (-1.0F / 720.0F + z * (1.0F / 40320.0F))));
}

// Exact unicycle integration over dt with constant (v, omega), given cos and sin of the current
// heading (callers that already have them save a sincos). The robot moves along an arc whose
// chord has length v dt sinc(h) and direction theta + h, h = omega dt / 2; this one formula
// covers the straight line (omega = 0: sinc = 1, direction theta) without a branch.
// Preconditions: theta in [-pi, pi] and |omega| dt <= 2 (limited_twist() and validate()
// guarantee |omega| dt <= 1), so the new heading needs one wrap correction at most.
inline Pose integrate_unicycle(Pose p, float cos_theta, float sin_theta, Twist u, float dt) {
  const float half_turn = 0.5F * u.omega * dt;
  const float sinc_half = small_angle_sinc(half_turn);
  const float cos_half = small_angle_cos(half_turn);
  const float sin_half = half_turn * sinc_half;
  const float chord = u.v * dt * sinc_half;
  // (cos, sin) of theta + h by the angle-addition formulas.
  const float mid_cos = cos_theta * cos_half - sin_theta * sin_half;
  const float mid_sin = sin_theta * cos_half + cos_theta * sin_half;
  return {p.x + chord * mid_cos, p.y + chord * mid_sin,
          fastmath::wrap_angle_once(p.theta + u.omega * dt)};
}

inline Pose integrate_unicycle(Pose p, Twist u, float dt) {
  const fastmath::SinCos sc = fastmath::sincos(p.theta);
  return integrate_unicycle(p, sc.cos, sc.sin, u, dt);
}

// ---- consensus on the formation reference ---------------------------------------------------

// to ⊖ from: the component-wise difference with the heading wrapped to (-pi, pi]. Both headings
// lie in [-pi, pi] (estimates and the reference are kept wrapped), so their difference needs one
// wrap correction at most.
inline Estimate estimate_difference(Estimate to, Estimate from) {
  return {to.x - from.x, to.y - from.y, fastmath::wrap_angle_once(to.theta - from.theta)};
}

// s_i <- s_i + dt (ds^r/dt + kappa sum_j (s_j ⊖ s_i) + kappa0 b_i (s^r ⊖ s_i)), heading wrapped.
// `neighbour_sum` is the sum of estimate_difference(s_j, s_i) over the neighbours in increasing
// index order starting from (0, 0, 0) (the order fixes the bits); informed_gain = kappa0 b_i.
inline Estimate consensus_finish(Estimate self, Estimate neighbour_sum, float informed_gain,
                                 const ReferencePoint& ref, float consensus_gain, float dt) {
  const Estimate to_ref = estimate_difference({ref.x, ref.y, ref.theta}, self);
  const float rate_x = ref.vx + consensus_gain * neighbour_sum.x + informed_gain * to_ref.x;
  const float rate_y = ref.vy + consensus_gain * neighbour_sum.y + informed_gain * to_ref.y;
  const float rate_t =
      ref.omega + consensus_gain * neighbour_sum.theta + informed_gain * to_ref.theta;
  return {self.x + dt * rate_x, self.y + dt * rate_y,
          fastmath::wrap_angle(self.theta + dt * rate_t)};
}

// One robot's consensus update from its neighbours' estimates (given in increasing index order).
inline Estimate consensus_update(Estimate self, const Estimate* neighbour_estimates,
                                 int num_neighbours, float informed_gain, const ReferencePoint& ref,
                                 float consensus_gain, float dt) {
  Estimate sum{0.0F, 0.0F, 0.0F};
  for (int n = 0; n < num_neighbours; ++n) {
    const Estimate d = estimate_difference(neighbour_estimates[n], self);
    sum.x += d.x;
    sum.y += d.y;
    sum.theta += d.theta;
  }
  return consensus_finish(self, sum, informed_gain, ref, consensus_gain, dt);
}

// A robot's own belief before any exchange: it already stands in its slot, heading 0
// (s_i^r(0) = (p_i - f_i, 0), p_i the axle centre) [assumed].
inline Estimate initial_estimate(float x, float y, Vec2 offset) {
  return {x - offset.x, y - offset.y, 0.0F};
}

// p_i^d = (x_ci, y_ci) + R(theta_ci) f_i (eq. 15), from robot i's own estimate.
inline Vec2 desired_position(Estimate e, Vec2 offset) {
  const fastmath::SinCos r = fastmath::sincos(e.theta);
  return {e.x + (r.cos * offset.x - r.sin * offset.y), e.y + (r.sin * offset.x + r.cos * offset.y)};
}

// ---- observation and reward -------------------------------------------------------------------

// Observation of agent i, unscaled (metres, unit vectors, m/s), world frame:
//   [0, 1]   p_i^d - h_i                       (desired point minus own hand point)
//   [2, 3]   cos theta_i, sin theta_i
//   [4, 5]   last applied action a_i (after the non-finite and norm limits; (0, 0) at reset)
//   [6 + 2m, 7 + 2m]  p_j - p_i for the m-th other robot j in increasing index order (j != i),
//                     axle centres; (0, 0) when sensing_radius > 0 and ||p_j - p_i|| > it.
// Then the optional fields, in this order:
//   near-error (near_error_gain k > 0), 2 fields: clamp(k (p_i^d - h_i), -1, 1) per component,
//                     the error magnified inside 1/k of the slot. Fields 0 and 1 at the scale of
//                     the formation (metres) leave the last centimetres to a few thousandths of
//                     the inputs' range; this copy spans them.
//   peer headings (peer_headings), 2 per other robot j in increasing index order: cos theta_j,
//                     sin theta_j, (0, 0) when j is not sensed. Where a peer drives (a unicycle
//                     moves along its heading): the offsets alone do not tell an approaching
//                     robot from a receding one.
// 2 N + 4 floats without them (12 for N = 4), + 2 with the near-error fields, + 2 (N - 1) with
// the peer headings.
inline int observation_dim(int num_robots) { return 2 * num_robots + 4; }
inline bool near_error_on(const FormationParams& params) { return params.near_error_gain > 0.0F; }
// The index of the first near-error field.
inline int near_error_field(int num_robots) { return observation_dim(num_robots); }
// The index of the first peer-heading field.
inline int peer_heading_field(int num_robots, bool near_error) {
  return observation_dim(num_robots) + (near_error ? 2 : 0);
}
inline int peer_heading_field(const FormationParams& params) {
  return peer_heading_field(params.num_robots, near_error_on(params));
}
inline int observation_dim(const FormationParams& params) {
  return peer_heading_field(params) + (params.peer_headings ? 2 * (params.num_robots - 1) : 0);
}

// What write_observation needs of FormationParams beyond the poses.
struct ObservationOptions {
  float sensing_radius = 0.0F;
  float near_error_gain = 0.0F;  // 0: no near-error fields
  bool peer_headings = false;
};
inline ObservationOptions observation_options(const FormationParams& p) {
  return {p.sensing_radius, p.near_error_gain, p.peer_headings};
}

// clamp(gain * error, -1, 1) as selects (branch-free, vectorizes; gain * error is finite for a
// finite error and a validated gain).
inline float near_error_feature(float error, float gain) {
  const float scaled = gain * error;
  const float upper = scaled < -1.0F ? -1.0F : scaled;
  return 1.0F < upper ? 1.0F : upper;
}

// The layout above as the string an actor export records (ActorExport::observation_layout).
// Deploy runs an actor only when its string equals the one its own model gives for the actor's
// parameters, so change the version ("envs.v1") whenever a feature's meaning or order changes.
inline std::string observation_layout(const FormationParams& params) {
  std::string layout = "envs.v1 N=" + std::to_string(params.num_robots) +
                       " O=" + std::to_string(observation_dim(params)) +
                       ": p_d-h(2) cos,sin(2) last_action(2) p_j-p_i for j!=i (2 each)";
  if (near_error_on(params)) {
    // The gain itself is in the export's env section; the layout names the feature's formula.
    layout += " clamp(k(p_d-h),-1,1)(2)";
  }
  if (params.peer_headings) layout += " cos,sin theta_j for j!=i (2 each)";
  return layout;
}

// Whether two robots whose axle centres are sqrt(distance2) apart sense each other (both ways:
// distance2 is the same float for p_j - p_i and p_i - p_j, since (-r)^2 = r^2 exactly).
inline bool within_sensing(float distance2, float sensing_radius) {
  return !(sensing_radius > 0.0F) || distance2 <= sensing_radius * sensing_radius;
}

// The offset r itself when the robots sense each other, else (0, 0).
inline Vec2 sensed(Vec2 r, bool seen) { return {seen ? r.x : 0.0F, seen ? r.y : 0.0F}; }

// p_j - p_i, or (0, 0) when sensing_radius > 0 and robot j is farther than it.
inline Vec2 sensed_offset(float own_x, float own_y, float other_x, float other_y,
                          float sensing_radius) {
  const float rx = other_x - own_x;
  const float ry = other_y - own_y;
  return sensed({rx, ry}, within_sensing(rx * rx + ry * ry, sensing_radius));
}

// Writes agent `agent`'s observation: feature f goes to out[f * out_stride]. Robot j's axle
// centre is (positions_x[j * positions_stride], positions_y[j * positions_stride]) and its heading
// headings[j * positions_stride] (read only with peer headings on).
inline void write_observation(int agent, int num_robots, Vec2 desired, Vec2 hand, float cos_theta,
                              float sin_theta, Vec2 last_action, const float* positions_x,
                              const float* positions_y, const float* headings,
                              std::ptrdiff_t positions_stride, const ObservationOptions& options,
                              float* out, std::ptrdiff_t out_stride) {
  out[0 * out_stride] = desired.x - hand.x;
  out[1 * out_stride] = desired.y - hand.y;
  out[2 * out_stride] = cos_theta;
  out[3 * out_stride] = sin_theta;
  out[4 * out_stride] = last_action.x;
  out[5 * out_stride] = last_action.y;
  const float own_x = positions_x[agent * positions_stride];
  const float own_y = positions_y[agent * positions_stride];
  if (options.near_error_gain > 0.0F) {
    const std::ptrdiff_t near = near_error_field(num_robots);
    out[near * out_stride] = near_error_feature(out[0 * out_stride], options.near_error_gain);
    out[(near + 1) * out_stride] = near_error_feature(out[1 * out_stride], options.near_error_gain);
  }
  // Peer j's offset at field f, its heading (when on) at field h: both sensed or neither.
  std::ptrdiff_t f = 6;
  std::ptrdiff_t h = peer_heading_field(num_robots, options.near_error_gain > 0.0F);
  for (int j = 0; j < num_robots; ++j) {
    if (j == agent) continue;
    const float rx = positions_x[j * positions_stride] - own_x;
    const float ry = positions_y[j * positions_stride] - own_y;
    const bool seen = within_sensing(rx * rx + ry * ry, options.sensing_radius);
    const Vec2 r = sensed({rx, ry}, seen);
    out[f * out_stride] = r.x;
    out[(f + 1) * out_stride] = r.y;
    f += 2;
    if (options.peer_headings) {
      const fastmath::SinCos heading = fastmath::sincos(headings[j * positions_stride]);
      const Vec2 seen_heading = sensed({heading.cos, heading.sin}, seen);
      out[h * out_stride] = seen_heading.x;
      out[(h + 1) * out_stride] = seen_heading.y;
      h += 2;
    }
  }
}

// The reward's weights (FormationParams), gathered once per step.
struct RewardWeights {
  float error = 1.0F;             // w_e
  float precision = 0.0F;         // w_p
  float precision_radius = 0.2F;  // rho, m
  float collision = 1.0F;         // c_col
  float control = 0.01F;          // c_u
};

inline RewardWeights reward_weights(const FormationParams& p) {
  return {p.error_weight, p.precision_weight, p.precision_radius, p.collision_weight,
          p.control_weight};
}

// r_i = -w_e e_i - w_p min(e_i, rho) - c_col #{j : ||p_j - p_i|| < r_safe} - c_u ||a_i||^2,
// a_i the applied action.
inline float agent_reward(float error, int robots_too_close, Vec2 applied, const RewardWeights& w) {
  const float near_error = error < w.precision_radius ? error : w.precision_radius;
  return -w.error * error - w.precision * near_error -
         w.collision * static_cast<float>(robots_too_close) -
         w.control * (applied.x * applied.x + applied.y * applied.y);
}

}  // namespace formation::envs
