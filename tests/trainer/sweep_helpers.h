// A quick `formation sweep` command line: the tiny training run of process_helpers.h, with the
// seeds of the list and a short held-out evaluation.
#pragma once

#include <string>
#include <vector>

#include "process_helpers.h"

namespace formation::trainer::testing {

inline std::vector<std::string> tiny_sweep(const fs::path& out, const std::string& seeds,
                                           int iterations, int threads = 1) {
  const std::vector<std::string> train = tiny_run(out, iterations, threads);
  std::vector<std::string> args = {"sweep", "--seeds", seeds};
  for (std::size_t i = 1; i < train.size(); i += 2) {
    const std::string& key = train[i];
    if (key == "--seed") continue;  // the sweep's seeds come from --seeds
    args.push_back(key);
    args.push_back(key == "--eval-episodes" ? "20" : train[i + 1]);
  }
  return args;
}

}  // namespace formation::trainer::testing
