// maddpg::update spread over a group of ranks (par::RankGroup) gives the bits of one process.
// The ranks here are threads of this test, each with its own learner and executor (different
// thread counts and backends), exchanging through shared memory; the trainer's MPI group is
// tested with a real mpirun in tests/trainer.
#include <gtest/gtest.h>

#include <barrier>
#include <cstring>
#include <thread>
#include <vector>

#include "formation/lib/maddpg/maddpg.h"
#include "formation/par/rank_group.h"
#include "maddpg_test_util.h"

namespace formation::maddpg {
namespace {

MaddpgConfig small_config(Algo algo, PolicyKnowledge mode) {
  return testing::three_agent_config(algo, mode, 48);  // 48, 48, 48, 48, 8: five blocks
}

// What every thread-rank of one group shares.
struct SharedExchange {
  explicit SharedExchange(int ranks)
      : size(ranks), sync(ranks), flags(static_cast<std::size_t>(ranks)) {}
  int size;
  std::barrier<> sync;
  std::vector<std::byte> all;
  std::vector<char> flags;
};

class ThreadRank final : public par::RankGroup {
 public:
  ThreadRank(SharedExchange& shared, int rank, bool poison_others)
      : shared_(shared), rank_(rank), poison_others_(poison_others) {}
  int rank() const override { return rank_; }
  int size() const override { return shared_.size; }
  void allgather(std::span<const std::byte> mine, std::span<std::byte> all,
                 std::span<const std::int64_t> counts) const override {
    std::int64_t offset = 0;
    for (int r = 0; r < rank_; ++r) offset += counts[static_cast<std::size_t>(r)];
    EXPECT_EQ(static_cast<std::int64_t>(mine.size()), counts[static_cast<std::size_t>(rank_)]);
    if (rank_ == 0) shared_.all.assign(all.size(), std::byte{0});
    shared_.sync.arrive_and_wait();
    if (!mine.empty()) std::memcpy(shared_.all.data() + offset, mine.data(), mine.size());
    shared_.sync.arrive_and_wait();
    std::memcpy(all.data(), shared_.all.data(), all.size());
    if (poison_others_) {  // what another rank sent arrives as zeros: must change the result
      for (std::size_t k = 0; k < all.size(); ++k) {
        const auto at = static_cast<std::int64_t>(k);
        if (at < offset || at >= offset + static_cast<std::int64_t>(mine.size())) {
          all[k] = std::byte{0};
        }
      }
    }
    shared_.sync.arrive_and_wait();
  }
  bool any(bool mine) const override {
    shared_.flags[static_cast<std::size_t>(rank_)] = mine ? 1 : 0;
    shared_.sync.arrive_and_wait();
    bool result = false;
    for (char f : shared_.flags) result = result || f != 0;
    shared_.sync.arrive_and_wait();
    return result;
  }

