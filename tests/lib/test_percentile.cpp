// formation::percentile: linear interpolation between the closest ranks (numpy's default),
// checked against values worked out by hand.
#include "formation/core/percentile.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace formation {
namespace {

double at(const std::vector<double>& v, double q) { return percentile(v, q).value(); }

TEST(Percentile, EndsAndMedianAreOrderStatistics) {
  const std::vector<double> v = {4, 1, 3, 2};  // any order
  EXPECT_EQ(at(v, 0.0), 1.0);
  EXPECT_EQ(at(v, 1.0), 4.0);
  EXPECT_EQ(at(v, 0.5), 2.5);  // h = 3 * 0.5 = 1.5: halfway between 2 and 3
  EXPECT_EQ(at({3, 1, 2}, 0.5), 2.0);
  EXPECT_EQ(at({7}, 0.0), 7.0);
  EXPECT_EQ(at({7}, 0.95), 7.0);
  EXPECT_EQ(at({7}, 1.0), 7.0);
}

TEST(Percentile, InterpolatesBetweenTheClosestRanks) {
  // h = 3 * 0.25 = 0.75: 1 + 0.75 * (2 - 1)
  EXPECT_EQ(at({1, 2, 3, 4}, 0.25), 1.75);
  // h = 3 * 0.95 = 2.85: 3 + 0.85 * (4 - 3)
  EXPECT_DOUBLE_EQ(at({1, 2, 3, 4}, 0.95), 3.85);
  // numpy's documentation example: h = 4 * 0.4 = 1.6: 20 + 0.6 * (35 - 20)
  EXPECT_DOUBLE_EQ(at({15, 20, 35, 40, 50}, 0.4), 29.0);
  // h = 2 * 0.25 = 0.5: halfway between 1 and 2
  EXPECT_EQ(at({3, 1, 2}, 0.25), 1.5);
}

// The p95 of formation eval's 100 episodes: h = 99 * 0.95 = 94.05, 5% of the way from the 95th
// to the 96th smallest value. Nearest rank (eval's earlier definition) gave the 95th, 94 here.
TEST(Percentile, P95OfAHundredValues) {
  std::vector<double> v;
  for (int i = 99; i >= 0; --i) v.push_back(i);
  EXPECT_DOUBLE_EQ(at(v, 0.95), 94.05);
  EXPECT_EQ(at(v, 0.5), 49.5);
}

TEST(Percentile, TiesAndInfinitiesStayExact) {
  EXPECT_EQ(at({5, 5, 5}, 0.3), 5.0);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(at({1, inf, inf}, 0.9), inf);  // h = 1.8, between inf and inf
  EXPECT_EQ(at({-inf, 1, 2}, 0.0), -inf);
}

TEST(Percentile, MonotoneInQ) {
  const std::vector<double> v = {0.3, -2.5, 0.3, 9.0, 1e-9, 4.25, 4.25, 100.0};
  double last = -std::numeric_limits<double>::infinity();
  for (int i = 0; i <= 1000; ++i) {
    const double p = at(v, i / 1000.0);
    EXPECT_GE(p, last) << "q = " << i / 1000.0;
    last = p;
  }
  EXPECT_EQ(last, 100.0);
}

TEST(Percentile, EmptyNanAndBadQ) {
  EXPECT_FALSE(percentile({}, 0.5).has_value());
  EXPECT_TRUE(std::isnan(at({1, std::nan(""), 3}, 0.5)));
  EXPECT_THROW(percentile({1, 2}, -0.01), std::invalid_argument);
  EXPECT_THROW(percentile({1, 2}, 1.01), std::invalid_argument);
  EXPECT_THROW(percentile({1, 2}, std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace formation
