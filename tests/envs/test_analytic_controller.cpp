#include "formation/envs/analytic_controller.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace formation::envs {
namespace {

void print(const char* name, const AnalyticReport& r) {
  std::printf(
      "%s: episodes %d reached(<=0.05) %.4f collided %.4f deadlocked(>0.1) %.4f "
      "ttf median %.2f s p95 %.2f s mean final error %.4f m min distance %.3f m return %.2f\n",
      name, r.episodes, r.fraction_reached, r.fraction_collided, r.fraction_deadlocked,
      r.median_time_to_formation, r.p95_time_to_formation, r.mean_final_error, r.min_distance,
      r.mean_return);
}

// The design card's yardstick: from 1000 seeded random starts the plain controller reaches a
// mean formation error <= 0.05 m within the horizon on at least 99% of the formations.
TEST(AnalyticController, PlainControllerReachesTheFormation) {
  const par::Executor executor({2, par::Backend::openmp});
  const AnalyticReport r = evaluate_analytic(executor, FormationParams{}, {}, 1000, 2026);
  print("plain", r);
  EXPECT_EQ(r.episodes, 1000);
  EXPECT_GE(r.fraction_reached, 0.99);
  EXPECT_GT(r.median_time_to_formation, 0.0);
}

TEST(AnalyticController, AvoidanceCutsCollisions) {
  const par::Executor executor({2, par::Backend::openmp});
  const AnalyticReport plain = evaluate_analytic(executor, FormationParams{}, {}, 1000, 2026);
  AnalyticControllerParams with_avoidance;
  with_avoidance.avoidance = true;
  const AnalyticReport avoid =
      evaluate_analytic(executor, FormationParams{}, with_avoidance, 1000, 2026);
  print("plain", plain);
  print("avoidance", avoid);
  EXPECT_LT(avoid.fraction_collided, plain.fraction_collided);
}

}  // namespace
}  // namespace formation::envs
