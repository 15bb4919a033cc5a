#include "formation/lib/replay.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "checkpoint_bytes.h"
#include "formation/core/checkpoint_file.h"
#include "formation/core/rng.h"
#include "support/alloc_counter.h"

namespace formation::replay {
namespace {

// Every stored value encodes where it came from, so a misplaced copy is visible.
// field: 0 obs, 1 act, 2 rew, 3 next_obs.
float code(int field, int agent, int feature, std::int64_t transition) {
  return static_cast<float>(field * 1000000 + agent * 100000 + feature * 1000) +
         static_cast<float>(transition % 1000);
}

// Transitions first..first+B-1 in the env's SoA layout.
struct EnvBatch {
  std::vector<float> obs, act, rew, next_obs;
  std::vector<std::uint8_t> terminal;
  std::int64_t size;
  EnvBatch(const ReplayLayout& l, std::int64_t first, std::int64_t b)
      : obs(static_cast<std::size_t>(l.num_agents * l.obs_dim * b), 0.0F),
        act(static_cast<std::size_t>(l.num_agents * l.act_dim * b), 0.0F),
        rew(static_cast<std::size_t>(l.num_agents * b), 0.0F),
        next_obs(obs.size(), 0.0F),
        terminal(static_cast<std::size_t>(b), 0),
        size(b) {
    for (std::int64_t k = 0; k < b; ++k) {
      const std::int64_t t = first + k;
      for (int a = 0; a < l.num_agents; ++a) {
        for (int f = 0; f < l.obs_dim; ++f) {
          const auto at = static_cast<std::size_t>((a * l.obs_dim + f) * b + k);
          obs[at] = code(0, a, f, t);
          next_obs[at] = code(3, a, f, t);
        }
        for (int c = 0; c < l.act_dim; ++c) {
          act[static_cast<std::size_t>((a * l.act_dim + c) * b + k)] = code(1, a, c, t);
        }
        rew[static_cast<std::size_t>(a * b + k)] = code(2, a, 0, t);
      }
      terminal[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(t % 3 == 0);
    }
  }
  TransitionBatch view() const { return {obs, act, rew, next_obs, terminal, size, {}}; }
};

const ReplayLayout small{2, 3, 2, 10};

// Checks that slot s holds transition expected[s].
void expect_slots(const ReplayBuffer& buf, const std::vector<std::int64_t>& expected) {
  const ReplayLayout& l = buf.layout();
  for (std::size_t s = 0; s < expected.size(); ++s) {
    const std::int64_t t = expected[s];
    for (int a = 0; a < l.num_agents; ++a) {
      for (int f = 0; f < l.obs_dim; ++f) {
        ASSERT_EQ(buf.obs_column(a, f)[s], code(0, a, f, t)) << "slot " << s;
        ASSERT_EQ(buf.next_obs_column(a, f)[s], code(3, a, f, t)) << "slot " << s;
      }
      for (int c = 0; c < l.act_dim; ++c) ASSERT_EQ(buf.act_column(a, c)[s], code(1, a, c, t));
      ASSERT_EQ(buf.rew_column(a)[s], code(2, a, 0, t));
    }
    ASSERT_EQ(buf.flags_column()[s], t % 3 == 0 ? 1 : 0);
  }
}

TEST(ReplayLayout, Validation) {
  EXPECT_NO_THROW(validate(small));
  try {
    validate({4, 12, 2, 0});
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "replay: capacity 0 is outside the valid range 1..100000000");
  }
  EXPECT_THROW(validate({4, 12, 2, 100'000'001}), std::invalid_argument);
  EXPECT_THROW(validate({0, 12, 2, 10}), std::invalid_argument);
  EXPECT_THROW(validate({4, 0, 2, 10}), std::invalid_argument);
  EXPECT_THROW(validate({4, 12, 0, 10}), std::invalid_argument);
  try {
    validate({1024, 65536, 2, 100'000'000});
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds the limit of 64 GiB"), std::string::npos)
        << e.what();
  }
  // The paper-scale buffer: 4 agents, 12 observations, 10^6 transitions.
  EXPECT_EQ(floats_per_transition({4, 12, 2, 1'000'000}), 2 * 48 + 8 + 4);
}

TEST(ReplayBuffer, ContentAfterWrapAroundIsExact) {
  ReplayBuffer buf(small);
  EXPECT_EQ(buf.size(), 0);
  // Batches of 4 into capacity 10: wraps in the middle of the third batch.
  std::int64_t t = 0;
  for (int i = 0; i < 7; ++i) {
    buf.add_batch(EnvBatch(small, t, 4).view());
    t += 4;
    EXPECT_EQ(buf.size(), std::min<std::int64_t>(t, 10));
    EXPECT_EQ(buf.cursor(), t % 10);
  }
  // 28 transitions: slot s holds the last transition t < 28 with t % 10 == s.
  expect_slots(buf, {20, 21, 22, 23, 24, 25, 26, 27, 18, 19});
  EXPECT_EQ(buf.total_added(), 28U);

  // A batch as large as the capacity overwrites everything, starting at the cursor (8).
  buf.add_batch(EnvBatch(small, 100, 10).view());
  expect_slots(buf, {102, 103, 104, 105, 106, 107, 108, 109, 100, 101});
  EXPECT_EQ(buf.cursor(), 8);
}

TEST(ReplayBuffer, PartialFillKeepsOrder) {
  ReplayBuffer buf(small);
  buf.add_batch(EnvBatch(small, 0, 3).view());
  buf.add_batch(EnvBatch(small, 3, 3).view());
  EXPECT_EQ(buf.size(), 6);
  EXPECT_EQ(buf.cursor(), 6);
  expect_slots(buf, {0, 1, 2, 3, 4, 5});
}

TEST(ReplayBuffer, RejectsMismatchedBatches) {
  ReplayBuffer buf(small);
  EnvBatch b(small, 0, 4);
  TransitionBatch v = b.view();
  v.size = 5;
  EXPECT_THROW(buf.add_batch(v), std::invalid_argument);
  v = b.view();
  v.size = 11;
  EXPECT_THROW(buf.add_batch(v), std::invalid_argument);
  v = b.view();
  v.rew = std::span<const float>(b.rew.data(), b.rew.size() - 1);
  EXPECT_THROW(buf.add_batch(v), std::invalid_argument);
  b.terminal[1] = 2;
  EXPECT_THROW(buf.add_batch(b.view()), std::invalid_argument);
  EXPECT_EQ(buf.size(), 0);
}

TEST(ReplayBuffer, SamplingIsAPureFunctionOfSeedCounterAndSize) {
  ReplayBuffer buf({1, 1, 1, 1000});
  buf.add_batch(EnvBatch({1, 1, 1, 1000}, 0, 700).view());
  std::vector<std::int64_t> a(1024), b(1024), c(1024), shorter(37);
  buf.sample_indices(42, 5, a);
  buf.sample_indices(42, 5, b);
  buf.sample_indices(42, 6, c);
  buf.sample_indices(42, 5, shorter);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_TRUE(std::equal(shorter.begin(), shorter.end(), a.begin()));
  for (std::int64_t i : a) {
    ASSERT_GE(i, 0);
    ASSERT_LT(i, 700);
  }
  std::vector<std::int64_t> other_seed(1024);
  buf.sample_indices(43, 5, other_seed);
  EXPECT_NE(a, other_seed);
  const ReplayBuffer empty({1, 1, 1, 10});
  EXPECT_THROW(empty.sample_indices(1, 0, a), std::logic_error);
}

TEST(ReplayBuffer, SamplingIsRoughlyUniform) {
  ReplayBuffer buf({1, 1, 1, 10});
  buf.add_batch(EnvBatch({1, 1, 1, 10}, 0, 10).view());
  std::vector<std::int64_t> counts(10, 0), idx(1000);
  for (std::uint64_t u = 0; u < 100; ++u) {
    buf.sample_indices(7, u, idx);
    for (std::int64_t i : idx) counts[static_cast<std::size_t>(i)]++;
  }
  // 100000 draws: each count is 10000 +- 3 sd (sd = 95) for a uniform draw.
  for (std::int64_t n : counts) {
    EXPECT_GT(n, 9700);
    EXPECT_LT(n, 10300);
  }
}

// The inferred mode's latest samples: after wrap-around the window covers exactly the newest
// transitions (slots behind the cursor), uniformly, and nothing older.
TEST(ReplayBuffer, RecentSamplingCoversExactlyTheNewestTransitions) {
  ReplayBuffer buf(small);
  std::int64_t t = 0;
  for (int i = 0; i < 7; ++i) {  // 28 transitions into capacity 10: cursor 8
    buf.add_batch(EnvBatch(small, t, 4).view());
    t += 4;
  }
  std::vector<std::int64_t> idx(4000);
  buf.sample_recent_indices(11, 3, 4, idx);
  std::vector<std::int64_t> counts(10, 0);
  for (std::int64_t i : idx) {
    ASSERT_GE(i, 0);
    ASSERT_LT(i, 10);
    counts[static_cast<std::size_t>(i)]++;
  }
  // Newest four: transitions 24..27 in slots 4..7 (expect_slots in the wrap-around test).
  for (std::int64_t s = 0; s < 10; ++s) {
    const bool in_window = s >= 4 && s <= 7;
    if (in_window) {
      EXPECT_GT(counts[static_cast<std::size_t>(s)], 850) << "slot " << s;  // 1000 +- 5 sd
      EXPECT_LT(counts[static_cast<std::size_t>(s)], 1150) << "slot " << s;
    } else {
      EXPECT_EQ(counts[static_cast<std::size_t>(s)], 0) << "slot " << s;
    }
  }
  // A window across the ring's seam (newest 9: slots 9, 0..7) and window 0 = everything.
  buf.sample_recent_indices(11, 4, 9, idx);
  for (std::int64_t i : idx) EXPECT_NE(i, 8);
  std::vector<std::int64_t> all(4000);
  buf.sample_recent_indices(11, 4, 0, all);
  EXPECT_NE(std::count(all.begin(), all.end(), 8), 0);
  // Before the first wrap the newest transition is the one just written.
  ReplayBuffer partial(small);
  partial.add_batch(EnvBatch(small, 0, 3).view());
  partial.sample_recent_indices(11, 5, 1, idx);
  for (std::int64_t i : idx) EXPECT_EQ(i, 2);
  // A pure function of (seed, counter, window), independent of the uniform sampler's stream.
  std::vector<std::int64_t> again(4000), uniform(4000);
  buf.sample_recent_indices(11, 3, 0, idx);
  buf.sample_recent_indices(11, 3, 0, again);
  buf.sample_indices(11, 3, uniform);
  EXPECT_EQ(idx, again);
  EXPECT_NE(idx, uniform);
  EXPECT_THROW(buf.sample_recent_indices(11, 3, -1, idx), std::invalid_argument);
  const ReplayBuffer empty(small);
  EXPECT_THROW(empty.sample_recent_indices(1, 0, 4, idx), std::logic_error);
}

TEST(ReplayBuffer, GatherCopiesTheSampledTransitions) {
  const ReplayLayout l{3, 4, 2, 500};
  ReplayBuffer buf(l);
  buf.add_batch(EnvBatch(l, 0, 300).view());
  buf.add_batch(EnvBatch(l, 300, 300).view());  // wraps: slot s holds 500 + s for s < 100
  std::vector<std::int64_t> idx(1000);
  buf.sample_indices(3, 0, idx);
  Minibatch mb(l, 1000);
  par::Executor ex({2, par::Backend::openmp});
  buf.gather(idx, ex, mb.view());
  for (std::size_t r = 0; r < idx.size(); ++r) {
    const std::int64_t s = idx[r];
    const std::int64_t t = s < 100 ? 500 + s : s;
    const auto row = static_cast<Eigen::Index>(r);
    for (int a = 0; a < 3; ++a) {
      for (int f = 0; f < 4; ++f) {
        ASSERT_EQ(mb.obs(row, a * 4 + f), code(0, a, f, t));
        ASSERT_EQ(mb.next_obs(row, a * 4 + f), code(3, a, f, t));
      }
      for (int c = 0; c < 2; ++c) ASSERT_EQ(mb.act(row, a * 2 + c), code(1, a, c, t));
      ASSERT_EQ(mb.rew(row, a), code(2, a, 0, t));
    }
    ASSERT_EQ(mb.terminal(row, 0), t % 3 == 0 ? 1.0F : 0.0F);
  }
  // Wrong output shapes and indices outside the buffer are rejected.
  Minibatch wrong(l, 999);
  EXPECT_THROW(buf.gather(idx, ex, wrong.view()), std::invalid_argument);
  idx[17] = 500;
  EXPECT_THROW(buf.gather(idx, ex, mb.view()), std::out_of_range);
}

// 12 iterations of B = 4 formations into 40 slots (transition t = 4 * iteration + formation at
// slot t % 40; t in [8, 48) are held). Formation 1's episode ends at iterations 5 and 9;
// formation 2's is terminal at iteration 7.
constexpr std::int64_t n_step_formations = 4;
constexpr std::int64_t n_step_transitions = 48;
bool n_step_ends(std::int64_t t) { return t == 21 || t == 37 || t == 30; }
bool n_step_terminal(std::int64_t t) { return t == 30; }

ReplayBuffer n_step_buffer(const ReplayLayout& l) {
  ReplayBuffer buf(l);
  for (std::int64_t t = 0; t < n_step_transitions; t += n_step_formations) {
    EnvBatch b(l, t, n_step_formations);
    std::vector<std::uint8_t> ends(static_cast<std::size_t>(n_step_formations), 0);
    for (std::int64_t k = 0; k < n_step_formations; ++k) {
      b.terminal[static_cast<std::size_t>(k)] = n_step_terminal(t + k) ? 1 : 0;
      ends[static_cast<std::size_t>(k)] = n_step_ends(t + k) ? 1 : 0;
    }
    TransitionBatch v = b.view();
    v.episode_end = ends;
    buf.add_batch(v);
  }
  return buf;
}

TEST(ReplayBuffer, NStepReturnsFollowTheFormationAndStopAtEpisodeEnds) {
  const ReplayLayout l{2, 3, 2, 40};
  const ReplayBuffer buf = n_step_buffer(l);
  const float gamma = 0.5F;
  // Transition, and the transitions its 3-step return sums: its formation's next ones, ending
  // after an episode end and at the newest iteration.
  const std::vector<std::pair<std::int64_t, std::vector<std::int64_t>>> cases = {
      {8, {8, 12, 16}},    // formation 0, a full 3-step return
      {21, {21}},          // the end of an episode: one step
      {17, {17, 21}},      // stops after the episode end at 21
      {13, {13, 17, 21}},  // reaches it at the third step
      {26, {26, 30}},      // a terminal transition: stops, and terminal holds
      {40, {40, 44}},      // the newest iteration has no successor
      {47, {47}},          // itself among the newest
      {25, {25, 29, 33}},  // formation 1 after its first end: a new episode
  };
  std::vector<std::int64_t> idx;
  for (const auto& c : cases) idx.push_back(c.first % l.capacity);
  Minibatch mb(l, static_cast<std::int64_t>(idx.size()));
  buf.gather_n_step(idx, {3, gamma, n_step_formations}, par::Executor({2, par::Backend::openmp}),
                    mb.view());
  for (std::size_t r = 0; r < cases.size(); ++r) {
    const auto& [first, summed] = cases[r];
    const std::int64_t last = summed.back();
    float factor = gamma;
    for (int a = 0; a < l.num_agents; ++a) {
      float expected = code(2, a, 0, first);
      float f = gamma;
      for (std::size_t m = 1; m < summed.size(); ++m) {
        expected += f * code(2, a, 0, summed[m]);
        f *= gamma;
      }
      factor = f;
      EXPECT_EQ(mb.rew(static_cast<Eigen::Index>(r), a), expected) << "transition " << first;
      for (int o = 0; o < l.obs_dim; ++o) {
        EXPECT_EQ(mb.obs(static_cast<Eigen::Index>(r), a * l.obs_dim + o), code(0, a, o, first));
        EXPECT_EQ(mb.next_obs(static_cast<Eigen::Index>(r), a * l.obs_dim + o), code(3, a, o, last))
            << "transition " << first;
      }
    }
    EXPECT_EQ(mb.discount(static_cast<Eigen::Index>(r), 0), factor) << "transition " << first;
    EXPECT_EQ(mb.terminal(static_cast<Eigen::Index>(r), 0), n_step_terminal(last) ? 1.0F : 0.0F)
        << "transition " << first;
  }
}

TEST(ReplayBuffer, OneStepReturnIsGatherWithDiscountGamma) {
  const ReplayLayout l{2, 3, 2, 40};
  const ReplayBuffer buf = n_step_buffer(l);
  std::vector<std::int64_t> idx(33);
  buf.sample_indices(5, 2, idx);
  par::Executor ex;
  Minibatch one(l, 33), plain(l, 33);
  buf.gather_n_step(idx, {1, 0.9F, n_step_formations}, ex, one.view());
  buf.gather(idx, ex, plain.view());
  EXPECT_EQ(one.obs, plain.obs);
  EXPECT_EQ(one.act, plain.act);
  EXPECT_EQ(one.rew, plain.rew);
  EXPECT_EQ(one.next_obs, plain.next_obs);
  EXPECT_EQ(one.terminal, plain.terminal);
  EXPECT_TRUE((one.discount.array() == 0.9F).all());
  // Episode ends are flags beside terminal; gather's terminal column holds terminal alone.
  EXPECT_EQ(buf.flags_column()[21 % 40], ReplayBuffer::episode_end_flag);
  EXPECT_EQ(buf.flags_column()[30 % 40],
            ReplayBuffer::terminal_flag | ReplayBuffer::episode_end_flag);
}

TEST(ReplayBuffer, NStepRejectsParametersOutsideTheirRanges) {
  const ReplayLayout l{2, 3, 2, 40};
  const ReplayBuffer buf = n_step_buffer(l);
  std::vector<std::int64_t> idx(8, 3);
  par::Executor ex;
  Minibatch mb(l, 8);
  const auto message = [&](const NStepReturn& n) {
    try {
      buf.gather_n_step(idx, n, ex, mb.view());
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({0, 0.9F, 4}), "replay: n-step 0 is outside the valid range 1..64");
  EXPECT_EQ(message({65, 0.9F, 4}), "replay: n-step 65 is outside the valid range 1..64");
  EXPECT_EQ(message({3, 0.9F, 41}), "replay: n-step stride 41 is outside the valid range 1..40");
  EXPECT_NE(message({3, 1.5F, 4}).find("gamma"), std::string::npos);
  EnvBatch b(l, 0, 4);
  TransitionBatch v = b.view();
  const std::vector<std::uint8_t> ends = {0, 2, 0, 0};
  v.episode_end = ends;
  ReplayBuffer other(l);
  EXPECT_THROW(other.add_batch(v), std::invalid_argument);
  const std::vector<std::uint8_t> short_ends = {0, 1};
  v.episode_end = short_ends;
  EXPECT_THROW(other.add_batch(v), std::invalid_argument);
  EXPECT_EQ(other.size(), 0);
}

TEST(ReplayBuffer, GatherIntoColumnBlocksOfACriticInput) {
  const ReplayLayout l{2, 3, 2, 50};
  ReplayBuffer buf(l);
  buf.add_batch(EnvBatch(l, 0, 50).view());
  std::vector<std::int64_t> idx(40);
  buf.sample_indices(9, 1, idx);
  // Critic input [o_1 o_2 a_1 a_2] gathered in place, plus separate targets.
  Eigen::MatrixXf critic_in(40, 10), next_obs(40, 6), rew(40, 2), term(40, 1), discount(40, 1);
  par::Executor ex;
  buf.gather(idx, ex,
             {critic_in.leftCols(6), critic_in.rightCols(4), rew, next_obs, term, discount});
  Minibatch mb(l, 40);
  buf.gather(idx, ex, mb.view());
  EXPECT_EQ(critic_in.leftCols(6), mb.obs);
  EXPECT_EQ(critic_in.rightCols(4), mb.act);
}

TEST(ReplayBuffer, GatherIsIdenticalForAnyThreadCountAndBackend) {
  const ReplayLayout l{4, 12, 2, 5000};
  ReplayBuffer buf(l);
  for (std::int64_t t = 0; t < 7000; t += 700) buf.add_batch(EnvBatch(l, t, 700).view());
  std::vector<std::int64_t> idx(1000);  // not a multiple of the gather block
  buf.sample_indices(123, 77, idx);
  Minibatch reference(l, 1000);
  buf.gather(idx, par::Executor({1, par::Backend::openmp}), reference.view());
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    for (int threads : {1, 2, 3, 8}) {
      par::Executor ex({threads, backend});
      std::vector<std::int64_t> again(1000);
      buf.sample_indices(123, 77, again);
      ASSERT_EQ(again, idx);
      Minibatch mb(l, 1000);
      mb.obs.setConstant(-1.0F);
      buf.gather(again, ex, mb.view());
      EXPECT_EQ(mb.obs, reference.obs) << threads;
      EXPECT_EQ(mb.act, reference.act);
      EXPECT_EQ(mb.rew, reference.rew);
      EXPECT_EQ(mb.next_obs, reference.next_obs);
      EXPECT_EQ(mb.terminal, reference.terminal);
    }
  }
}

TEST(ReplayBuffer, AddSampleGatherDoNotAllocate) {
  const ReplayLayout l{4, 12, 2, 4096};
  for (par::Backend backend : {par::Backend::openmp, par::Backend::tbb}) {
    ReplayBuffer buf(l);
    const EnvBatch batch(l, 0, 1000);
    std::vector<std::int64_t> idx(1024);
    Minibatch mb(l, 1024);
    par::Executor ex({2, backend});
    buf.add_batch(batch.view());
    buf.sample_indices(1, 0, idx);
    buf.gather(idx, ex, mb.view());  // warm-up: the runtimes start their threads
    test::AllocStats stats;
    {
      test::AllocCounter counter;
      for (std::uint64_t u = 1; u <= 20; ++u) {
        buf.add_batch(batch.view());
        buf.sample_indices(1, u, idx);
        buf.gather(idx, ex, mb.view());
      }
      stats = counter.stats();
    }
    EXPECT_EQ(stats.calls, 0) << par::to_string(backend) << ": " << stats.bytes << " bytes";
  }
}

// ---- save and load -----------------------------------------------------------------------------

std::vector<std::byte> saved(const ReplayBuffer& buf) {
  CheckpointWriter w(CheckpointKind::learner_state);
  w.add_section("other", [](SectionWriter& s) { s.value(1); });
  buf.save(w);
  return w.bytes();
}

void expect_same(const ReplayBuffer& a, const ReplayBuffer& b) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.cursor(), b.cursor());
  ASSERT_EQ(a.total_added(), b.total_added());
  const ReplayLayout& l = a.layout();
  const auto n = static_cast<std::size_t>(a.size());
  for (int ag = 0; ag < l.num_agents; ++ag) {
    for (int f = 0; f < l.obs_dim; ++f) {
      ASSERT_EQ(std::memcmp(a.obs_column(ag, f), b.obs_column(ag, f), n * 4), 0);
      ASSERT_EQ(std::memcmp(a.next_obs_column(ag, f), b.next_obs_column(ag, f), n * 4), 0);
    }
    for (int c = 0; c < l.act_dim; ++c) {
      ASSERT_EQ(std::memcmp(a.act_column(ag, c), b.act_column(ag, c), n * 4), 0);
    }
    ASSERT_EQ(std::memcmp(a.rew_column(ag), b.rew_column(ag), n * 4), 0);
  }
  ASSERT_EQ(std::memcmp(a.flags_column(), b.flags_column(), n), 0);
}

