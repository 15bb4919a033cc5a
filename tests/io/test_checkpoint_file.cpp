#include "formation/core/checkpoint_file.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "checkpoint_bytes.h"
#include "formation/core/atomic_file.h"
#include "io_test_files.h"
#include "support/alloc_counter.h"

namespace formation {
namespace {

namespace fs = std::filesystem;

using test::count_failed_load;
using test::entry_at;
using test::get_u32;
using test::get_u64;
using test::head_bytes;
using test::put_u32;
using test::put_u64;
using test::read_file;
using test::rehash_header;
using test::rehash_section;
using test::TempDir;
using test::write_raw;

CheckpointWriter sample_writer(int variant = 0) {
  CheckpointWriter w(CheckpointKind::learner_state);
  w.add_section("alpha", [&](SectionWriter& s) {
    s.value(std::int32_t{-7 + variant});
    s.value(std::uint64_t{1} << 40U);
    s.value(true);
    s.value(2.5);
    s.value(CheckpointKind::actor_export);
    s.string("hello, checkpoint");
  });
  w.add_section("beta.matrix", [&](SectionWriter& s) {
    Eigen::MatrixXf m(3, 4);
    for (int i = 0; i < 12; ++i) m.data()[i] = 0.25F * static_cast<float>(i) - 1.0F;
    s.matrix(m);
    Eigen::VectorXf v = Eigen::VectorXf::LinSpaced(5, -2.0F, 2.0F);
    s.vector(v);
  });
  w.add_section("gamma-floats", [&](SectionWriter& s) {
    std::vector<float> xs(1000);
    for (std::size_t i = 0; i < xs.size(); ++i) xs[i] = 1.5F + static_cast<float>(i);
    s.floats(xs);
  });
  return w;
}

void read_sample(const CheckpointReader& r) {
  r.read_section("alpha", [](SectionReader& s) {
    EXPECT_EQ(s.value<std::int32_t>(), -7);
    EXPECT_EQ(s.value<std::uint64_t>(), std::uint64_t{1} << 40U);
    EXPECT_TRUE(s.value<bool>());
    EXPECT_EQ(s.value<double>(), 2.5);
    EXPECT_EQ(s.value<CheckpointKind>(), CheckpointKind::actor_export);
    EXPECT_EQ(s.string(100, "greeting"), "hello, checkpoint");
  });
  r.read_section("beta.matrix", [](SectionReader& s) {
    Eigen::MatrixXf m;
    s.matrix(m, 10, 10, "m");
    ASSERT_EQ(m.rows(), 3);
    ASSERT_EQ(m.cols(), 4);
    for (int i = 0; i < 12; ++i) EXPECT_EQ(m.data()[i], 0.25F * static_cast<float>(i) - 1.0F);
    Eigen::VectorXf v;
    s.vector(v, 5, "v");
    EXPECT_EQ(v, Eigen::VectorXf::LinSpaced(5, -2.0F, 2.0F));
  });
  r.read_section("gamma-floats", [](SectionReader& s) {
    std::vector<float> xs;
    s.floats(xs, 1000, "xs");
    ASSERT_EQ(xs.size(), 1000U);
    for (std::size_t i = 0; i < xs.size(); ++i) EXPECT_EQ(xs[i], 1.5F + static_cast<float>(i));
  });
}

// Expects construction and parsing of `bytes` to fail with a one-line CheckpointError that
// names the file and contains `fragment`.
void expect_rejected(const std::vector<std::byte>& bytes, const std::string& fragment) {
  try {
    CheckpointReader r(bytes, "bad.ckpt", CheckpointKind::learner_state);
    read_sample(r);
    ADD_FAILURE() << "accepted a corrupted file; expected an error containing '" << fragment << "'";
  } catch (const CheckpointError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("bad.ckpt: ", 0), 0U) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << "message: " << what;
  }
}

TEST(CheckpointFile, RoundTripInMemoryAndOnDisk) {
  const std::vector<std::byte> bytes = sample_writer().bytes();
  CheckpointReader in_memory(bytes, "mem", CheckpointKind::learner_state);
  EXPECT_EQ(in_memory.format_version(), checkpoint_format_version);
  EXPECT_EQ(in_memory.section_names(),
            (std::vector<std::string>{"alpha", "beta.matrix", "gamma-floats"}));
  read_sample(in_memory);

  TempDir dir;
  const fs::path p = dir.path() / "state.ckpt";
  sample_writer().write(p);
  EXPECT_EQ(read_file(p), bytes);
  read_sample(CheckpointReader(p, CheckpointKind::learner_state));
  EXPECT_EQ(peek_checkpoint_kind(p), CheckpointKind::learner_state);
}

TEST(CheckpointFile, LayoutMatchesTheDocumentedFormat) {
  const std::vector<std::byte> b = sample_writer().bytes();
  EXPECT_EQ(std::memcmp(b.data(), "FORMCKPT", 8), 0);
  EXPECT_EQ(get_u32(b, 8), 1U);
  EXPECT_EQ(get_u32(b, 12), 2U);
  EXPECT_EQ(get_u32(b, 16), 3U);
  EXPECT_EQ(get_u32(b, 20), 0U);
  const std::size_t head = head_bytes(b);
  EXPECT_EQ(get_u64(b, head), XXH64(b.data(), head, 0));
  std::uint64_t offset = head + 8;
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(get_u64(b, entry_at(i) + 32), offset);
    const std::uint64_t size = get_u64(b, entry_at(i) + 40);
    EXPECT_EQ(get_u64(b, entry_at(i) + 48), XXH64(b.data() + offset, size, 0));
    EXPECT_EQ(static_cast<int>(b[offset]), 1) << "cereal little-endian flag";
    offset += size;
  }
  EXPECT_EQ(offset, b.size());
}

