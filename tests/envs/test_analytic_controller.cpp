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
  const par::Executor executor;
  const AnalyticReport r = evaluate_analytic(executor, FormationParams{}, {}, 1000, 2026);
  print("plain", r);
  EXPECT_EQ(r.episodes, 1000);
  EXPECT_GE(r.fraction_reached, 0.99);
  EXPECT_GT(r.median_time_to_formation, 0.0);
}

TEST(AnalyticController, AvoidanceCutsCollisions) {
  const par::Executor executor;
  const AnalyticReport plain = evaluate_analytic(executor, FormationParams{}, {}, 1000, 2026);
  AnalyticControllerParams with_avoidance;
  with_avoidance.avoidance = true;
  const AnalyticReport avoid =
      evaluate_analytic(executor, FormationParams{}, with_avoidance, 1000, 2026);
  print("plain", plain);
  print("avoidance", avoid);
  EXPECT_LT(avoid.fraction_collided, plain.fraction_collided);
}

// Feed-forward of the reference motion: with it the controller tracks a moving line and a
// circle; without it a proportional controller lags by about |v_ref| / k.
TEST(AnalyticController, FeedForwardTracksMovingReferences) {
  const par::Executor executor;
  for (ReferenceKind kind : {ReferenceKind::line, ReferenceKind::circle}) {
    FormationParams p;
    p.horizon = 200;
    p.reference.kind = kind;
    p.reference.vx = 0.2F;
    p.reference.vy = 0.1F;
    p.reference.radius = 2.0F;
    p.reference.angular_speed = 0.15F;
    AnalyticControllerParams with_ff;
    AnalyticControllerParams without_ff;
    without_ff.feed_forward = false;
    const AnalyticReport tracked = evaluate_analytic(executor, p, with_ff, 300, 3);
    const AnalyticReport lagging = evaluate_analytic(executor, p, without_ff, 300, 3);
    EXPECT_GE(tracked.fraction_reached, 0.99) << to_string(kind);
    EXPECT_LT(tracked.mean_final_error, 0.01) << to_string(kind);
    EXPECT_GT(lagging.mean_final_error, 0.05) << to_string(kind);
  }
}

}  // namespace
}  // namespace formation::envs
