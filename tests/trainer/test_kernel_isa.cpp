// `formation train --kernel-isa P` (the env step and the network kernels on path P) writes the
// actor.bin and metrics.jsonl (but the wall-clock steps_per_second) of the baseline path, for
// every path this CPU runs; a path it lacks is skipped with the reason printed. A bad or missing
// path is a one-line usage error that writes nothing.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "formation/core/kernel_isa.h"
#include "process_helpers.h"

namespace formation::trainer::testing {
namespace {

// A short inferred-mode run with 64-wide layers (whole vectors and tiles) and 19-wide ones
// (tails on every vector width), on kernel path `isa`.
std::vector<std::string> isa_run(const fs::path& out, const std::string& isa) {
  std::vector<std::string> args = tiny_run(out, 30, 2, "tbb");
  for (std::size_t k = 0; k + 1 < args.size(); ++k) {
    if (args[k] == "--actor-hidden" || args[k] == "--critic-hidden") args[k + 1] = "64,19";
  }
  args.insert(args.end(), {"--policy-knowledge", "inferred", "--kernel-isa", isa});
  return args;
}

// metrics.jsonl's lines without their wall-clock field.
std::vector<nlohmann::json> metrics_without_speed(const fs::path& dir) {
  std::vector<nlohmann::json> lines;
  std::istringstream in(read_text(dir / "metrics.jsonl"));
  for (std::string line; std::getline(in, line);) {
    nlohmann::json j = nlohmann::json::parse(line);
    j.erase("steps_per_second");
    lines.push_back(std::move(j));
  }
  return lines;
}

TEST(TrainerKernelIsa, EveryPathTrainsTheBaselineActor) {
  const fs::path base = fresh_dir("isa_baseline");
  const RunResult b = run(isa_run(base, "baseline"));
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_NE((b.out + b.err).find("baseline kernels"), std::string::npos) << b.out << b.err;
  const std::string want = sha(base / "actor.bin");
  const std::vector<nlohmann::json> want_metrics = metrics_without_speed(base);
  ASSERT_GT(want_metrics.size(), 2U);
  int compared = 0;
  for (KernelIsa isa : {KernelIsa::avx2, KernelIsa::avx512}) {
    if (!kernel_isa_available(isa)) {
      std::printf("skipped %s: not available on this CPU or build\n", to_string(isa));
      continue;
    }
    const fs::path out = fresh_dir(std::string("isa_") + to_string(isa));
    const RunResult r = run(isa_run(out, to_string(isa)));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE((r.out + r.err).find(std::string(to_string(isa)) + " kernels"), std::string::npos)
        << r.out << r.err;
    EXPECT_EQ(sha(out / "actor.bin"), want) << to_string(isa);
    EXPECT_EQ(metrics_without_speed(out), want_metrics) << to_string(isa);
    ++compared;
  }
  if (compared == 0) GTEST_SKIP() << "no AVX2 or AVX-512 path on this CPU: nothing to compare";
}

TEST(TrainerKernelIsa, ABadOrMissingPathIsAUsageError) {
  const fs::path out = fresh_dir("isa_bad");
  const RunResult r = run(isa_run(out, "avx1024"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("kernel-isa"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("automatic"), std::string::npos) << r.err;  // the valid values
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(out));
  for (KernelIsa isa : {KernelIsa::avx2, KernelIsa::avx512}) {
    if (kernel_isa_available(isa)) continue;
    const RunResult m = run(isa_run(out, to_string(isa)));
    EXPECT_EQ(m.exit_code, 2);
    EXPECT_NE(m.err.find(std::string("kernel-isa: ") + to_string(isa) + " is not available"),
              std::string::npos)
        << m.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

}  // namespace
}  // namespace formation::trainer::testing