TEST(ReplayCheckpoint, RoundTripContinuesIdentically) {
  // Large observations make chunks of a few slots, so the save spans several sections.
  const ReplayLayout l{1, 20000, 2, 120};
  for (const std::int64_t filled : {std::int64_t{0}, std::int64_t{37}, std::int64_t{150}}) {
    ReplayBuffer original(l);
    for (std::int64_t t = 0; t < filled;) {
      const std::int64_t b = std::min<std::int64_t>(25, filled - t);
      original.add_batch(EnvBatch(l, t, b).view());
      t += b;
    }
    const std::vector<std::byte> bytes = saved(original);
    const CheckpointReader reader(bytes, "state.ckpt", CheckpointKind::learner_state);
    const std::int64_t chunks = static_cast<std::int64_t>(reader.section_names().size()) - 2;
    EXPECT_EQ(chunks, (original.size() + 51) / 52) << "8 MiB chunks of 160013-byte slots";
    ReplayBuffer restored(l);
    restored.load(reader);
    expect_same(original, restored);

    // Both continue with the same additions and samples.
    original.add_batch(EnvBatch(l, 1000, 30).view());
    restored.add_batch(EnvBatch(l, 1000, 30).view());
    expect_same(original, restored);
    std::vector<std::int64_t> ia(64), ib(64);
    original.sample_indices(5, 9, ia);
    restored.sample_indices(5, 9, ib);
    EXPECT_EQ(ia, ib);
    // Saving the restored buffer gives the same bytes.
    EXPECT_EQ(saved(original), saved(restored));
  }
}