TEST(CheckpointFile, SameContentGivesIdenticalBytes) {
  EXPECT_EQ(sample_writer().bytes(), sample_writer().bytes());
  EXPECT_NE(sample_writer(0).bytes(), sample_writer(1).bytes());
}

TEST(CheckpointFile, RejectsBadSectionNames) {
  CheckpointWriter w(CheckpointKind::actor_export);
  auto nothing = [](SectionWriter&) {};
  EXPECT_THROW(w.add_section("", nothing), std::invalid_argument);
  EXPECT_THROW(w.add_section("has space", nothing), std::invalid_argument);
  EXPECT_THROW(w.add_section(std::string(32, 'a'), nothing), std::invalid_argument);
  w.add_section(std::string(31, 'a'), nothing);
  EXPECT_THROW(w.add_section(std::string(31, 'a'), nothing), std::invalid_argument);
}

TEST(CheckpointFile, EveryHeaderAndTableBitFlipIsRejected) {
  const std::vector<std::byte> good = sample_writer().bytes();
  const std::size_t head = head_bytes(good) + 8;
  for (std::size_t at = 0; at < head; ++at) {
    for (int bit : {0, 7}) {
      std::vector<std::byte> b = good;
      b[at] ^= static_cast<std::byte>(1U << bit);
      EXPECT_THROW(CheckpointReader(b, "bad.ckpt", CheckpointKind::learner_state), CheckpointError)
          << "byte " << at << " bit " << bit;
    }
  }
}

// `bytes` with the little-endian word at `at` replaced by `x`.
std::vector<std::byte> with_u32(std::vector<std::byte> bytes, std::size_t at, std::uint32_t x) {
  put_u32(bytes, at, x);
  return bytes;
}

