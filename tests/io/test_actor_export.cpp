#include "formation/core/actor_export.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "checkpoint_bytes.h"
#include "formation/core/build_info.h"
#include "formation/core/checkpoint_file.h"
#include "formation/core/mlp_shape_io.h"
#include "formation/core/rng.h"
#include "formation/core/sha256.h"
#include "io_test_files.h"
#include "support/alloc_counter.h"

namespace formation {
namespace {

namespace fs = std::filesystem;
using test::count_failed_load;
using test::read_file;
using test::TempDir;
using test::write_raw;

ActorExport sample_export() {
  ActorExport a;
  a.num_robots = 4;
  a.observation_dim = 12;
  a.observation_layout = "formation-obs-v1: dp(2) cos sin(2) last_action(2) rel_pos(2x3)";
  const MlpShape shape{{12, 64, 64, 2}, {Activation::relu, Activation::relu, Activation::tanh}};
  for (int i = 0; i < 4; ++i) {
    a.shapes.push_back(shape);
    rng::Lane lane(21, rng::Stream::test, static_cast<std::uint32_t>(i));
    std::vector<float> p(static_cast<std::size_t>(param_count(shape)));
    for (float& x : p) x = 0.3F * lane.next_normal();
    a.params.push_back(std::move(p));
    a.action_scale.push_back(1.0F);
  }
  a.action_scale[2] = 0.5F;
  a.env_params = {{"dt", "0.1"},
                  {"d", "0.6"},
                  {"v_max", "1"},
                  {"omega_max", "1"},
                  {"offsets", "1.5,1.5;-1.5,1.5;1.5,-1.5;-1.5,-1.5"},
                  {"graph", "0-1,1-2,2-3,3-0"}};
  a.build_fingerprint = build_info::fingerprint;
  a.seed = 12345;
  a.iteration = 678;
  return a;
}

void expect_equal(const ActorExport& a, const ActorExport& b) {
  EXPECT_EQ(a.num_robots, b.num_robots);
  EXPECT_EQ(a.observation_dim, b.observation_dim);
  EXPECT_EQ(a.observation_layout, b.observation_layout);
  ASSERT_EQ(a.shapes.size(), b.shapes.size());
  for (std::size_t i = 0; i < a.shapes.size(); ++i) {
    EXPECT_EQ(a.shapes[i].sizes, b.shapes[i].sizes);
    EXPECT_EQ(a.shapes[i].activations, b.shapes[i].activations);
  }
  ASSERT_EQ(a.params.size(), b.params.size());
  for (std::size_t i = 0; i < a.params.size(); ++i) {
    ASSERT_EQ(a.params[i].size(), b.params[i].size());
    EXPECT_EQ(std::memcmp(a.params[i].data(), b.params[i].data(), a.params[i].size() * 4), 0);
  }
  EXPECT_EQ(a.action_scale, b.action_scale);
  EXPECT_EQ(a.env_params, b.env_params);
  EXPECT_EQ(a.build_fingerprint, b.build_fingerprint);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.iteration, b.iteration);
}

TEST(ActorExport, RoundTrip) {
  TempDir dir;
  const ActorExport a = sample_export();
  save_actor_export(dir.file("actor.bin"), a);
  expect_equal(a, load_actor_export(dir.file("actor.bin")));
  EXPECT_EQ(read_file(dir.file("actor.bin")), actor_export_bytes(a));
  EXPECT_EQ(peek_checkpoint_kind(dir.file("actor.bin")), CheckpointKind::actor_export);
}

TEST(ActorExport, SameContentGivesTheSameSha256) {
  TempDir dir;
  save_actor_export(dir.file("a.bin"), sample_export());
  save_actor_export(dir.file("b.bin"), sample_export());
  EXPECT_EQ(sha256_file_hex(dir.file("a.bin")), sha256_file_hex(dir.file("b.bin")));
  ActorExport changed = sample_export();
  changed.params[3][100] = std::nextafter(changed.params[3][100], 10.0F);
  save_actor_export(dir.file("c.bin"), changed);
  EXPECT_NE(sha256_file_hex(dir.file("a.bin")), sha256_file_hex(dir.file("c.bin")));
}

std::string invalid_message(const ActorExport& a) {
  try {
    validate(a);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "valid";
}

TEST(ActorExport, ValidationNamesTheProblem) {
  EXPECT_EQ(invalid_message(sample_export()), "valid");
  ActorExport a = sample_export();
  a.num_robots = 0;
  EXPECT_EQ(invalid_message(a), "actor export: num_robots 0 is outside the valid range 1..1024");
  a = sample_export();
  a.params.pop_back();
  EXPECT_NE(invalid_message(a).find("expected one of each per robot"), std::string::npos);
  a = sample_export();
  a.observation_dim = 13;
  EXPECT_EQ(invalid_message(a),
            "actor export: robot 0: actor input size 12 differs from observation_dim 13");
  a = sample_export();
  a.shapes[1].sizes.back() = 3;
  a.params[1].resize(static_cast<std::size_t>(param_count(a.shapes[1])));
  EXPECT_EQ(invalid_message(a), "actor export: robot 1: actor output size 3 (expected 2)");
  a = sample_export();
  a.shapes[2].activations.back() = Activation::linear;
  EXPECT_EQ(invalid_message(a),
            "actor export: robot 2: the last activation is not tanh (expected a tanh head)");
  a = sample_export();
  a.params[3].pop_back();
  EXPECT_EQ(invalid_message(a),
            "actor export: robot 3: 5121 parameters (expected param_count(shape) = 5122)");
  a = sample_export();
  a.params[0][7] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(invalid_message(a),
            "actor export: robot 0: parameter 7 is nan (expected a finite value)");
  a = sample_export();
  a.action_scale[1] = 0.0F;
  EXPECT_NE(invalid_message(a).find("robot 1: action_scale 0"), std::string::npos);
  a = sample_export();
  a.shapes[0].sizes[1] = 0;
  EXPECT_NE(invalid_message(a).find("robot 0: mlp: layer size 0"), std::string::npos);

  TempDir dir;
  a = sample_export();
  a.params[0][0] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(save_actor_export(dir.file("bad.bin"), a), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir.file("bad.bin")));
}

// Loads `bytes` from a file; returns the error message or "loaded".
std::string load_error(const TempDir& dir, const std::vector<std::byte>& bytes) {
  const fs::path p = dir.file("corrupt.bin");
  write_raw(p, bytes);
  try {
    (void)load_actor_export(p);
  } catch (const CheckpointError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(p.string() + ": ", 0), 0U) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    return what.substr(p.string().size() + 2);
  }
  return "loaded";
}

