// B formations stepped together: structure-of-arrays state, parallel over fixed blocks of
// formations, auto-reset per formation, zero heap allocations per step.
//
// Layouts (B = num_formations, N = num_robots, O = observation_dim(N) = 2N + 4):
//   per-robot state        field[i * B + k]             (robot i of formation k)
//   actions (input)        act[(i * 2 + c) * B + k]     c = 0: a_x, c = 1: a_y
//   observations           obs[(i * O + f) * B + k]     agent i's block is a column-major B x O
//                                                       matrix, samples as rows (mlp_shape.h)
//   rewards                rew[i * B + k]
//   per-formation outputs  out[k]
//
// Randomness: formation k's e-th episode starts from the lane (seed, stream, index = k,
// counter = e << 20), rejection rounds included, so formation k follows the same trajectory
// whatever B, the block size or the thread count.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "formation/core/kernel_isa.h"
#include "formation/core/page_spread_allocator.h"
#include "formation/core/rng.h"
#include "formation/envs/formation_params.h"
#include "formation/envs/robot_model.h"
#include "formation/par/parallel.h"

namespace formation::envs {

namespace detail {
struct StepBlockData;
}

// Which compiled copy of the batched step runs (formation/core/kernel_isa.h, shared with the
// network kernels). All copies compute the same bits (see docs/envs.md "Runtime ISA dispatch");
// they differ in vector width only. `automatic` picks the widest one this CPU supports, once, at
// construction.
using formation::best_kernel_isa;
using formation::kernel_isa_available;
using formation::KernelIsa;
using formation::to_string;

// Philox blocks reserved per episode of one formation: e << 20 leaves 2^20 blocks (4 M words)
// for one start's rejection rounds; validate() bounds max_initial_attempts * 3N by that.
inline constexpr int kEpisodeCounterShift = 20;

// Everything that evolves: the whole state a checkpoint must hold to continue bit for bit.
// Plain data; every per-robot field is an N x B array, every per-formation field has B entries.
// The arrays are SpreadVectors (std::vectors whose starts are spread over the 4 KiB page, so
// that the step's side-by-side streams do not alias: page_spread_allocator.h).
struct FormationState {
  int num_robots = 0;
  int num_formations = 0;
  SpreadVector<float> robot_x, robot_y, robot_theta;  // axle pose
  // (The heading's fastmath::sincos is derived data with one home, fields 2 and 3 of
  // FormationBatch::observations(): a step reads the old one there and computes the new one
  // once. A copy here too would cost 32 B of stores per formation-step.)
  SpreadVector<float> estimate_x, estimate_y, estimate_theta;  // s_i^r
  // Applied a_i of the last step (zero at an episode's start). Its home in a live batch is
  // fields 4 and 5 of observations(), so in FormationBatch::state() these two are EMPTY (a copy
  // here would cost 2 x 4 B of stores and as many write-allocate reads per robot-step);
  // FormationBatch::saved_state() fills them, and restore() takes them.
  SpreadVector<float> last_action_x, last_action_y;
  // Applied (v, omega) of the last step, written only while FormationBatch::record_twist() is
  // on (otherwise zero, or the values of the last recorded step). A diagnostic: no later step
  // reads it.
  SpreadVector<float> last_v, last_omega;
  SpreadVector<std::int32_t> episode_step;    // steps taken in the current episode (0..T-1)
  SpreadVector<std::uint64_t> episode_index;  // number of the current episode (the rng counter)
  // Accumulators of the current episode.
  SpreadVector<float> episode_return;        // N x B, undiscounted sum of r_i
  SpreadVector<float> episode_min_distance;  // min axle distance over pairs and steps (incl. start)
  SpreadVector<std::uint8_t> episode_collided;
  SpreadVector<float> episode_time_to_formation;  // s, -1 until the mean error first < threshold
  // Counters since construction.
  std::uint64_t nonfinite_actions = 0;        // agent-actions applied as zero
  std::uint64_t initial_state_fallbacks = 0;  // starts that exhausted max_initial_attempts

