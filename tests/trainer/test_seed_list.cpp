// formation sweep --seeds: ranges and lists in the order given, and every malformed form refused
// with a message that names the bad part.
#include <gtest/gtest.h>

#include "formation/trainer/errors.h"
#include "formation/trainer/seed_list.h"

namespace formation::trainer {
namespace {

using Seeds = std::vector<std::uint64_t>;

TEST(SeedList, RangesAndListsKeepTheirOrder) {
  EXPECT_EQ(parse_seed_list("1-4"), (Seeds{1, 2, 3, 4}));
  EXPECT_EQ(parse_seed_list("7"), (Seeds{7}));
  EXPECT_EQ(parse_seed_list("9,3,5-6,0"), (Seeds{9, 3, 5, 6, 0}));
  EXPECT_EQ(parse_seed_list("9223372036854775806-9223372036854775807"),
            (Seeds{9223372036854775806ULL, 9223372036854775807ULL}));
  EXPECT_EQ(parse_seed_list("1-4096").size(), 4096U);
}

void expect_refused(const std::string& text, const std::string& names) {
  try {
    (void)parse_seed_list(text);
    ADD_FAILURE() << "'" << text << "' was accepted";
  } catch (const UsageError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("--seeds"), std::string::npos) << message;
    EXPECT_NE(message.find(names), std::string::npos) << message;
    EXPECT_NE(message.find("valid:"), std::string::npos) << message;
  }
}

TEST(SeedList, MalformedListsAreRefusedByName) {
  expect_refused("", "empty");
  expect_refused("1,,2", "empty entry");
  expect_refused("1,", "empty entry");
  expect_refused("3-1", "'3-1' ends below its start");
  expect_refused("1,2,1", "seed 1 is given twice");
  expect_refused("1-3,2", "seed 2 is given twice");
  expect_refused("x", "'x'");
  expect_refused("-3", "'-3'");
  expect_refused("+3", "'+3'");
  expect_refused(" 3", "' 3'");
  expect_refused("1-", "'1-'");
  expect_refused("1-2-3", "'1-2-3'");
  expect_refused("18446744073709551616", "'18446744073709551616'");
  expect_refused("1-4097", "more than 4096");
  expect_refused("0-9223372036854775807", "more than 4096");
  expect_refused("9223372036854775808", "[0, 9223372036854775807]");
  expect_refused("1-4000,5000-5100", "more than 4096");
}

TEST(SeedFlag, DigitsOnlyInRange) {
  EXPECT_EQ(parse_seed_flag("--eval-seed", "0"), 0U);
  EXPECT_EQ(parse_seed_flag("--eval-seed", "9223372036854775807"), 9223372036854775807ULL);
  for (const char* bad : {"-1", "", "1e3", "9223372036854775808", "18446744073709551616", " 7", "7 "}) {
    try {
      (void)parse_seed_flag("--eval-seed", bad);
      ADD_FAILURE() << "'" << bad << "' was accepted";
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find("--eval-seed = '" + std::string(bad) + "'"),
                std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace formation::trainer