TEST(ActorExportCorrupt, EveryHeaderAndTableBitFlipIsRejected) {
  TempDir dir;
  const std::vector<std::byte> good = actor_export_bytes(sample_export());
  ASSERT_EQ(load_error(dir, good), "loaded");
  const std::size_t head = test::head_bytes(good) + 8;
  for (std::size_t at = 0; at < head; ++at) {
    std::vector<std::byte> b = good;
    b[at] ^= std::byte{0x04};
    EXPECT_NE(load_error(dir, b), "loaded") << "byte " << at;
  }
}

TEST(ActorExportCorrupt, TruncatedAtEverySixteenth) {
  TempDir dir;
  const std::vector<std::byte> good = actor_export_bytes(sample_export());
  for (std::size_t k = 0; k < 16; ++k) {
    const std::vector<std::byte> b(
        good.begin(), good.begin() + static_cast<std::ptrdiff_t>(good.size() * k / 16));
    EXPECT_NE(load_error(dir, b), "loaded") << k << "/16";
  }
}

TEST(ActorExportCorrupt, FlippedWeightBitTrailingGarbageWrongKindAndVersion) {
  TempDir dir;
  const std::vector<std::byte> good = actor_export_bytes(sample_export());
  {
    std::vector<std::byte> b = good;
    const std::size_t s = test::section_index(b, "actor.2");
    b[test::section_offset(b, s) + test::section_size(b, s) - 1000] ^= std::byte{0x01};
    EXPECT_NE(load_error(dir, b).find("section 'actor.2' checksum mismatch"), std::string::npos);
  }
  {
    std::vector<std::byte> b = good;
    b.push_back(std::byte{0});
    EXPECT_EQ(load_error(dir, b).find("1 trailing bytes after the last section"), 0U);
  }
  {
    std::vector<std::byte> b = good;
    test::put_u32(b, 8, 9);
    EXPECT_EQ(load_error(dir, b),
              "format version 9 is not supported (this build reads versions 1..1)");
  }
  {
    CheckpointWriter w(CheckpointKind::learner_state);
    w.add_section("meta", [](SectionWriter& s) { s.value(4); });
    EXPECT_EQ(load_error(dir, w.bytes()),
              "checkpoint kind is learner_state (2) (expected actor_export (1))");
  }
}