  // The deploy effects' state (DeployEffects): each array is EMPTY while its effect is off.
  // Slot arrays hold slot s of robot i of formation k at (s * N + i) * B + k, newest first.
  SpreadVector<float> gate_v, gate_omega;  // N x B: the gate's last output (0 at a start)
  // Observation delay k: the measured poses of steps t-1 .. t-k (k x N x B; at a start every slot
  // holds the start's measurement), and the estimates s_i of steps t-1 .. t-k, which the
  // neighbours read k steps late (every slot holds the initial estimate at a start).
  SpreadVector<float> pose_history_x, pose_history_y, pose_history_theta;
  SpreadVector<float> estimate_history_x, estimate_history_y, estimate_history_theta;
  // Actuation latency up to L = actuation-latency-max-steps: the gated commands of steps
  // t-1 .. t-L (L x N x B, zero at a start), and each robot's latency this episode (N x B).
  SpreadVector<float> command_v, command_omega;
  SpreadVector<std::int32_t> actuation_latency;
  SpreadVector<float> actuation_scale;  // N x B: each robot's scale this episode
};

// How many rows of B values one state array has.
enum class StateRows : std::uint8_t {
  formation,      // 1
  robot,          // N
  gate,           // N with the gate on, else 0
  delay_slots,    // observation-delay-steps x N
  latency_slots,  // actuation-latency-max-steps x N
  latency,        // N with a latency (actuation-latency-max-steps > 0), else 0
  scale,          // N with a scale other than 1, else 0
};
std::int64_t state_rows(const FormationParams& params, StateRows rows);

// What for_each_state_array tells about one array of a FormationState.
struct StateArrayInfo {
  const char* name;  // the field's name (checkpoint sections and error messages use it)
  StateRows rows;    // rows x B values
  bool angle;        // a heading, in [-pi, pi]
  // Part of a deploy effect: empty while the effect is off, and written in the checkpoint
  // section's tail (batch_checkpoint.h) only when some effect is on.
  bool deploy_effect() const { return rows != StateRows::formation && rows != StateRows::robot; }
};

// Calls fn(info, array) for every array of the state, in one fixed order (the checkpoint's): the
// one list that restore()'s checks and the checkpoint's save and load all walk, so no field is
// left out of one of them. State is FormationState or const FormationState.
template <class State, class Fn>
void for_each_state_array(State& s, Fn&& fn) {
  fn(StateArrayInfo{"robot_x", StateRows::robot, false}, s.robot_x);
  fn(StateArrayInfo{"robot_y", StateRows::robot, false}, s.robot_y);
  fn(StateArrayInfo{"robot_theta", StateRows::robot, true}, s.robot_theta);
  fn(StateArrayInfo{"estimate_x", StateRows::robot, false}, s.estimate_x);
  fn(StateArrayInfo{"estimate_y", StateRows::robot, false}, s.estimate_y);
  fn(StateArrayInfo{"estimate_theta", StateRows::robot, true}, s.estimate_theta);
  fn(StateArrayInfo{"last_action_x", StateRows::robot, false}, s.last_action_x);
  fn(StateArrayInfo{"last_action_y", StateRows::robot, false}, s.last_action_y);
  fn(StateArrayInfo{"last_v", StateRows::robot, false}, s.last_v);
  fn(StateArrayInfo{"last_omega", StateRows::robot, false}, s.last_omega);
  fn(StateArrayInfo{"episode_step", StateRows::formation, false}, s.episode_step);
  fn(StateArrayInfo{"episode_index", StateRows::formation, false}, s.episode_index);
  fn(StateArrayInfo{"episode_return", StateRows::robot, false}, s.episode_return);
  fn(StateArrayInfo{"episode_min_distance", StateRows::formation, false}, s.episode_min_distance);
  fn(StateArrayInfo{"episode_collided", StateRows::formation, false}, s.episode_collided);
  fn(StateArrayInfo{"episode_time_to_formation", StateRows::formation, false},
     s.episode_time_to_formation);
  fn(StateArrayInfo{"gate_v", StateRows::gate, false}, s.gate_v);
  fn(StateArrayInfo{"gate_omega", StateRows::gate, false}, s.gate_omega);
  fn(StateArrayInfo{"pose_history_x", StateRows::delay_slots, false}, s.pose_history_x);
  fn(StateArrayInfo{"pose_history_y", StateRows::delay_slots, false}, s.pose_history_y);
  fn(StateArrayInfo{"pose_history_theta", StateRows::delay_slots, true}, s.pose_history_theta);
  fn(StateArrayInfo{"estimate_history_x", StateRows::delay_slots, false}, s.estimate_history_x);
  fn(StateArrayInfo{"estimate_history_y", StateRows::delay_slots, false}, s.estimate_history_y);
  fn(StateArrayInfo{"estimate_history_theta", StateRows::delay_slots, true},
     s.estimate_history_theta);
  fn(StateArrayInfo{"command_v", StateRows::latency_slots, false}, s.command_v);
  fn(StateArrayInfo{"command_omega", StateRows::latency_slots, false}, s.command_omega);
  fn(StateArrayInfo{"actuation_latency", StateRows::latency, false}, s.actuation_latency);
  fn(StateArrayInfo{"actuation_scale", StateRows::scale, false}, s.actuation_scale);
}

// Summary of one finished episode of one formation.
struct EpisodeSummary {
  std::uint64_t episode = 0;        // the formation's episode number (0-based)
  float mean_return = 0.0F;         // mean over agents of the undiscounted return
  float final_error = 0.0F;         // mean_i ||h_i - p_i^d|| after the last step
  float final_axle_error = 0.0F;    // mean_i ||p_i - p_i^d|| after the last step
  bool collided = false;            // some pair of axle centres closer than r_col at some step
  float min_distance = 0.0F;        // m, minimum axle distance over the episode (start included)
  float time_to_formation = -1.0F;  // s, first time the mean error < formation_threshold; -1: never
};

// One robot's current state with its derived points (for trajectory files and tests).
struct RobotSnapshot {
  Pose pose;          // axle centre and heading
  Vec2 hand;          // h_i
  Estimate estimate;  // s_i^r
  Vec2 desired;       // p_i^d from the robot's own estimate
  Vec2 last_action;   // applied a_i of the last step
  Twist last_twist;   // applied (v, omega) of the last step (FormationState::last_v)
};

class FormationBatch {
 public:
  // Validates params (std::invalid_argument), allocates everything, and starts episode 0 of
  // every formation. block_size: formations per parallel block (1..65536), never thread-dependent.
  // isa: which compiled step runs (same bits for every choice); a path this CPU lacks throws.
  FormationBatch(const FormationParams& params, int num_formations, std::uint64_t seed,
                 rng::Stream stream = rng::Stream::initial_state, int block_size = 256,
                 KernelIsa isa = KernelIsa::automatic);

