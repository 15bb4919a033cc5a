#include "formation/lib/replay.h"

#include <sys/mman.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>

#include "formation/core/checkpoint_file.h"
#include "formation/core/rng.h"

namespace formation::replay {
namespace {

void check_range(const char* field, std::int64_t value, std::int64_t lo, std::int64_t hi) {
  if (value < lo || value > hi) {
    throw std::invalid_argument(std::string("replay: ") + field + " " + std::to_string(value) +
                                " is outside the valid range " + std::to_string(lo) + ".." +
                                std::to_string(hi));
  }
}

// Copies `count` consecutive transitions of one field column from the env's layout into the ring
// at `start`, in at most two pieces.
void put_column(float* column, std::int64_t capacity, std::int64_t start, const float* src,
                std::int64_t count) {
  const std::int64_t first = std::min(count, capacity - start);
  std::memcpy(column + start, src, static_cast<std::size_t>(first) * sizeof(float));
  if (first < count) {
    std::memcpy(column, src + first, static_cast<std::size_t>(count - first) * sizeof(float));
  }
}

std::string section_name(std::string_view prefix, std::int64_t chunk) {
  std::string digits = std::to_string(chunk);
  if (digits.size() < 6) digits.insert(0, 6 - digits.size(), '0');
  return std::string(prefix) + "." + digits;
}

// Slots per saved chunk, fixed by the layout alone: about 8 MiB of data, but never more than
// 4096 chunks for a full buffer (the file holds at most max_checkpoint_sections sections).
std::int64_t chunk_slots(const ReplayLayout& layout) {
  const std::int64_t bytes_per_slot = floats_per_transition(layout) * 4 + 1;
  const std::int64_t by_bytes = (std::int64_t{8} << 20) / bytes_per_slot;
  const std::int64_t by_count = (layout.capacity + 4095) / 4096;
  return std::max<std::int64_t>({1, by_bytes, by_count});
}

constexpr std::uint32_t replay_section_version = 1;

// "<prefix>.meta" after its version (read first, so that a file of another version is named as
// such before its fields are parsed). The chunks' columns take the bulk path
// (checkpoint_section.h): each is a slice of a column of the preallocated storage.
struct ReplayMeta {
  ReplayLayout layout;
  std::int64_t size = 0;
  std::int64_t cursor = 0;
  std::uint64_t total_added = 0;
  std::int64_t per_chunk = 0;
  std::int64_t chunks = 0;
};

template <class Archive>
void serialize(Archive& ar, ReplayMeta& m) {
  ar(m.layout.num_agents, m.layout.obs_dim, m.layout.act_dim, m.layout.capacity, m.size, m.cursor,
     m.total_added, m.per_chunk, m.chunks);
}

}  // namespace

std::int64_t floats_per_transition(const ReplayLayout& layout) {
  const std::int64_t n = layout.num_agents;
  return 2 * n * layout.obs_dim + n * layout.act_dim + n;
}

void validate(const ReplayLayout& layout) {
  check_range("num_agents", layout.num_agents, 1, 1024);
  check_range("obs_dim", layout.obs_dim, 1, 65536);
  check_range("act_dim", layout.act_dim, 1, 65536);
  check_range("capacity", layout.capacity, 1, max_replay_capacity);
  const std::int64_t per_slot = floats_per_transition(layout) * 4 + 1;
  if (per_slot > max_replay_bytes / layout.capacity) {
    throw std::invalid_argument(
        "replay: capacity " + std::to_string(layout.capacity) + " x " + std::to_string(per_slot) +
        " bytes per transition exceeds the limit of " + std::to_string(max_replay_bytes >> 30) +
        " GiB (at most " + std::to_string(max_replay_bytes / per_slot) + " transitions)");
  }
}

Minibatch::Minibatch(const ReplayLayout& layout, std::int64_t batch)
    : obs(batch, layout.num_agents * layout.obs_dim),
      act(batch, layout.num_agents * layout.act_dim),
      rew(batch, layout.num_agents),
      next_obs(batch, layout.num_agents * layout.obs_dim),
      terminal(batch, 1),
      discount(batch, 1) {}

template <class T>
ReplayBuffer::Storage<T>::Storage(std::size_t count) : size_(count) {
  constexpr std::size_t huge = std::size_t{2} << 20;
  const std::size_t bytes = std::max<std::size_t>(1, count * sizeof(T));
  // Small arrays (tests, tiny layouts) stay on ordinary cache-line-aligned memory.
  const std::size_t alignment = bytes >= 2 * huge ? huge : 64;
  const std::size_t rounded = (bytes + alignment - 1) / alignment * alignment;
  void* p = std::aligned_alloc(alignment, rounded);
  if (p == nullptr) throw std::bad_alloc();
  // Only a hint: without transparent huge pages the buffer works the same, a little slower.
  if (alignment == huge) ::madvise(p, rounded, MADV_HUGEPAGE);
  std::memset(p, 0, bytes);
  data_ = static_cast<T*>(p);
}

template <class T>
ReplayBuffer::Storage<T>& ReplayBuffer::Storage<T>::operator=(Storage&& other) noexcept {
  if (this != &other) {
    std::free(data_);
    data_ = other.data_;
    size_ = other.size_;
    other.data_ = nullptr;
    other.size_ = 0;
  }
  return *this;
}

template <class T>
ReplayBuffer::Storage<T>::~Storage() {
  std::free(data_);
}

template class ReplayBuffer::Storage<float>;
template class ReplayBuffer::Storage<std::uint8_t>;

ReplayBuffer::ReplayBuffer(const ReplayLayout& layout) : layout_(layout) {
  validate(layout_);
  const auto cap = static_cast<std::size_t>(layout_.capacity);
  const auto n = static_cast<std::size_t>(layout_.num_agents);
  obs_ = Storage<float>(n * static_cast<std::size_t>(layout_.obs_dim) * cap);
  act_ = Storage<float>(n * static_cast<std::size_t>(layout_.act_dim) * cap);
  rew_ = Storage<float>(n * cap);
  next_obs_ = Storage<float>(obs_.size());
  flags_ = Storage<std::uint8_t>(cap);
}

void ReplayBuffer::add_batch(const TransitionBatch& batch) {
  const std::int64_t b = batch.size;
  if (b < 1 || b > layout_.capacity) {
    throw std::invalid_argument("replay: add_batch of " + std::to_string(b) +
                                " transitions (valid range 1.." + std::to_string(layout_.capacity) +
                                ")");
  }
  const auto n = static_cast<std::size_t>(layout_.num_agents);
  const auto ub = static_cast<std::size_t>(b);
  const std::size_t obs_size = n * static_cast<std::size_t>(layout_.obs_dim) * ub;
  const std::size_t act_size = n * static_cast<std::size_t>(layout_.act_dim) * ub;
  const bool has_ends = !batch.episode_end.empty();
  if (batch.obs.size() != obs_size || batch.next_obs.size() != obs_size ||
      batch.act.size() != act_size || batch.rew.size() != n * ub || batch.terminal.size() != ub ||
      (has_ends && batch.episode_end.size() != ub)) {
    throw std::invalid_argument(
        "replay: add_batch spans have sizes obs " + std::to_string(batch.obs.size()) + ", act " +
        std::to_string(batch.act.size()) + ", rew " + std::to_string(batch.rew.size()) +
        ", next_obs " + std::to_string(batch.next_obs.size()) + ", terminal " +
        std::to_string(batch.terminal.size()) + ", episode_end " +
        std::to_string(batch.episode_end.size()) + " (expected " + std::to_string(obs_size) + ", " +
        std::to_string(act_size) + ", " + std::to_string(n * ub) + ", " + std::to_string(obs_size) +
        ", " + std::to_string(ub) + ", " + std::to_string(ub) + " or 0)");
  }
  for (std::uint8_t t : batch.terminal) {
    if (t > 1)
      throw std::invalid_argument("replay: terminal flag " + std::to_string(t) + " (0 or 1)");
  }
  for (std::uint8_t e : batch.episode_end) {
    if (e > 1)
      throw std::invalid_argument("replay: episode_end flag " + std::to_string(e) + " (0 or 1)");
  }
  const std::int64_t cap = layout_.capacity;
  const std::int64_t obs_features = layout_.num_agents * layout_.obs_dim;
  const std::int64_t act_features = layout_.num_agents * layout_.act_dim;
  for (std::int64_t f = 0; f < obs_features; ++f) {
    put_column(obs_.data() + f * cap, cap, cursor_, batch.obs.data() + f * b, b);
    put_column(next_obs_.data() + f * cap, cap, cursor_, batch.next_obs.data() + f * b, b);
  }
  for (std::int64_t f = 0; f < act_features; ++f) {
    put_column(act_.data() + f * cap, cap, cursor_, batch.act.data() + f * b, b);
  }
  for (std::int64_t f = 0; f < layout_.num_agents; ++f) {
    put_column(rew_.data() + f * cap, cap, cursor_, batch.rew.data() + f * b, b);
  }
  for (std::int64_t k = 0; k < b; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const std::uint8_t end = has_ends && batch.episode_end[uk] != 0 ? episode_end_flag : 0;
    flags_.data()[(cursor_ + k) % cap] =
        static_cast<std::uint8_t>((batch.terminal[uk] != 0 ? terminal_flag : 0) | end);
  }
  cursor_ = (cursor_ + b) % cap;
  size_ = std::min(cap, size_ + b);
  total_added_ += static_cast<std::uint64_t>(b);
}

namespace {

// out[k] uniform in [0, n) from philox_words(seed, stream, k / 4, counter)[k % 4], by Lemire's
// multiply-shift (exact for n < 2^32: capacity <= 10^8).
void uniform_below(std::uint64_t seed, rng::Stream stream, std::uint64_t counter, std::int64_t n,
                   std::span<std::int64_t> out) {
  const auto range = static_cast<std::uint64_t>(n);
  for (std::size_t k = 0; k < out.size(); k += 4) {
    const std::array<std::uint32_t, 4> words =
        rng::philox_words(seed, stream, static_cast<std::uint32_t>(k / 4), counter);
    const std::size_t m = std::min<std::size_t>(4, out.size() - k);
    for (std::size_t j = 0; j < m; ++j) {
      out[k + j] = static_cast<std::int64_t>((static_cast<std::uint64_t>(words[j]) * range) >> 32U);
    }
  }
}

}  // namespace

void ReplayBuffer::sample_indices(std::uint64_t seed, std::uint64_t update_counter,
                                  std::span<std::int64_t> out) const {
  if (size_ == 0) throw std::logic_error("replay: sample_indices on an empty buffer");
  uniform_below(seed, rng::Stream::minibatch, update_counter, size_, out);
}

void ReplayBuffer::sample_recent_indices(std::uint64_t seed, std::uint64_t update_counter,
                                         std::int64_t window, std::span<std::int64_t> out) const {
  if (size_ == 0) throw std::logic_error("replay: sample_recent_indices on an empty buffer");
  if (window < 0) {
    throw std::invalid_argument("replay: window " + std::to_string(window) +
                                " is outside the valid range 0.. (0 = the whole buffer)");
  }
  // Offsets back from the newest transition, which sits just before the cursor.
  uniform_below(seed, rng::Stream::approx_minibatch, update_counter,
                window == 0 ? size_ : std::min(window, size_), out);
  const std::int64_t capacity = layout_.capacity;
  const std::int64_t newest = (cursor_ + capacity - 1) % capacity;
  for (std::int64_t& back : out) back = (newest - back + capacity) % capacity;
}

void ReplayBuffer::gather(std::span<const std::int64_t> indices, const par::Executor& executor,
                          const MinibatchView& out) const {
  const auto batch = static_cast<Eigen::Index>(indices.size());
  const Eigen::Index obs_features = layout_.num_agents * layout_.obs_dim;
  const Eigen::Index act_features = layout_.num_agents * layout_.act_dim;
  auto check = [&](const char* name, const Eigen::Ref<Eigen::MatrixXf>& m, Eigen::Index cols) {
    if (m.rows() != batch || m.cols() != cols) {
      throw std::invalid_argument(std::string("replay: gather output ") + name + " is " +
                                  std::to_string(m.rows()) + "x" + std::to_string(m.cols()) +
                                  " (expected " + std::to_string(batch) + "x" +
                                  std::to_string(cols) + ")");
    }
  };
  check("obs", out.obs, obs_features);
  check("act", out.act, act_features);
  check("rew", out.rew, layout_.num_agents);
  check("next_obs", out.next_obs, obs_features);
  check("terminal", out.terminal, 1);
  for (std::int64_t i : indices) {
    if (i < 0 || i >= size_) {
      throw std::out_of_range("replay: gather index " + std::to_string(i) +
                              " is outside the valid range 0.." + std::to_string(size_ - 1));
    }
  }
  const std::int64_t cap = layout_.capacity;
  const std::int64_t blocks = par::num_blocks_for(batch, gather_block_size);
  executor.for_each_block(blocks, [&](std::int64_t block) {
    const std::int64_t r0 = block * gather_block_size;
    const std::int64_t r1 = std::min<std::int64_t>(batch, r0 + gather_block_size);
    const std::int64_t* idx = indices.data();
    auto copy_field = [&](const Storage<float>& store, const Eigen::Ref<Eigen::MatrixXf>& dst,
                          Eigen::Index features) {
      // dst is a Ref to caller memory; writing through a copy of the Ref writes that memory.
      for (Eigen::Index f = 0; f < features; ++f) {
        const float* column = store.data() + f * cap;
        float* d = const_cast<float*>(dst.col(f).data());
        for (std::int64_t r = r0; r < r1; ++r) d[r] = column[idx[r]];
      }
    };
    copy_field(obs_, out.obs, obs_features);
    copy_field(act_, out.act, act_features);
    copy_field(rew_, out.rew, layout_.num_agents);
    copy_field(next_obs_, out.next_obs, obs_features);
    float* t = const_cast<float*>(out.terminal.col(0).data());
    for (std::int64_t r = r0; r < r1; ++r) {
      t[r] = (flags_.data()[idx[r]] & terminal_flag) != 0 ? 1.0F : 0.0F;
    }
  });
}

void ReplayBuffer::gather_n_step(std::span<const std::int64_t> indices, const NStepReturn& n_step,
                                 const par::Executor& executor, const MinibatchView& out) const {
  check_range("n-step", n_step.steps, 1, max_n_step);
  check_range("n-step stride", n_step.stride, 1, layout_.capacity);
  if (!(n_step.gamma >= 0.0F && n_step.gamma <= 1.0F)) {
    throw std::invalid_argument("replay: n-step gamma " + std::to_string(n_step.gamma) +
                                " is outside the valid range [0, 1]");
  }
  const auto batch = static_cast<Eigen::Index>(indices.size());
  if (out.discount.rows() != batch || out.discount.cols() != 1) {
    throw std::invalid_argument(
        "replay: gather_n_step output discount is " + std::to_string(out.discount.rows()) + "x" +
        std::to_string(out.discount.cols()) + " (expected " + std::to_string(batch) + "x1)");
  }
  gather(indices, executor, out);  // o, a, r, o', terminal of the first transition; checks
  const std::int64_t cap = layout_.capacity;
  const std::int64_t stride = n_step.stride;
  const std::int64_t newest = (cursor_ + cap - 1) % cap;
  const std::int64_t obs_features = layout_.num_agents * layout_.obs_dim;
  const std::int64_t blocks = par::num_blocks_for(batch, gather_block_size);
  executor.for_each_block(blocks, [&](std::int64_t block) {
    const std::int64_t r0 = block * gather_block_size;
    const std::int64_t r1 = std::min<std::int64_t>(batch, r0 + gather_block_size);
    float* discount = const_cast<float*>(out.discount.col(0).data());
    float* terminal = const_cast<float*>(out.terminal.col(0).data());
    for (std::int64_t r = r0; r < r1; ++r) {
      std::int64_t last = indices[static_cast<std::size_t>(r)];
      float factor = n_step.gamma;  // gamma^m after m transitions
      for (int m = 1; m < n_step.steps; ++m) {
        // The formation's next transition exists when at least `stride` newer ones do.
        const std::int64_t newer = (newest - last + cap) % cap;
        if ((flags_.data()[last] & (terminal_flag | episode_end_flag)) != 0 || newer < stride) {
          break;
        }
        last = (last + stride) % cap;
        for (int a = 0; a < layout_.num_agents; ++a) {
          float& sum = const_cast<float*>(out.rew.col(a).data())[r];
          sum += factor * rew_.data()[a * cap + last];
        }
        factor *= n_step.gamma;
      }
      discount[r] = factor;
      if (last == indices[static_cast<std::size_t>(r)]) continue;
      for (std::int64_t f = 0; f < obs_features; ++f) {
        const_cast<float*>(out.next_obs.col(f).data())[r] = next_obs_.data()[f * cap + last];
      }
      terminal[r] = (flags_.data()[last] & terminal_flag) != 0 ? 1.0F : 0.0F;
    }
  });
}

const float* ReplayBuffer::obs_column(int agent, int feature) const {
  return obs_.data() +
         (static_cast<std::int64_t>(agent) * layout_.obs_dim + feature) * layout_.capacity;
}
const float* ReplayBuffer::act_column(int agent, int component) const {
  return act_.data() +
         (static_cast<std::int64_t>(agent) * layout_.act_dim + component) * layout_.capacity;
}
const float* ReplayBuffer::rew_column(int agent) const {
  return rew_.data() + static_cast<std::int64_t>(agent) * layout_.capacity;
}
const float* ReplayBuffer::next_obs_column(int agent, int feature) const {
  return next_obs_.data() +
         (static_cast<std::int64_t>(agent) * layout_.obs_dim + feature) * layout_.capacity;
}

void ReplayBuffer::save(CheckpointWriter& writer, std::string_view prefix) const {
  if (prefix.empty() || prefix.size() > 20) {
    throw std::invalid_argument("replay: section prefix '" + std::string(prefix) +
                                "' (1..20 characters)");
  }
  const std::int64_t per_chunk = chunk_slots(layout_);
  const std::int64_t chunks = par::num_blocks_for(size_, per_chunk);
  writer.add_section(std::string(prefix) + ".meta", [&](SectionWriter& w) {
    w.value(replay_section_version);
    w.object(ReplayMeta{layout_, size_, cursor_, total_added_, per_chunk, chunks});
  });
  const std::int64_t cap = layout_.capacity;
  const std::int64_t obs_features = layout_.num_agents * layout_.obs_dim;
  const std::int64_t act_features = layout_.num_agents * layout_.act_dim;
  for (std::int64_t c = 0; c < chunks; ++c) {
    const std::int64_t s0 = c * per_chunk;
    const std::int64_t len = std::min(per_chunk, size_ - s0);
    const auto ulen = static_cast<std::size_t>(len);
    writer.add_section(section_name(prefix, c), [&](SectionWriter& w) {
      w.value(s0);
      w.value(len);
      auto field = [&](const Storage<float>& store, std::int64_t features) {
        for (std::int64_t f = 0; f < features; ++f) {
          w.floats(std::span<const float>(store.data() + f * cap + s0, ulen));
        }
      };
      field(obs_, obs_features);
      field(act_, act_features);
      field(rew_, layout_.num_agents);
      field(next_obs_, obs_features);
      w.values<std::uint8_t>(std::span<const std::uint8_t>(flags_.data() + s0, ulen));
    });
  }
}

void ReplayBuffer::load(const CheckpointReader& reader, std::string_view prefix) {
  const std::int64_t per_chunk_expected = chunk_slots(layout_);
  std::int64_t size = 0, cursor = 0, chunks = 0;
  std::uint64_t total = 0;
  reader.read_section(std::string(prefix) + ".meta", [&](SectionReader& r) {
    const auto version = r.value<std::uint32_t>();
    if (version != replay_section_version) {
      r.fail("replay section version " + std::to_string(version),
             "expected " + std::to_string(replay_section_version));
    }
    ReplayMeta stored;
    r.object(stored);
    const auto [agents, obs_dim, act_dim, capacity] = stored.layout;
    if (agents != layout_.num_agents || obs_dim != layout_.obs_dim || act_dim != layout_.act_dim ||
        capacity != layout_.capacity) {
      r.fail("stored layout is agents " + std::to_string(agents) + ", obs_dim " +
                 std::to_string(obs_dim) + ", act_dim " + std::to_string(act_dim) + ", capacity " +
                 std::to_string(capacity),
             "expected agents " + std::to_string(layout_.num_agents) + ", obs_dim " +
                 std::to_string(layout_.obs_dim) + ", act_dim " + std::to_string(layout_.act_dim) +
                 ", capacity " + std::to_string(layout_.capacity));
    }
    size = stored.size;
    cursor = stored.cursor;
    total = stored.total_added;
    const std::int64_t per_chunk = stored.per_chunk;
    chunks = stored.chunks;
    if (size < 0 || size > capacity) {
      r.fail("size " + std::to_string(size), "0.." + std::to_string(capacity));
    }
    if (cursor < 0 || cursor >= capacity || (size < capacity && cursor != size)) {
      r.fail(
          "cursor " + std::to_string(cursor) + " with size " + std::to_string(size),
          size < capacity ? "cursor == size while filling" : "0.." + std::to_string(capacity - 1));
    }
    if (total < static_cast<std::uint64_t>(size)) {
      r.fail("total_added " + std::to_string(total), "at least size " + std::to_string(size));
    }
    if (per_chunk != per_chunk_expected) {
      r.fail("chunk size " + std::to_string(per_chunk),
             "expected " + std::to_string(per_chunk_expected));
    }
    if (chunks != par::num_blocks_for(size, per_chunk)) {
      r.fail(std::to_string(chunks) + " chunks",
             "expected " + std::to_string(par::num_blocks_for(size, per_chunk)));
    }
  });
  const std::int64_t cap = layout_.capacity;
  const std::int64_t obs_features = layout_.num_agents * layout_.obs_dim;
  const std::int64_t act_features = layout_.num_agents * layout_.act_dim;
  for (std::int64_t c = 0; c < chunks; ++c) {
    reader.read_section(section_name(prefix, c), [&](SectionReader& r) {
      const std::int64_t s0_expected = c * per_chunk_expected;
      const std::int64_t len_expected = std::min(per_chunk_expected, size - s0_expected);
      const auto s0 = r.value<std::int64_t>();
      const auto len = r.value<std::int64_t>();
      if (s0 != s0_expected || len != len_expected) {
        r.fail("chunk holds slots " + std::to_string(s0) + " + " + std::to_string(len),
               "expected " + std::to_string(s0_expected) + " + " + std::to_string(len_expected));
      }
      const auto ulen = static_cast<std::size_t>(len);
      auto field = [&](Storage<float>& store, std::int64_t features, const char* what) {
        for (std::int64_t f = 0; f < features; ++f) {
          r.values_exact<float>(std::span<float>(store.data() + f * cap + s0, ulen), what);
        }
      };
      field(obs_, obs_features, "obs column");
      field(act_, act_features, "act column");
      field(rew_, layout_.num_agents, "rew column");
      field(next_obs_, obs_features, "next_obs column");
      std::span<std::uint8_t> t(flags_.data() + s0, ulen);
      r.values_exact<std::uint8_t>(t, "flags column");
      for (std::uint8_t v : t) {
        if (v > (terminal_flag | episode_end_flag)) {
          r.fail("transition flags " + std::to_string(v), "0..3 (terminal 1 | episode end 2)");
        }
      }
    });
  }
  size_ = size;
  cursor_ = cursor;
  total_added_ = total;
}

}  // namespace formation::replay