TEST(CheckpointFile, HeaderFieldsGiveSpecificMessages) {
  const std::vector<std::byte> good = sample_writer().bytes();
  {
    std::vector<std::byte> b = good;
    b[3] = std::byte{'X'};
    expect_rejected(b, "magic is \"FORXCKPT\" (expected \"FORMCKPT\")");
  }
  expect_rejected(with_u32(good, 8, 2),
                  "format version 2 is not supported (this build reads versions 1..1)");
  expect_rejected(with_u32(good, 8, 0), "format version 0 is not supported");
  expect_rejected(with_u32(good, 12, 1), "kind is actor_export (1) (expected learner_state (2))");
  expect_rejected(with_u32(good, 12, 99), "unknown kind 99");
  expect_rejected(with_u32(good, 16, 0x7FFFFFFF),
                  "section count 2147483647 is too large (at most 65536)");
  expect_rejected(with_u32(good, 16, 60000), "section table of 60000 entries needs");
  expect_rejected(with_u32(good, 20, 5), "reserved header field is 5");
  {
    std::vector<std::byte> b = good;
    b[entry_at(1)] ^= std::byte{1};
    expect_rejected(b, "header checksum mismatch");
  }
}

TEST(CheckpointFile, HugeSectionSizesAreRejectedWithoutAllocating) {
  TempDir dir;
  const std::vector<std::byte> good = sample_writer().bytes();
  for (const std::uint64_t size : {std::uint64_t{1} << 40U, std::uint64_t{1} << 28U}) {
    for (const bool rehash : {false, true}) {
      std::vector<std::byte> b = good;
      put_u64(b, entry_at(2) + 40, size);
      if (rehash) rehash_header(b);
      const fs::path p = dir.path() / "huge.ckpt";
      write_raw(p, b);
      const test::CountedLoad load =
          count_failed_load([&] { CheckpointReader r(p, CheckpointKind::learner_state); });
      EXPECT_NE(load.what.find(rehash ? "extends beyond the end" : "header checksum mismatch"),
                std::string::npos)
          << load.what;
      EXPECT_LT(load.stats.largest, 1 << 20) << "size " << size;
      EXPECT_LT(load.stats.bytes, 4 << 20) << "size " << size;
    }
  }
}

TEST(CheckpointFile, HugeLengthPrefixesInsideASectionAreRejectedWithoutAllocating) {
  // A section that is correctly framed and checksummed but whose cereal length prefix lies:
  // the bounded reader must refuse before resizing (cereal alone would allocate it).
  for (const std::uint64_t n : {std::uint64_t{1} << 40U, std::uint64_t{1} << 28U}) {
    CheckpointWriter w(CheckpointKind::learner_state);
    w.add_section("lie", [&](SectionWriter& s) {
      s.value(n);
      s.value(1.0F);
    });
    const std::vector<std::byte> bytes = w.bytes();
    const CheckpointReader r(bytes, "lie.ckpt", CheckpointKind::learner_state);
    for (int what = 0; what < 4; ++what) {
      const test::CountedLoad load = count_failed_load([&] {
        r.read_section("lie", [&](SectionReader& s) {
          std::vector<float> f;
          std::vector<std::uint8_t> u;
          Eigen::VectorXf v;
          switch (what) {
            case 0:
              s.floats(f, std::numeric_limits<std::size_t>::max(), "weights");
              break;
            case 1:
              s.values<std::uint8_t>(u, std::numeric_limits<std::size_t>::max(), "bytes");
              break;
            case 2:
              (void)s.string(std::numeric_limits<std::size_t>::max(), "name");
              break;
            default:
              s.vector(v, std::numeric_limits<std::int64_t>::max(), "v");
              break;
          }
        });
      });
      const std::string& message = load.what;
      EXPECT_NE(message.find("lie.ckpt: section 'lie': "), std::string::npos) << message;
      EXPECT_NE(message.find("has length " + std::to_string(n)), std::string::npos) << message;
      EXPECT_NE(message.find("fit in the 4 bytes left"), std::string::npos) << message;
      EXPECT_LT(load.stats.largest, 1 << 20);
    }
  }
}

