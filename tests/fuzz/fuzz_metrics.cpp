// Fuzz target: metrics.jsonl as formation train --resume reads it (metrics_lines_through: the
// lines up to the checkpoint's iteration kept, a torn last line dropped). Expected for bad
// input: UsageError. Anything else is a finding, and so is a result that is not made of the
// input's own lines.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "formation/trainer/errors.h"
#include "formation/trainer/metrics.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace formation::trainer;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // The seeds' lines are at iterations 2, 4, 6: the resume of the middle checkpoint.
  constexpr std::int64_t checkpoint_iteration = 4;
  std::string kept;
  try {
    kept = metrics_lines_through(text, "metrics.jsonl", checkpoint_iteration);
  } catch (const UsageError&) {
    return 0;
  }
  // The kept lines are some of the input's complete lines, in the input's order.
  std::size_t in = 0;
  for (std::size_t pos = 0; pos < kept.size();) {
    const std::size_t end = kept.find('\n', pos);
    if (end == std::string::npos) std::abort();
    const std::string_view line(kept.data() + pos, end - pos + 1);
    while (true) {
      const std::size_t in_end = text.find('\n', in);
      if (in_end == std::string_view::npos) std::abort();  // not among the input's lines
      const std::string_view input_line = text.substr(in, in_end - in + 1);
      in = in_end + 1;
      if (input_line == line) break;
    }
    pos = end + 1;
  }
  return 0;
}
