#include "formation/core/rng.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace formation::rng {
namespace {

// Random123's known-answer vectors for philox4x32_10 (kat_vectors).
TEST(Philox, KnownAnswerZero) {
  using Philox = r123::Philox4x32_R<10>;
  const Philox::ctr_type ctr = {{0, 0, 0, 0}};
  const Philox::key_type key = {{0, 0}};
  const Philox::ctr_type out = Philox()(ctr, key);
  EXPECT_EQ(out[0], 0x6627e8d5U);
  EXPECT_EQ(out[1], 0xe169c58dU);
  EXPECT_EQ(out[2], 0xbc57ac4cU);
  EXPECT_EQ(out[3], 0x9b00dbd8U);
}

TEST(Philox, KnownAnswerOnes) {
  using Philox = r123::Philox4x32_R<10>;
  const Philox::ctr_type ctr = {{0xffffffffU, 0xffffffffU, 0xffffffffU, 0xffffffffU}};
  const Philox::key_type key = {{0xffffffffU, 0xffffffffU}};
  const Philox::ctr_type out = Philox()(ctr, key);
  EXPECT_EQ(out[0], 0x408f276dU);
  EXPECT_EQ(out[1], 0x41c83b0eU);
  EXPECT_EQ(out[2], 0xa20bc7c6U);
  EXPECT_EQ(out[3], 0x6d5451fdU);
}

TEST(Philox, KeyLayoutIsSeedStreamIndexCounter) {
  // Our packing: counter words {counter_lo, counter_hi, index, stream}, key {seed_lo, seed_hi}.
  using Philox = r123::Philox4x32_R<10>;
  const Philox::ctr_type ctr = {{7, 0, 3, static_cast<std::uint32_t>(Stream::exploration)}};
  const Philox::key_type key = {{42, 1}};
  const Philox::ctr_type want = Philox()(ctr, key);
  const auto got = philox_words((1ULL << 32U) | 42U, Stream::exploration, 3, 7);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)], want[i]);
}

TEST(Uniform, RangeAndEndpoints) {
  EXPECT_EQ(uniform01(0), 0.0F);
  EXPECT_LT(uniform01(0xffffffffU), 1.0F);
  EXPECT_GT(uniform_open01(0), 0.0F);
  EXPECT_LT(uniform_open01(0xffffffffU), 1.0F);
  EXPECT_EQ(uniform(0, -3.0F, 3.0F), -3.0F);
}

TEST(Uniform, MomentsOverManyDraws) {
  Lane lane(123, Stream::test, 0);
  double sum = 0.0;
  double sum_sq = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = lane.next_uniform01();
    sum += u;
    sum_sq += u * u;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 0.5, 0.005);
  EXPECT_NEAR(sum_sq / n - mean * mean, 1.0 / 12.0, 0.002);
}

TEST(Normal, MomentsOverManyDraws) {
  Lane lane(99, Stream::test, 5);
  double sum = 0.0;
  double sum_sq = 0.0;
  double sum_4 = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double z = lane.next_normal();
    ASSERT_TRUE(std::isfinite(z));
    sum += z;
    sum_sq += z * z;
    sum_4 += z * z * z * z;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum_sq / n, 1.0, 0.02);
  EXPECT_NEAR(sum_4 / n, 3.0, 0.1);  // kurtosis of a normal
}

TEST(Lane, IsAPureFunctionOfItsKey) {
  Lane a(5, Stream::minibatch, 17);
  std::vector<std::uint32_t> first;
  for (int i = 0; i < 10; ++i) first.push_back(a.next_word());
  Lane b(5, Stream::minibatch, 17);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(b.next_word(), first[static_cast<std::size_t>(i)]);
  // Resuming from a saved counter reproduces the continuation.
  Lane c(5, Stream::minibatch, 17, 1);
  for (int i = 4; i < 10; ++i) EXPECT_EQ(c.next_word(), first[static_cast<std::size_t>(i)]);
  Lane other_index(5, Stream::minibatch, 18);
  Lane other_stream(5, Stream::exploration, 17);
  Lane other_seed(6, Stream::minibatch, 17);
  EXPECT_NE(other_index.next_word(), first[0]);
  EXPECT_NE(other_stream.next_word(), first[0]);
  EXPECT_NE(other_seed.next_word(), first[0]);
}

TEST(Lane, BelowStaysInRangeAndCoversIt) {
  Lane lane(1, Stream::test, 0);
  std::vector<int> hits(7, 0);
  for (int i = 0; i < 7000; ++i) {
    const std::uint32_t k = lane.next_below(7);
    ASSERT_LT(k, 7U);
    ++hits[k];
  }
  for (int h : hits) EXPECT_GT(h, 800);
}

}  // namespace
}  // namespace formation::rng
