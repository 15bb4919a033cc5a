// Replay buffer of joint transitions (o_1..N, a_1..N, r_1..N, o'_1..N, terminal).
//
// Structure of arrays, [feature][slot]: every field column is contiguous over the slots, e.g.
// observation feature f of agent i of slot s is obs[(i*obs_dim + f)*capacity + s]. The capacity
// is fixed at construction and every array allocated once; add_batch, sample_indices and gather
// do no heap allocation.
//
// Writes go to the ring position `cursor()`, which wraps around; size() grows to capacity and
// stays there. Minibatch indices come from the counter-based stream rng::Stream::minibatch and
// are a pure function of (seed, update counter, sample index, size()), so a run resumed from a
// checkpoint (contents, size and cursor restored) samples the same indices.
//
// Gathered minibatches are batch x features, column-major, samples as rows: agent i's
// observations are columns [i*obs_dim, (i+1)*obs_dim) of `obs`, directly usable as the X of its
// actor (mlp_kernels.h). Gathering is parallel over fixed blocks of gather_block_size samples.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "formation/par/parallel.h"

namespace formation {
class CheckpointWriter;
class CheckpointReader;
}  // namespace formation

namespace formation::replay {

struct ReplayLayout {
  int num_agents = 0;         // 1..1024
  int obs_dim = 0;            // per agent, 1..65536
  int act_dim = 2;            // per agent, 1..65536
  std::int64_t capacity = 0;  // transitions, 1..10^8
};

// Floats (plus the terminal byte) stored per transition.
std::int64_t floats_per_transition(const ReplayLayout& layout);
// Throws std::invalid_argument naming the bad field and its valid range, including when the
// buffer's bytes would exceed max_replay_bytes.
void validate(const ReplayLayout& layout);
inline constexpr std::int64_t max_replay_capacity = 100'000'000;
inline constexpr std::int64_t max_replay_bytes = std::int64_t{64} << 30;  // 64 GiB
inline constexpr std::int64_t gather_block_size = 128;

// The env's SoA layout for a batch of B transitions:
//   obs[(agent*obs_dim + f)*B + k], act[(agent*act_dim + c)*B + k], rew[agent*B + k],
//   next_obs like obs, terminal[k] in {0, 1}, episode_end[k] in {0, 1} (optional: empty means
//   no episode ended; a transition after which its episode went on is where an n-step return
//   may continue, gather_n_step).
struct TransitionBatch {
  std::span<const float> obs;
  std::span<const float> act;
  std::span<const float> rew;
  std::span<const float> next_obs;
  std::span<const std::uint8_t> terminal;
  std::int64_t size = 0;  // B
  std::span<const std::uint8_t> episode_end;
};

// n-step returns (gather_n_step): the transitions of one formation follow each other `stride`
// slots apart (the trainer adds the B formations of every iteration in one add_batch, so stride =
// B). The return of the sample at slot s sums gamma^k r over the next m <= steps transitions of
// its formation, stopping after a transition that ended its episode and at the newest one.
struct NStepReturn {
  int steps = 1;            // 1..max_n_step
  float gamma = 0.95F;      // [0, 1]
  std::int64_t stride = 1;  // 1..capacity
};
inline constexpr int max_n_step = 64;

// Where gather() writes: batch x features, column-major (samples as rows). Bind column blocks
// of larger matrices to gather straight into a critic's input.
struct MinibatchView {
  Eigen::Ref<Eigen::MatrixXf> obs;       // batch x num_agents*obs_dim
  Eigen::Ref<Eigen::MatrixXf> act;       // batch x num_agents*act_dim
  Eigen::Ref<Eigen::MatrixXf> rew;       // batch x num_agents
  Eigen::Ref<Eigen::MatrixXf> next_obs;  // batch x num_agents*obs_dim
  Eigen::Ref<Eigen::MatrixXf> terminal;  // batch x 1, 0.0f or 1.0f
  // gather_n_step only: gamma^m of each sample's m-step return (batch x 1).
  Eigen::Ref<Eigen::MatrixXf> discount;
};

// Owning minibatch storage, allocated once.
struct Minibatch {
  Eigen::MatrixXf obs, act, rew, next_obs, terminal, discount;
  Minibatch() = default;
  Minibatch(const ReplayLayout& layout, std::int64_t batch);
  MinibatchView view() { return {obs, act, rew, next_obs, terminal, discount}; }
};

class ReplayBuffer {
 public:
  explicit ReplayBuffer(const ReplayLayout& layout);  // validate(layout), allocates everything

