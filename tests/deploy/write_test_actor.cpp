// deploy_write_test_actor OUT.bin ROBOTS SEED: an actor export with seeded random weights for
// the ROS tests that need any well-formed actor (watchdog, shutdown, wrong robot count). The
// end-to-end test uses a trained actor instead (tests/data/actor.bin).
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "test_actor.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s OUT.bin ROBOTS SEED\n", argv[0]);
    return 2;
  }
  try {
    formation::envs::FormationParams p;
    p.num_robots = std::atoi(argv[2]);
    if (p.num_robots != 4) p.offsets = formation::envs::circle_offsets(p.num_robots, 1.5F);
    const auto seed = static_cast<std::uint64_t>(std::strtoull(argv[3], nullptr, 10));
    formation::save_actor_export(argv[1], formation::deploy::testing::random_actor_export(p, seed));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "deploy_write_test_actor: %s\n", e.what());
    return 1;
  }
  return 0;
}
