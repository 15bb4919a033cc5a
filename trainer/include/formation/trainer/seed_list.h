// The seeds of a sweep, as given to `formation sweep --seeds`: ranges and single seeds separated
// by commas ("1-8", "3,5,9", "1-4,10"), kept in the order given.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace formation::trainer {

// The largest seed: config.toml stores the seed as a TOML integer, which is 64-bit signed.
inline constexpr std::uint64_t kMaxSeed = 9223372036854775807ULL;
inline constexpr int kMaxSweepSeeds = 4096;

// Throws UsageError naming --seeds, the bad part and the valid form: empty parts, a range whose
// end is below its start, a seed given twice, more than kMaxSweepSeeds seeds, or a number
// outside [0, 2^64).
std::vector<std::uint64_t> parse_seed_list(const std::string& text);

// One seed given to `flag` (e.g. --eval-seed): decimal digits only, in [0, 2^64). Throws
// UsageError naming the flag, the text and the range (CLI11 itself would wrap "-1" to 2^64 - 1).
std::uint64_t parse_seed_flag(const std::string& flag, const std::string& text);

}  // namespace formation::trainer
