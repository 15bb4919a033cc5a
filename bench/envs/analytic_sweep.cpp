// Prints the analytic controller's report (docs/envs.md): the plain controller and a sweep of
// the artificial-potential avoidance term over gain x radius, 1000 seeded formations each.
//
//   build/release/bench/envs/envs_analytic_sweep [seed]
#include <cstdio>
#include <cstdlib>

#include "formation/envs/analytic_controller.h"

int main(int argc, char** argv) {
  using namespace formation;
  const std::uint64_t seed = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 2026;
  const par::Executor executor({1, par::Backend::openmp});
  const envs::FormationParams params;
  std::printf(
      "| avoidance | gain | radius | reached <= 0.05 m | collided | deadlocked | ttf median | ttf "
      "p95 | min distance |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  const auto row = [&](const envs::AnalyticControllerParams& c) {
    const envs::AnalyticReport r = envs::evaluate_analytic(executor, params, c, 1000, seed);
    std::printf("| %s | %.2f | %.2f | %.1f%% | %.1f%% | %.1f%% | %.2f s | %.2f s | %.3f m |\n",
                c.avoidance ? "yes" : "no",
                static_cast<double>(c.avoidance ? c.avoidance_gain : 0.0F),
                static_cast<double>(c.avoidance ? c.avoidance_radius : 0.0F),
                100 * r.fraction_reached, 100 * r.fraction_collided, 100 * r.fraction_deadlocked,
                r.median_time_to_formation, r.p95_time_to_formation, r.min_distance);
  };
  row(envs::AnalyticControllerParams{});
  for (float radius : {1.0F, 1.5F}) {
    for (float gain : {0.3F, 1.0F, 3.0F}) {
      envs::AnalyticControllerParams c;
      c.avoidance = true;
      c.avoidance_gain = gain;
      c.avoidance_radius = radius;
      row(c);
    }
  }
  return 0;
}