TEST(ActorExportCorrupt, HugeSizesAreRejectedQuicklyWithoutAllocating) {
  TempDir dir;
  const std::vector<std::byte> good = actor_export_bytes(sample_export());
  const std::size_t s = test::section_index(good, "actor.1");
  for (const std::uint64_t size : {std::uint64_t{1} << 40U, std::uint64_t{1} << 28U}) {
    // The table's section size.
    std::vector<std::byte> b = good;
    test::put_u64(b, test::entry_at(s) + 40, size);
    test::rehash_header(b);
    write_raw(dir.file("huge.bin"), b);
    const auto load_huge = [&] { (void)load_actor_export(dir.file("huge.bin")); };
    test::CountedLoad load = count_failed_load(load_huge);
    EXPECT_NE(load.what.find("section 'actor.1' of " + std::to_string(size) + " bytes at offset"),
              std::string::npos)
        << load.what;
    EXPECT_LT(load.stats.bytes, 4 << 20);

    // The parameter vector's length prefix inside a correctly checksummed section:
    // endianness(1) sizes(8 + 4*4) activations(8 + 3) scale(4), then the length.
    b = good;
    const std::size_t at = static_cast<std::size_t>(test::section_offset(b, s)) + 1 + 24 + 11 + 4;
    ASSERT_EQ(test::get_u64(b, at), 5122U) << "layout of actor.<i> changed";
    test::put_u64(b, at, size);
    test::rehash_section(b, s);
    write_raw(dir.file("huge.bin"), b);
    load = count_failed_load(load_huge);
    EXPECT_NE(load.what.find("section 'actor.1': parameters has length " + std::to_string(size) +
                             " (at most 5122)"),
              std::string::npos)
        << load.what;
    EXPECT_LT(load.stats.bytes, 4 << 20);
  }
}

TEST(ActorExportCorrupt, NonFiniteWeightWithAValidChecksumIsRejected) {
  TempDir dir;
  std::vector<std::byte> b = actor_export_bytes(sample_export());
  const std::size_t s = test::section_index(b, "actor.0");
  const std::size_t first_param = static_cast<std::size_t>(test::section_offset(b, s)) + 48;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(b.data() + first_param + 4 * 10, &nan, 4);
  test::rehash_section(b, s);
  EXPECT_EQ(load_error(dir, b),
            "actor export: robot 0: parameter 10 is nan (expected a finite value)");
}

TEST(ActorExportCorrupt, MissingActorSection) {
  TempDir dir;
  ActorExport a = sample_export();
  std::vector<std::byte> good = actor_export_bytes(a);
  // Claim 5 robots in meta: there are only 4 actor sections.
  const std::size_t meta = test::section_index(good, "meta");
  std::vector<std::byte> b = good;
  test::put_u32(b, static_cast<std::size_t>(test::section_offset(b, meta)) + 1, 5);
  test::rehash_section(b, meta);
  EXPECT_EQ(load_error(dir, b),
            "6 sections for 5 robots (expected meta, env and one actor.<i> per robot: 7)");
}

// Random byte changes inside sections, with the checksums recomputed so that every change
// reaches the section parser: each load either succeeds with a valid export or throws
// CheckpointError, never anything else, and never allocates more than the file could justify.
TEST(ActorExportCorrupt, RechecksummedRandomMutationsOnlyGiveCheckpointErrors) {
  const std::vector<std::byte> good = actor_export_bytes(sample_export());
  const std::size_t sections = test::get_u32(good, 16);
  rng::Lane lane(99, rng::Stream::test, 0);
  int rejected = 0, loaded = 0;
  std::int64_t largest = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<std::byte> b = good;
    const std::size_t s = lane.next_below(static_cast<std::uint32_t>(sections));
    const std::uint64_t size = test::section_size(b, s);
    // Bias towards the first bytes of a section, where its sizes and counts live.
    const std::uint64_t span = lane.next_below(2) == 0 ? std::min<std::uint64_t>(size, 64) : size;
    const std::size_t at = static_cast<std::size_t>(test::section_offset(b, s)) +
                           lane.next_below(static_cast<std::uint32_t>(span));
    b[at] ^= static_cast<std::byte>(1 + lane.next_below(255));
    test::rehash_section(b, s);
    test::AllocCounter counter;
    try {
      const ActorExport a = actor_export_from_bytes(std::move(b), "fuzz.bin");
      EXPECT_EQ(invalid_message(a), "valid");
      ++loaded;
    } catch (const CheckpointError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("fuzz.bin: ", 0), 0U) << e.what();
      ++rejected;
    }
    largest = std::max(largest, counter.stats().largest);
  }
  EXPECT_GT(rejected, 1000);
  EXPECT_GT(loaded, 100);  // most changed weights are still valid weights
  EXPECT_LT(largest, 1 << 20);
}