  // One step of every formation. `actions` holds num_robots * 2 * B floats (layout above).
  // Writes every output buffer below, then resets each formation whose episode ended.
  // Non-finite actions are applied as zero and counted. No heap allocation.
  void step(const par::Executor& executor, std::span<const float> actions);

  // Every formation starts its next episode now (episode counter + 1); outputs are cleared.
  void reset_all();

  // Whether step() stores the applied twist in state().last_v / last_omega (default off: it is
  // a diagnostic for trajectory files and tests, and storing it costs 2 x 4 B of stores and as
  // many write-allocate reads per robot-step). Changes no other output or state bit.
  void set_record_twist(bool on) { record_twist_ = on; }
  bool record_twist() const { return record_twist_; }

  // ---- sizes and model --------------------------------------------------------------------
  const FormationModel& model() const { return model_; }
  const FormationParams& params() const { return model_.params; }
  int num_formations() const { return num_formations_; }
  int num_robots() const { return model_.num_robots; }
  int observation_dim() const { return model_.observation_dim; }
  int block_size() const { return block_size_; }
  // The step's instruction set after resolving `automatic` (never automatic).
  KernelIsa kernel_isa() const { return kernel_isa_; }
  std::int64_t action_size() const;       // N * 2 * B
  std::int64_t observation_size() const;  // N * O * B