std::string load_error(const std::vector<std::byte>& bytes, const ReplayLayout& l) {
  try {
    const CheckpointReader reader(bytes, "state.ckpt", CheckpointKind::learner_state);
    ReplayBuffer buf(l);
    buf.load(reader);
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ReplayCheckpoint, RejectsAnotherLayout) {
  ReplayBuffer buf(small);
  buf.add_batch(EnvBatch(small, 0, 4).view());
  const std::vector<std::byte> bytes = saved(buf);
  EXPECT_EQ(load_error(bytes, {2, 3, 2, 11}),
            "state.ckpt: section 'replay.meta': stored layout is agents 2, obs_dim 3, act_dim 2, "
            "capacity 10 (expected agents 2, obs_dim 3, act_dim 2, capacity 11)");
  EXPECT_EQ(load_error(bytes, small), "no error");
}

TEST(ReplayCheckpoint, RejectsInconsistentCountersAndChunks) {
  ReplayBuffer buf(small);
  buf.add_batch(EnvBatch(small, 0, 4).view());
  const std::vector<std::byte> good = saved(buf);
  const std::size_t meta = test::section_index(good, "replay.meta");
  // meta: endianness(1) version(4) agents obs act (4 each) capacity(8) size(8) cursor(8) ...
  const std::uint64_t at = test::section_offset(good, meta);
  const std::size_t size_at = static_cast<std::size_t>(at) + 1 + 4 + 12 + 8;
  {
    std::vector<std::byte> b = good;
    test::put_u64(b, size_at, std::uint64_t{1} << 40U);
    test::rehash_section(b, meta);
    EXPECT_EQ(load_error(b, small),
              "state.ckpt: section 'replay.meta': size 1099511627776 (0..10)");
  }
  {
    std::vector<std::byte> b = good;
    test::put_u64(b, size_at + 8, 3);  // cursor 3 with size 4
    test::rehash_section(b, meta);
    EXPECT_NE(load_error(b, small).find("cursor 3 with size 4 (cursor == size while filling)"),
              std::string::npos);
  }
  {
    // The chunk claims other slots than the meta section implies.
    std::vector<std::byte> b = good;
    const std::size_t chunk = test::section_index(b, "replay.000000");
    test::put_u64(b, static_cast<std::size_t>(test::section_offset(b, chunk)) + 1 + 8, 5);
    test::rehash_section(b, chunk);
    EXPECT_EQ(load_error(b, small),
              "state.ckpt: section 'replay.000000': chunk holds slots 0 + 5 (expected 0 + 4)");
  }
  {
    std::vector<std::byte> b = good;
    const std::size_t chunk = test::section_index(b, "replay.000000");
    b[static_cast<std::size_t>(test::section_offset(b, chunk)) + 30] ^= std::byte{4};
    EXPECT_NE(load_error(b, small).find("section 'replay.000000' checksum mismatch"),
              std::string::npos);
  }
}

TEST(ReplayCheckpoint, RechecksummedRandomMutationsOnlyGiveCheckpointErrors) {
  ReplayBuffer buf(small);
  buf.add_batch(EnvBatch(small, 0, 7).view());
  const std::vector<std::byte> good = saved(buf);
  const std::size_t sections = test::get_u32(good, 16);
  rng::Lane lane(5, rng::Stream::test, 1);
  int rejected = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<std::byte> b = good;
    const std::size_t s = 1 + lane.next_below(static_cast<std::uint32_t>(sections - 1));
    const std::uint64_t size = test::section_size(b, s);
    const std::size_t at =
        static_cast<std::size_t>(test::section_offset(b, s)) +
        lane.next_below(static_cast<std::uint32_t>(std::min<std::uint64_t>(size, 80)));
    b[at] ^= static_cast<std::byte>(1 + lane.next_below(255));
    test::rehash_section(b, s);
    ReplayBuffer restored(small);
    test::AllocCounter counter;
    try {
      const CheckpointReader reader(std::move(b), "fuzz.ckpt", CheckpointKind::learner_state);
      restored.load(reader);
      EXPECT_LE(restored.size(), small.capacity);
      EXPECT_GE(restored.cursor(), 0);
      EXPECT_LT(restored.cursor(), small.capacity);
    } catch (const CheckpointError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("fuzz.ckpt: ", 0), 0U) << e.what();
      ++rejected;
    }
    EXPECT_LT(counter.stats().largest, 1 << 16);
  }
  EXPECT_GT(rejected, 500);
}

}  // namespace
}  // namespace formation::replay