  const ReplayLayout& layout() const { return layout_; }
  std::int64_t capacity() const { return layout_.capacity; }
  std::int64_t size() const { return size_; }
  std::int64_t cursor() const { return cursor_; }  // slot the next transition goes to
  std::uint64_t total_added() const { return total_added_; }

  // Appends batch.size transitions (1..capacity) at the cursor, wrapping around. Throws
  // std::invalid_argument when a span's size does not match the layout and batch.size.
  void add_batch(const TransitionBatch& batch);

  // out.size() indices uniform in [0, size()) for update `update_counter`. Sample k uses
  // philox_words(seed, Stream::minibatch, k / 4, update_counter)[k % 4]. Throws
  // std::logic_error when the buffer is empty.
  void sample_indices(std::uint64_t seed, std::uint64_t update_counter,
                      std::span<std::int64_t> out) const;

  // out.size() indices uniform over the newest min(window, size()) transitions (window 0: all of
  // them): offset m back from the newest slot, m from philox_words(seed,
  // Stream::approx_minibatch, k / 4, update_counter)[k % 4]. The inferred mode's "latest samples"
  // (MaddpgConfig::approx_window). Throws std::logic_error when the buffer is empty and
  // std::invalid_argument for a negative window.
  void sample_recent_indices(std::uint64_t seed, std::uint64_t update_counter, std::int64_t window,
                             std::span<std::int64_t> out) const;

  // Copies the transitions at `indices` (each in [0, size())) into `out`, whose row count must
  // be indices.size() and column counts the layout's. Parallel over fixed blocks.
  void gather(std::span<const std::int64_t> indices, const par::Executor& executor,
              const MinibatchView& out) const;

  // gather() with n-step returns (NStepReturn): row k holds o, a of slot s_k, the m-step return
  // sum_{l<m} gamma^l r of its formation as `rew`, o' and terminal of the m-th transition and
  // gamma^m as `discount`; the critic target is rew + discount (1 - terminal) Q'(o'). With
  // steps = 1 it is gather() plus discount = gamma. Throws std::invalid_argument for a
  // parameter outside its range (named).
  void gather_n_step(std::span<const std::int64_t> indices, const NStepReturn& n_step,
                     const par::Executor& executor, const MinibatchView& out) const;

  // Raw field columns (capacity floats each), for tests and inspection.
  const float* obs_column(int agent, int feature) const;
  const float* act_column(int agent, int component) const;
  const float* rew_column(int agent) const;
  const float* next_obs_column(int agent, int feature) const;
  // Per slot: bit 0 terminal, bit 1 episode end (flag values below).
  const std::uint8_t* flags_column() const { return flags_.data(); }
  static constexpr std::uint8_t terminal_flag = 1;
  static constexpr std::uint8_t episode_end_flag = 2;

  // Saves size, cursor, counters and the first size() slots as sections "<prefix>.meta" and
  // "<prefix>.NNNNNN" (chunks of about 8 MiB, at most 4096 of them). prefix: 1..20 characters.
  void save(CheckpointWriter& writer, std::string_view prefix = "replay") const;
  // Restores from those sections. The stored layout must equal this buffer's; every size and
  // chunk range is checked before data is read. Throws CheckpointError naming the file; after a
  // failed load the buffer's contents are unspecified (size and cursor are unchanged).
  void load(const CheckpointReader& reader, std::string_view prefix = "replay");

 private:
  // Zero-initialized storage on 2 MiB-aligned memory advised for transparent huge pages: random
  // minibatch reads touch one cache line per field column, and 4 KiB pages would add a TLB miss
  // to almost every one of them.
  template <class T>
  class Storage {
   public:
    Storage() = default;
    explicit Storage(std::size_t count);
    Storage(Storage&& other) noexcept : data_(other.data_), size_(other.size_) {
      other.data_ = nullptr;
      other.size_ = 0;
    }
    Storage& operator=(Storage&& other) noexcept;
    Storage(const Storage&) = delete;
    Storage& operator=(const Storage&) = delete;
    ~Storage();
    T* data() { return data_; }
    const T* data() const { return data_; }
    std::size_t size() const { return size_; }

   private:
    T* data_ = nullptr;
    std::size_t size_ = 0;
  };

  ReplayLayout layout_;
  std::int64_t size_ = 0;
  std::int64_t cursor_ = 0;
  std::uint64_t total_added_ = 0;
  Storage<float> obs_;           // (num_agents*obs_dim) x capacity
  Storage<float> act_;           // (num_agents*act_dim) x capacity
  Storage<float> rew_;           // num_agents x capacity
  Storage<float> next_obs_;      // like obs_
  Storage<std::uint8_t> flags_;  // terminal_flag | episode_end_flag
};

}  // namespace formation::replay
