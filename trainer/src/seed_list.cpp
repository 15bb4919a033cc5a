#include "formation/trainer/seed_list.h"

#include <charconv>
#include <set>
#include <string_view>

#include "formation/trainer/errors.h"

namespace formation::trainer {
namespace {

std::string valid_form() {
  return "valid: seeds and ranges A-B separated by commas, e.g. 1-8 or 1,4,9, at most " +
         std::to_string(kMaxSweepSeeds) + " seeds";
}

bool parse_digits(std::string_view digits, std::uint64_t& value);

[[noreturn]] void fail(const std::string& what) {
  throw UsageError("--seeds: " + what + " (" + valid_form() + ")");
}

std::uint64_t parse_seed(std::string_view digits, std::string_view part) {
  std::uint64_t value = 0;
  if (!parse_digits(digits, value)) {
    fail("'" + std::string(part) + "' is not a seed or range in [0, " + std::to_string(kMaxSeed) +
         "]");
  }
  return value;
}

bool parse_digits(std::string_view digits, std::uint64_t& value) {
  const char* end = digits.data() + digits.size();
  const auto [ptr, ec] = std::from_chars(digits.data(), end, value);
  // from_chars accepts no sign and no space, so "-3", "+3" and " 3" are errors here.
  return !digits.empty() && ec == std::errc{} && ptr == end && value <= kMaxSeed;
}

}  // namespace

std::uint64_t parse_seed_flag(const std::string& flag, const std::string& text) {
  std::uint64_t value = 0;
  if (!parse_digits(text, value)) {
    throw UsageError(flag + " = '" + text + "' is invalid; valid: [0, " + std::to_string(kMaxSeed) +
                     "]");
  }
  return value;
}

std::vector<std::uint64_t> parse_seed_list(const std::string& text) {
  if (text.empty()) fail("empty");
  std::vector<std::uint64_t> seeds;
  std::set<std::uint64_t> seen;
  const auto add = [&](std::uint64_t seed) {
    if (!seen.insert(seed).second) fail("seed " + std::to_string(seed) + " is given twice");
    if (seeds.size() == static_cast<std::size_t>(kMaxSweepSeeds)) {
      fail("more than " + std::to_string(kMaxSweepSeeds) + " seeds");
    }
    seeds.push_back(seed);
  };
  std::string_view rest(text);
  while (true) {
    const std::size_t comma = rest.find(',');
    const std::string_view part = rest.substr(0, comma);
    if (part.empty()) fail("an empty entry in '" + text + "'");
    const std::size_t dash = part.find('-');
    if (dash == std::string_view::npos) {
      add(parse_seed(part, part));
    } else {
      const std::uint64_t first = parse_seed(part.substr(0, dash), part);
      const std::uint64_t last = parse_seed(part.substr(dash + 1), part);
      if (last < first) fail("range '" + std::string(part) + "' ends below its start");
      if (last - first >= static_cast<std::uint64_t>(kMaxSweepSeeds)) {
        fail("range '" + std::string(part) + "' has more than " + std::to_string(kMaxSweepSeeds) +
             " seeds");
      }
      for (std::uint64_t s = first;; ++s) {
        add(s);
        if (s == last) break;
      }
    }
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return seeds;
}

}  // namespace formation::trainer
