// A full checkpoint written by an earlier build (tests/data/README.md) loads and re-saves to the
// same bytes: the encoding is the file format, whatever code writes it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "../io/checkpoint_bytes.h"
#include "formation/core/build_info.h"
#include "formation/trainer/config.h"
#include "formation/trainer/full_checkpoint.h"
#include "formation/trainer/trainer_state.h"

namespace formation::trainer {
namespace {

namespace fs = std::filesystem;

std::vector<std::byte> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  const std::vector<char> c((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::byte> b(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) b[i] = static_cast<std::byte>(c[i]);
  return b;
}

// Every section but "trainer.meta" re-saves byte for byte. "trainer.meta" holds the config as
// TOML, which gains a line whenever the trainer's schema gains a key; so its config text is
// compared by value and everything around it (version, counters, fingerprint) byte for byte,
// at the offsets full_checkpoint.h documents.
TEST(CheckpointCompat, AnEarlierBuildsCheckpointResavesToTheSameBytes) {
  const fs::path old_path = fs::path(FORMATION_TEST_DATA) / "full_checkpoint.bin";
  const fs::path new_path =
      fs::temp_directory_path() / ("formation_checkpoint_compat_" + std::to_string(::getpid()));
  const CheckpointMeta old_meta = read_checkpoint_meta(old_path);
  const TrainConfig config = config_from_toml_text(old_meta.config_toml, old_path.string());
  {
    TrainerState state(config);
    load_full_checkpoint(old_path, state);
    // Values known from the run (tests/data/README.md: 12 iterations of 2 formations, 2 warm-up
    // iterations, a 16-slot replay buffer), so that two fields of one type read into each
    // other's places cannot pass as a byte-identical re-save.
    EXPECT_EQ(state.counters.iteration, 12);
    EXPECT_EQ(state.counters.env_steps, 24);
    EXPECT_EQ(state.counters.episodes, 0);
    EXPECT_EQ(state.counters.updates, 20);
    EXPECT_EQ(state.window.episodes, 0);
    EXPECT_EQ(state.window.updates, 4);  // iterations 11 and 12, after the line at 10
    EXPECT_EQ(state.replay.size(), 16);
    EXPECT_EQ(state.replay.cursor(), 8);
    EXPECT_EQ(state.replay.total_added(), 24U);
    save_full_checkpoint(new_path, state);
  }
  const std::vector<std::byte> old = read_bytes(old_path);
  const std::vector<std::byte> fresh = read_bytes(new_path);
  const CheckpointMeta new_meta = read_checkpoint_meta(new_path);
  fs::remove(new_path);

  ASSERT_EQ(test::section_count(fresh), test::section_count(old));
  for (std::size_t i = 0; i < test::section_count(old); ++i) {
    const std::string name = test::section_name(old, i);
    ASSERT_EQ(test::section_name(fresh, i), name);
    if (name != "trainer.meta") {
      EXPECT_EQ(test::section_bytes(fresh, i), test::section_bytes(old, i)) << name;
      continue;
    }
    // Endianness flag (1), version (4), four counters (32), then the config's u64 length and
    // text, then the fingerprint's length and text, last. The fingerprint names the build that
    // wrote the file (compiler, flags, build type): a re-save by an asan or debug build records
    // that build's.
    const std::vector<std::byte> old_section = test::section_bytes(old, i);
    constexpr std::size_t config_at = 1 + 4 + 32;
    const std::uint64_t old_length = test::get_u64(old_section, config_at);
    const std::size_t fingerprint_at = config_at + 8 + old_length;
    ASSERT_EQ(old_section.size(), fingerprint_at + 8 + old_meta.build_fingerprint.size());
    std::vector<std::byte> expected(old_section.begin(), old_section.begin() + config_at);
    const auto append_text = [&](const std::string& text) {
      for (int k = 0; k < 8; ++k) {
        expected.push_back(static_cast<std::byte>((text.size() >> (8 * k)) & 0xFF));
      }
      for (char c : text) expected.push_back(static_cast<std::byte>(c));
    };
    append_text(new_meta.config_toml);
    append_text(build_info::fingerprint);
    EXPECT_EQ(test::section_bytes(fresh, i), expected);
    EXPECT_EQ(value_texts(config_from_toml_text(new_meta.config_toml, new_path.string())),
              value_texts(config));
  }
  EXPECT_EQ(new_meta.counters.iteration, 12);
  EXPECT_EQ(new_meta.build_fingerprint, build_info::fingerprint);
}

}  // namespace
}  // namespace formation::trainer