TEST(ActorPolicy, ScalesTheTanhHead) {
  const ActorExport a = sample_export();
  ActorPolicy policy(a, 2);
  MlpInference net(a.shapes[2], a.params[2], 1);
  rng::Lane lane(3, rng::Stream::test, 0);
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<float> obs(12);
    for (float& x : obs) x = lane.next_uniform(-3.0F, 3.0F);
    float action[2], raw[2];
    policy.act(obs, action);
    net.forward_one(obs, raw);
    EXPECT_EQ(action[0], 0.5F * raw[0]);
    EXPECT_EQ(action[1], 0.5F * raw[1]);
    EXPECT_LE(std::abs(action[0]), 0.5F);
  }
  try {
    ActorPolicy bad(a, 4);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "actor export: robot 4 is outside the valid range 0..3");
  }
  std::vector<float> obs(12, 0.1F);
  float action[2];
  test::AllocCounter counter;
  policy.act(obs, action);
  EXPECT_EQ(counter.stats().calls, 0);
}

TEST(MlpShapeIo, RoundTripAndBounds) {
  const MlpShape shape{{5, 7, 3}, {Activation::tanh, Activation::linear}};
  MlpShape deep;
  deep.sizes.assign(70, 4);
  deep.activations.assign(69, Activation::relu);
  CheckpointWriter w(CheckpointKind::learner_state);
  w.add_section("shape", [&](SectionWriter& s) { write_mlp_shape(s, shape); });
  w.add_section("deep", [&](SectionWriter& s) { write_mlp_shape(s, deep); });
  w.add_section("badcode", [&](SectionWriter& s) {
    s.values<int>(std::vector<int>{3, 2});
    s.value(std::uint64_t{1});
    s.value(std::uint8_t{7});
  });
  const CheckpointReader r(w.bytes(), "shape.ckpt", CheckpointKind::learner_state);
  r.read_section("shape", [&](SectionReader& s) {
    const MlpShape back = read_mlp_shape(s);
    EXPECT_EQ(back.sizes, shape.sizes);
    EXPECT_EQ(back.activations, shape.activations);
  });
  try {
    r.read_section("deep", [&](SectionReader& s) { (void)read_mlp_shape(s); });
    ADD_FAILURE();
  } catch (const CheckpointError& e) {
    EXPECT_STREQ(e.what(), "shape.ckpt: section 'deep': layer sizes has length 70 (at most 64)");
  }
  try {
    r.read_section("badcode", [&](SectionReader& s) { (void)read_mlp_shape(s); });
    ADD_FAILURE();
  } catch (const CheckpointError& e) {
    EXPECT_STREQ(e.what(),
                 "shape.ckpt: section 'badcode': activation code 7 (0 linear, 1 relu, 2 tanh)");
  }
}

// Exports written by earlier builds (tests/data/README.md) re-save to the same bytes: the
// encoding is the file format, whatever code writes it. The values known from how they were made
// are checked too, so that two fields of one type read into each other's places cannot pass as
// a byte-identical re-save.
void expect_resaved_unchanged(const char* file, std::uint64_t seed, std::uint64_t iteration) {
  const fs::path path = fs::path(FORMATION_TEST_DATA) / file;
  const ActorExport a = load_actor_export(path);
  EXPECT_EQ(actor_export_bytes(a), read_file(path));
  EXPECT_EQ(a.num_robots, 4);
  EXPECT_EQ(a.observation_dim, 12);
  EXPECT_EQ(a.seed, seed);
  EXPECT_EQ(a.iteration, iteration);
  EXPECT_EQ(env_param(a, "graph"), "\"ring\"");
  const MlpShape shape{{12, 64, 64, 2}, {Activation::relu, Activation::relu, Activation::tanh}};
  for (const MlpShape& s : a.shapes) {
    EXPECT_EQ(s.sizes, shape.sizes);
    EXPECT_EQ(s.activations, shape.activations);
  }
}

TEST(ActorExportCompat, AnEarlierBuildsExportsResaveToTheSameBytes) {
  expect_resaved_unchanged("actor.bin", 1, 40000);
  expect_resaved_unchanged("maddpg_actor.bin", 1, 3000);
}

TEST(ActorExport, EnvParamLookup) {
  const ActorExport a = sample_export();
  EXPECT_EQ(env_param(a, "d"), "0.6");
  try {
    (void)env_param(a, "kappa");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("env parameter 'kappa' is missing"), std::string::npos);
  }
}

}  // namespace
}  // namespace formation