 private:
  SharedExchange& shared_;
  int rank_;
  bool poison_others_;
};

struct RankResult {
  std::vector<float> weights;
  std::vector<double> critic_losses;
  std::vector<double> actor_losses;
  std::vector<double> grad_norms;  // critic, actor of every update
  std::vector<double> distances;
  std::vector<double> approx_losses;
};

RankResult run(const MaddpgConfig& c, const par::ExecutorConfig& ec, const par::RankGroup* ranks) {
  par::Executor ex(ec);
  MaddpgLearner learner = make_learner(c);
  std::vector<testing::OwnedMinibatch> batches;
  for (std::uint32_t k = 0; k < 4; ++k) batches.push_back(testing::random_minibatch(c, k));
  RankResult r;
  for (int u = 0; u < 30; ++u) {
    const UpdateMetrics m =
        update(learner, ex, batches[static_cast<std::size_t>(u % 4)].view(), ranks);
    r.critic_losses.push_back(m.critic_loss);
    r.actor_losses.push_back(m.actor_loss);
    r.grad_norms.push_back(m.critic_grad_norm);
    r.grad_norms.push_back(m.actor_grad_norm);
    r.distances.push_back(m.approx_distance);
    r.approx_losses.push_back(m.approx_loss);
  }
  r.weights = testing::all_weights(learner);
  return r;
}

// How the ranks of a group run their own updates: mixed = rank r runs r % 2 + 1 threads on
// OpenMP for even r, TBB for odd r; serial = 1 thread each, so every thread of the test is a
// std::thread that ThreadSanitizer sees (it does not see libgomp's or libtbb's hand-offs).
enum class RankExecutors { mixed, serial };

// Every rank of a group of `size` thread-ranks.
std::vector<RankResult> run_group(const MaddpgConfig& c, int size, bool poison = false,
                                  RankExecutors executors = RankExecutors::mixed) {
  SharedExchange shared(size);
  std::vector<RankResult> results(static_cast<std::size_t>(size));
  std::vector<std::thread> threads;
  for (int r = 0; r < size; ++r) {
    threads.emplace_back([&, r] {
      const ThreadRank rank(shared, r, poison);
      const int threads_of_rank = executors == RankExecutors::serial ? 1 : r % 2 + 1;
      const par::ExecutorConfig ec{threads_of_rank,
                                   r % 2 == 0 ? par::Backend::openmp : par::Backend::tbb};
      results[static_cast<std::size_t>(r)] = run(c, ec, &rank);
    });
  }
  for (std::thread& t : threads) t.join();
  return results;
}

class Ranks : public ::testing::TestWithParam<testing::Mode> {};

void expect_every_rank_has_the_bits_of_one_process(testing::Mode mode, RankExecutors executors) {
  const MaddpgConfig c = small_config(mode.first, mode.second);
  const RankResult want = run(c, {1, par::Backend::openmp}, nullptr);
  // 2 and 3 split the five blocks unevenly (3+2, 2+2+1); 7 leaves two ranks without a block.
  for (int size : {1, 2, 3, 7}) {
    const std::vector<RankResult> got = run_group(c, size, /*poison=*/false, executors);
    for (int r = 0; r < size; ++r) {
      const RankResult& g = got[static_cast<std::size_t>(r)];
      EXPECT_TRUE(testing::same_bits(want.weights, g.weights)) << size << " ranks, rank " << r;
      EXPECT_EQ(want.critic_losses, g.critic_losses) << size << " ranks, rank " << r;
      EXPECT_EQ(want.actor_losses, g.actor_losses) << size << " ranks, rank " << r;
      EXPECT_EQ(want.grad_norms, g.grad_norms) << size << " ranks, rank " << r;
      EXPECT_EQ(want.distances, g.distances) << size << " ranks, rank " << r;
      EXPECT_EQ(want.approx_losses, g.approx_losses) << size << " ranks, rank " << r;
    }
  }
}

TEST_P(Ranks, EveryRankHasTheBitsOfOneProcessForEveryGroupSize) {
  expect_every_rank_has_the_bits_of_one_process(GetParam(), RankExecutors::mixed);
}

// The same with single-threaded ranks: the run to give ThreadSanitizer (tsan preset,
// --gtest_filter='*SerialRanks*'), which checks the exchange between ranks for races.
TEST_P(Ranks, SerialRanksHaveTheBitsOfOneProcessForEveryGroupSize) {
  expect_every_rank_has_the_bits_of_one_process(GetParam(), RankExecutors::serial);
}

TEST_P(Ranks, EachRankComputesOnlyItsOwnBlocks) {
  // If a rank computed every block itself, losing the other ranks' bytes would not matter.
  const MaddpgConfig c = small_config(GetParam().first, GetParam().second);
  const RankResult want = run(c, {1, par::Backend::openmp}, nullptr);
  const std::vector<RankResult> got = run_group(c, 2, /*poison=*/true);
  for (const RankResult& g : got) EXPECT_FALSE(testing::same_bits(want.weights, g.weights));
}

INSTANTIATE_TEST_SUITE_P(Modes, Ranks, testing::all_modes(), testing::mode_name);

TEST(BlockRangeOfRank, CoversEveryBlockOnceInRankOrder) {
  for (std::int64_t blocks : {1, 2, 5, 16, 17}) {
    for (int size = 1; size <= 20; ++size) {
      std::int64_t next = 0;
      for (int r = 0; r < size; ++r) {
        const par::BlockRange range = par::block_range_of_rank(blocks, r, size);
        EXPECT_EQ(range.begin, next) << blocks << " blocks, " << size << " ranks, rank " << r;
        EXPECT_GE(range.size(), blocks / size);
        EXPECT_LE(range.size(), blocks / size + 1);
        next = range.end;
      }
      EXPECT_EQ(next, blocks) << blocks << " blocks, " << size << " ranks";
    }
  }
}

}  // namespace
}  // namespace formation::maddpg