TEST(CheckpointFile, LargeFilesAreJudgedByTheirHeaderBeforeBeingRead) {
  TempDir dir;
  // A sparse 1 GiB file: a garbage header, and a valid header whose table misses the file size.
  const fs::path garbage = dir.path() / "garbage.bin";
  {
    std::ofstream out(garbage, std::ios::binary);
    out << "not a checkpoint at all";
  }
  fs::resize_file(garbage, std::uintmax_t{1} << 30U);
  const fs::path padded = dir.path() / "padded.ckpt";
  write_raw(padded, sample_writer().bytes());
  fs::resize_file(padded, std::uintmax_t{1} << 30U);
  for (const auto& [path, fragment] :
       {std::pair{garbage, std::string("magic is \"not a ch\"")},
        std::pair{padded, std::string("trailing bytes after the last section")}}) {
    const test::CountedLoad load =
        count_failed_load([&] { CheckpointReader r(path, CheckpointKind::learner_state); });
    EXPECT_NE(load.what.find(fragment), std::string::npos) << load.what;
    EXPECT_LT(load.stats.bytes, 1 << 20);
  }
}

TEST(CheckpointFile, DuplicateSectionNamesAreRejected) {
  std::vector<std::byte> b = sample_writer().bytes();
  std::byte name[32] = {};
  std::memcpy(name, "alpha", 5);
  std::memcpy(b.data() + entry_at(2), name, sizeof name);
  rehash_header(b);
  expect_rejected(b, "section 'alpha' appears twice (unique section names)");
}

TEST(CheckpointFile, TruncationAtEverySixteenthIsRejected) {
  const std::vector<std::byte> good = sample_writer().bytes();
  for (std::size_t k = 0; k < 16; ++k) {
    const std::vector<std::byte> b(
        good.begin(), good.begin() + static_cast<std::ptrdiff_t>(good.size() * k / 16));
    EXPECT_THROW(CheckpointReader(b, "bad.ckpt", CheckpointKind::learner_state), CheckpointError)
        << k << "/16";
  }
  std::vector<std::byte> b(good.begin(), good.end() - 1);
  expect_rejected(b, "extends beyond the end");
  expect_rejected({}, "file is 0 bytes, too small for a checkpoint header (at least 32 bytes)");
}

TEST(CheckpointFile, FlippedBitInFloatPayloadIsCaughtByTheChecksum) {
  std::vector<std::byte> b = sample_writer().bytes();
  const std::uint64_t offset = get_u64(b, entry_at(2) + 32);
  b[offset + 9 + 4 * 500 + 2] ^= std::byte{0x10};  // inside float 500 of "gamma-floats"
  expect_rejected(b, "section 'gamma-floats' checksum mismatch");
}

TEST(CheckpointFile, TrailingGarbageIsRejected) {
  for (std::size_t extra : {1U, 100U}) {
    std::vector<std::byte> b = sample_writer().bytes();
    b.insert(b.end(), extra, std::byte{0});
    expect_rejected(b, std::to_string(extra) + " trailing bytes after the last section");
  }
}

TEST(CheckpointFile, WrongKindIsRejected) {
  const std::vector<std::byte> b = sample_writer().bytes();
  try {
    CheckpointReader r(b, "x.ckpt", CheckpointKind::actor_export);
    ADD_FAILURE() << "accepted the wrong kind";
  } catch (const CheckpointError& e) {
    EXPECT_STREQ(e.what(),
                 "x.ckpt: checkpoint kind is learner_state (2) (expected actor_export (1))");
  }
}

