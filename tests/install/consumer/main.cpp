// An outside project: find_package(formation), step the default formation with the analytic
// controller's zero-action stand-in, and check that the installed library works end to end.
#include <cmath>
#include <cstdio>
#include <vector>

#include "formation/envs/formation_batch.h"
#include "formation/envs/formation_params.h"
#include "formation/par/parallel.h"

int main() {
  const formation::envs::FormationParams params;  // the paper's formation
  formation::envs::FormationBatch batch(params, 64, 1);
  const formation::par::Executor executor({2, formation::par::Backend::tbb});
  std::vector<float> actions(static_cast<std::size_t>(batch.action_size()), 0.1F);
  for (int t = 0; t < 150; ++t) batch.step(executor, actions);
  for (float x : batch.observations()) {
    if (!std::isfinite(x)) {
      std::fprintf(stderr, "consumer: non-finite observation\n");
      return 1;
    }
  }
  if (batch.state().episode_index[0] != 1) {
    std::fprintf(stderr, "consumer: expected one completed episode after 150 steps\n");
    return 1;
  }
  std::printf("consumer: stepped %d formations of %d robots through find_package(formation)\n",
              batch.num_formations(), batch.num_robots());
  return 0;
}