  // ---- outputs of the last step (owned by the batch) --------------------------------------
  // Observations live in three rotating buffers: a step never writes the buffer that
  // observations() returned before it, so a trainer may read s (the old observations()), a,
  // r and s' (next_observations()) after the step without copying s first. A span from
  // observations() stays valid through one step; the others until the next step.
  //
  // What the policy acts on next: after any reset (the initial observations after
  // construction and reset_all()). When no formation was reset in the last step this is the
  // same memory as next_observations().
  std::span<const float> observations() const;
  // After the step, before any reset: the s' of the replay buffer. Equals observations()
  // except for formations whose episode ended. All zero before the first step.
  std::span<const float> next_observations() const;
  std::span<const float> rewards() const { return rewards_; }
  std::span<const std::uint8_t> terminal() const {
    return terminal_;
  }  // always 0 (no terminal state; written once, never by a step)
  std::span<const std::uint8_t> episode_end() const {
    return episode_end_;
  }  // time limit: bootstrap
  std::span<const float> formation_error() const {
    return formation_error_;
  }  // mean_i e_i, pre-reset
  std::span<const std::int32_t> collision_pairs() const {
    return collision_pairs_;
  }  // pairs < r_col
  // Summary of formation k's episode that ended in the last step (valid where episode_end[k]).
  EpisodeSummary completed_episode(int k) const;
  std::span<const float> completed_return() const { return completed_return_; }  // N x B

  // ---- state --------------------------------------------------------------------------------
  // The live state, without copying: every field but last_action_x/y, which are empty (see
  // FormationState).
  const FormationState& state() const { return state_; }
  // A complete copy, last actions included (from observations()): what a checkpoint saves and
  // restore() takes. Allocates.
  FormationState saved_state() const;
  // Continue from a saved state (same params and B): checks every size, that every float is
  // finite, headings in [-pi, pi] and episode steps in 0..T-1 (std::invalid_argument naming the
  // field). Observations (the heading's cos/sin with them) are recomputed from the state.
  void restore(const FormationState& state);
  // Robot i of formation k now.
  RobotSnapshot robot(int i, int k) const;
  std::uint64_t nonfinite_actions() const { return state_.nonfinite_actions; }

 private:
  // Draws formation k's initial state for its episode state_.episode_index[k]; returns false
  // when the rejection rounds ran out (the last draw is kept).
  bool start_episode(int k);
  // The deploy effects' state at the start of formation k's episode (after its poses and
  // estimates): zero gate output and commands, the histories filled, the actuation drawn.
  void start_deploy_effects(int k);
  // Formation k's observations from the state into obs (from the measured poses when the deploy
  // effects measure them); its last actions from last_action_x/y[i * B + k], or zero (a fresh
  // episode) when they are null.
  void write_observations_of(int k, float* obs, const float* last_action_x = nullptr,
                             const float* last_action_y = nullptr) const;
  // The pose robot i of formation k observes itself at now: the true pose, or the measured one.
  Pose observed_pose(int i, int k) const;
  detail::StepBlockData step_data();
  void finish_block(const detail::StepBlockData& data, std::int64_t block, const float* next_obs,
                    float* obs);

  using StepKernel = void (*)(const detail::StepBlockData&, std::int64_t block,
                              const float* actions, float* next_obs);

  FormationModel model_;
  KernelIsa kernel_isa_ = KernelIsa::baseline;
  StepKernel step_kernel_ = nullptr;
  void (*observe_kernel_)(const detail::StepBlockData&, std::int64_t block, float* obs) = nullptr;
  int num_formations_ = 0;
  int block_size_ = 0;
  bool record_twist_ = false;
  std::uint64_t seed_ = 0;
  rng::Stream stream_ = rng::Stream::initial_state;
  FormationState state_;
  SpreadVector<float> observation_buffers_[3];
  int current_obs_ = 0;  // index of the buffer observations() returns
  int next_obs_ = 1;     // index of the buffer next_observations() returns
  SpreadVector<float> rewards_;
  SpreadVector<std::uint8_t> terminal_, episode_end_;
  SpreadVector<float> formation_error_;
  SpreadVector<std::int32_t> collision_pairs_;
  SpreadVector<float> completed_return_, completed_final_error_, completed_final_axle_error_,
      completed_min_distance_, completed_time_to_formation_;
  SpreadVector<std::uint8_t> completed_collided_;
  SpreadVector<std::uint64_t> completed_episode_index_;
  // Pose noise without a delay: the measured poses of the observation being written (N x B;
  // derived data, empty otherwise).
  SpreadVector<float> measured_x_, measured_y_, measured_theta_;
  std::vector<std::uint64_t> block_nonfinite_;  // per block, summed in block order after a step
  std::vector<std::uint64_t> block_fallbacks_;
  std::vector<std::uint8_t> block_any_end_;
};

}  // namespace formation::envs