TEST(CheckpointFile, SectionContentErrorsNameFileAndSection) {
  const std::vector<std::byte> bytes = sample_writer().bytes();
  const CheckpointReader r(bytes, "s.ckpt", CheckpointKind::learner_state);
  auto message = [&](const std::string& section, const std::function<void(SectionReader&)>& f) {
    try {
      r.read_section(section, f);
    } catch (const CheckpointError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // Not consumed exactly.
  EXPECT_EQ(message("alpha", [](SectionReader& s) { (void)s.value<std::int32_t>(); }),
            "s.ckpt: section 'alpha': 46 unread bytes at the end (the section is consumed "
            "exactly)");
  // Reading beyond the end.
  EXPECT_NE(message("gamma-floats",
                    [](SectionReader& s) {
                      std::vector<float> xs;
                      s.floats(xs, 1000, "xs");
                      (void)s.value<double>();
                    })
                .find("truncated: 8 bytes needed (0 bytes left in the section)"),
            std::string::npos);
  // A known maximum.
  EXPECT_EQ(message("gamma-floats",
                    [](SectionReader& s) {
                      std::vector<float> xs;
                      s.floats(xs, 10, "weights");
                    }),
            "s.ckpt: section 'gamma-floats': weights has length 1000 (at most 10)");
  // Exact shapes.
  EXPECT_EQ(message("beta.matrix",
                    [](SectionReader& s) {
                      Eigen::MatrixXf m(4, 3);
                      s.matrix_exact(m, "W");
                    }),
            "s.ckpt: section 'beta.matrix': W is 3x4 (expected 4x3)");
  EXPECT_EQ(message("beta.matrix",
                    [](SectionReader& s) {
                      Eigen::MatrixXf m;
                      s.matrix(m, 2, 100, "W");
                    }),
            "s.ckpt: section 'beta.matrix': W is 3x4 (at most 2x100)");
  // A bool that is neither 0 nor 1 (the first byte of alpha's int32 -7 is 0xf9).
  EXPECT_EQ(message("alpha", [](SectionReader& s) { (void)s.value<bool>(); }),
            "s.ckpt: section 'alpha': bool value 249 (0 or 1)");
  EXPECT_EQ(message("delta", [](SectionReader&) {}),
            "s.ckpt: section 'delta' is missing (sections present: alpha, beta.matrix, "
            "gamma-floats)");
  // Exceptions thrown by the parser's own checks become CheckpointError too.
  EXPECT_EQ(message("alpha", [](SectionReader&) { throw std::invalid_argument("bad thing"); }),
            "s.ckpt: section 'alpha': bad thing (valid content)");
}

// ---- structured payloads through cereal serialize() (checkpoint_section.h) --------------------

enum class Mode : std::uint8_t { off = 0, on = 1, both = 2 };

struct Counters {
  std::int64_t steps = 0;
  double sum = 0;
  std::int32_t robots = 0;
  bool done = false;
  Mode mode = Mode::off;
};

template <class Archive>
void serialize(Archive& ar, Counters& c) {
  ar(c.steps, c.sum, c.robots, c.done, c.mode);
}

struct Shape {
  std::vector<int> sizes;
  std::vector<Mode> modes;
  std::string name;
};

template <class Archive>
void serialize(Archive& ar, Shape& s) {
  ar(bounded(s.sizes, 8, "sizes"), bounded(s.modes, 8, "modes"), bounded(s.name, 16, "name"));
}

const Counters sample_counters{-12345678901, 0.375, 64, true, Mode::both};
const Shape sample_shape{{12, 64, 2}, {Mode::on, Mode::off}, "actor"};

// The bytes of a section written by `fill`.
std::vector<std::byte> section_of(const std::function<void(SectionWriter&)>& fill) {
  CheckpointWriter w(CheckpointKind::learner_state);
  w.add_section("s", fill);
  return test::section_bytes(w.bytes(), 0);
}

TEST(CheckpointSection, ObjectsWriteTheBytesOfTheValuePath) {
  const std::vector<std::byte> by_object = section_of([](SectionWriter& s) {
    s.object(sample_counters, sample_shape);
    s.object(std::vector<float>{1.5F, -2.0F}, std::string("text"),
             std::map<std::string, std::string>{{"b", "2"}, {"a", "1"}});
  });
  const std::vector<std::byte> by_value = section_of([](SectionWriter& s) {
    s.value(sample_counters.steps);
    s.value(sample_counters.sum);
    s.value(sample_counters.robots);
    s.value(sample_counters.done);
    s.value(sample_counters.mode);
    s.values<int>(sample_shape.sizes);
    s.value(std::uint64_t{2});
    s.value(Mode::on);
    s.value(Mode::off);
    s.string("actor");
    s.floats(std::vector<float>{1.5F, -2.0F});
    s.string("text");
    s.value(std::uint64_t{2});  // a map: its size, then key and value of each entry in key order
    s.string("a");
    s.string("1");
    s.string("b");
    s.string("2");
  });
  EXPECT_EQ(by_object, by_value);
  // Little endian after cereal's endianness flag (1: little).
  ASSERT_GE(by_object.size(), 9U);
  EXPECT_EQ(by_object[0], std::byte{1});
  EXPECT_EQ(test::get_u64(by_object, 1), static_cast<std::uint64_t>(sample_counters.steps));
}

TEST(CheckpointSection, ObjectsReadBackThroughTheirSerialize) {
  CheckpointWriter w(CheckpointKind::learner_state);
  w.add_section("s", [](SectionWriter& s) { s.object(sample_counters, sample_shape); });
  const CheckpointReader r(w.bytes(), "o.ckpt", CheckpointKind::learner_state);
  r.read_section("s", [](SectionReader& s) {
    Counters c;
    Shape shape;
    s.object(c, shape);
    EXPECT_EQ(c.steps, sample_counters.steps);
    EXPECT_EQ(c.sum, sample_counters.sum);
    EXPECT_EQ(c.robots, sample_counters.robots);
    EXPECT_EQ(c.done, sample_counters.done);
    EXPECT_EQ(c.mode, sample_counters.mode);
    EXPECT_EQ(shape.sizes, sample_shape.sizes);
    EXPECT_EQ(shape.modes, sample_shape.modes);
    EXPECT_EQ(shape.name, sample_shape.name);
  });
}

// What reading `bytes` (one section "s") as a Counters then a Shape says.
std::string object_error(const std::vector<std::byte>& bytes) {
  const CheckpointReader r(bytes, "o.ckpt", CheckpointKind::learner_state);
  try {
    r.read_section("s", [](SectionReader& s) {
      Counters c;
      Shape shape;
      s.object(c, shape);
    });
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "loaded";
}

TEST(CheckpointSection, ObjectsAreReadThroughTheChecks) {
  auto bytes_of = [](const std::function<void(SectionWriter&)>& fill) {
    CheckpointWriter w(CheckpointKind::learner_state);
    w.add_section("s", fill);
    return w.bytes();
  };
  // A short section fails at the first missing field.
  EXPECT_EQ(object_error(bytes_of([](SectionWriter& s) { s.value(std::int64_t{1}); })),
            "o.ckpt: section 's': truncated: 8 bytes needed (0 bytes left in the section)");
  // A bool is 0 or 1.
  EXPECT_EQ(object_error(bytes_of([](SectionWriter& s) {
              s.value(std::int64_t{1});
              s.value(1.0);
              s.value(std::int32_t{4});
              s.value(std::uint8_t{2});
            })),
            "o.ckpt: section 's': bool value 2 (0 or 1)");
  // A bounded member's maximum.
  Shape long_name = sample_shape;
  long_name.name.assign(17, 'x');
  EXPECT_EQ(object_error(bytes_of([&](SectionWriter& s) { s.object(sample_counters, long_name); })),
            "o.ckpt: section 's': name has length 17 (at most 16)");
}

TEST(CheckpointSection, HugeBoundedLengthsAreRejectedWithoutAllocating) {
  // Each of the shape's three containers in turn claims 2^40 elements, under a maximum the
  // caller made huge: only the bytes left stop it.
  struct Huge {
    std::vector<int> sizes;
    std::vector<Mode> modes;
    std::string name;
  };
  for (int which = 0; which < 3; ++which) {
    CheckpointWriter w(CheckpointKind::learner_state);
    w.add_section("s", [&](SectionWriter& s) {
      for (int k = 0; k < which; ++k) s.value(std::uint64_t{0});
      s.value(std::uint64_t{1} << 40U);
      s.value(std::uint32_t{7});
    });
    const CheckpointReader r(w.bytes(), "huge.ckpt", CheckpointKind::learner_state);
    const test::CountedLoad load = count_failed_load([&] {
      r.read_section("s", [&](SectionReader& s) {
        Huge h;
        const auto most = std::numeric_limits<std::uint64_t>::max();
        s.object(bounded(h.sizes, most, "sizes"), bounded(h.modes, most, "modes"),
                 bounded(h.name, most, "name"));
      });
    });
    const char* names[] = {"sizes", "modes", "name"};
    EXPECT_NE(load.what.find(std::string(names[which]) + " has length 1099511627776"),
              std::string::npos)
        << load.what;
    EXPECT_NE(load.what.find("fit in the 4 bytes left"), std::string::npos) << load.what;
    EXPECT_LT(load.stats.largest, 1 << 20);
  }
}

TEST(CheckpointFile, BadEndiannessFlagIsRejected) {
  std::vector<std::byte> b = sample_writer().bytes();
  b[get_u64(b, entry_at(0) + 32)] = std::byte{7};
  rehash_section(b, 0);
  expect_rejected(b, "section 'alpha': endianness flag is 7 (0 or 1)");
}

TEST(CheckpointFile, ErrorsNameTheMissingFile) {
  TempDir dir;
  const fs::path p = dir.path() / "nope.ckpt";
  try {
    CheckpointReader r(p, CheckpointKind::actor_export);
    ADD_FAILURE();
  } catch (const CheckpointError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(p.string() + ": cannot open checkpoint", 0), 0U)
        << e.what();
  }
}

// ---- atomic writes (atomic_file.h; its own tests are in test_atomic_file.cpp) ------------------

// The names in dir, sorted: a temporary of any name left behind shows up here.
std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

CheckpointWriter big_writer() {
  CheckpointWriter w(CheckpointKind::learner_state);
  w.add_section("big", [](SectionWriter& s) {
    std::vector<float> xs(100000, 3.0F);
    s.floats(xs);
  });
  return w;
}

TEST(CheckpointFileAtomic, FailedWriteLeavesTheOldFileAndNoTemporary) {
  TempDir dir;
  const fs::path p = dir.path() / "state.ckpt";
  sample_writer().write(p);
  const std::vector<std::byte> old = read_file(p);

  // The child may write at most 4 KiB per file: the 400 KB checkpoint's write fails (EFBIG).
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    int code = 3;
    try {
      big_writer().write(p);
      code = 1;  // should have failed
    } catch (const FileWriteError& e) {
      code = std::string(e.what()).rfind(p.string() + ": cannot write: write failed: ", 0) == 0 ? 0
                                                                                                : 2;
    }
    ::_exit(code);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: write succeeded, 2: wrong message";
  EXPECT_EQ(read_file(p), old);
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"state.ckpt"});
  read_sample(CheckpointReader(p, CheckpointKind::learner_state));
}

TEST(CheckpointFileAtomic, ReplacesAnExistingFile) {
  TempDir dir;
  const fs::path p = dir.path() / "state.ckpt";
  sample_writer(0).write(p);
  sample_writer(1).write(p);
  EXPECT_EQ(read_file(p), sample_writer(1).bytes());
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"state.ckpt"});
}

}  // namespace
}  // namespace formation
