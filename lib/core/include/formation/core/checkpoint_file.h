// Checkpoint files: our own framing around cereal portable binary.
//
// cereal does not validate its input (a 73-byte file can make it allocate gigabytes, a flipped
// bit loads silently, trailing garbage is accepted), so every file is framed and checked here
// before cereal sees a byte, and every size cereal would trust is checked against the bytes left.
//
// Layout (all integers little endian):
//
//   offset 0   magic "FORMCKPT" (8 bytes)
//          8   format version u32            (checkpoint_format_version)
//         12   kind u32                       (CheckpointKind)
//         16   section count u32              (0..max_checkpoint_sections)
//         20   reserved u32, must be 0
//         24   section table: count entries of 56 bytes each
//                name   32 bytes, ASCII [A-Za-z0-9_.-], zero padded (1..31 characters)
//                offset u64  from the start of the file
//                size   u64  bytes
//                hash   u64  XXH64 (seed 0) of the section's bytes
//    24+56n    XXH64 (seed 0) of bytes [0, 24+56n): header and table
//    32+56n    the sections, contiguous, in table order, ending exactly at the end of the file
//
// A section is one cereal PortableBinary archive (it starts with cereal's endianness byte).
// Sections are written through SectionWriter and read through SectionReader, whose every
// length prefix is checked against the bytes left in the section (and a caller-given maximum)
// before anything is allocated; a section must be consumed exactly.
//
// Files are byte-identical for the same content: no timestamps, no padding with garbage.
//
// Writes are atomic (atomic_file.h): the file is built in memory and replaces `<path>` through a
// temporary in the same directory. A reader sees the old file or the new one, never half; a
// failed write removes its temporary file and leaves the old file untouched.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace cereal {
class PortableBinaryOutputArchive;
class PortableBinaryInputArchive;
}  // namespace cereal

namespace formation {

// Every problem with a checkpoint file: what() is one line,
// "<path>: <what is wrong> (<valid range or expected value>)".
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Values are part of the file format: never renumber.
enum class CheckpointKind : std::uint32_t {
  actor_export = 1,   // actors only: what deploy/ reads (actor_export.h)
  learner_state = 2,  // everything needed to continue training bit for bit
};
std::string_view to_string(CheckpointKind kind);

inline constexpr char checkpoint_magic[8] = {'F', 'O', 'R', 'M', 'C', 'K', 'P', 'T'};
inline constexpr std::uint32_t checkpoint_format_version = 1;
// Versions this build can read (inclusive range).
inline constexpr std::uint32_t checkpoint_min_format_version = 1;
inline constexpr std::uint32_t checkpoint_max_format_version = 1;
inline constexpr std::uint32_t max_checkpoint_sections = 65536;
inline constexpr std::size_t checkpoint_section_name_max = 31;
inline constexpr std::size_t checkpoint_header_bytes = 24;
inline constexpr std::size_t checkpoint_table_entry_bytes = 56;

// ---- writing -----------------------------------------------------------------------------------

// Serializes values into one section (a cereal portable binary archive over a byte vector).
class SectionWriter {
 public:
  explicit SectionWriter(std::vector<char>& out);
  ~SectionWriter();
  SectionWriter(const SectionWriter&) = delete;
  SectionWriter& operator=(const SectionWriter&) = delete;

  // One arithmetic value (bool, integers, float, double) or an enum (as its underlying type).
  template <class T>
  void value(const T& x);
  // A length prefix (u64) then the elements: strings, arrays of arithmetic values.
  void string(std::string_view s);
  template <class T>
  void values(std::span<const T> xs);  // arithmetic T
  void floats(std::span<const float> xs) { values<float>(xs); }
  // Eigen: rows and cols (u64 each) then the coefficients column-major.
  void matrix(const Eigen::Ref<const Eigen::MatrixXf>& m);
  void vector(const Eigen::Ref<const Eigen::VectorXf>& v);

 private:
  void write_bytes_(const void* data, std::size_t bytes, std::size_t element_size);
  void write_u64_(std::uint64_t x);
  std::vector<char>& out_;
  std::unique_ptr<std::streambuf> buf_;
  std::unique_ptr<std::ostream> stream_;
  std::unique_ptr<cereal::PortableBinaryOutputArchive> archive_;
};

// Collects sections in memory, then writes the file atomically.
class CheckpointWriter {
 public:
  explicit CheckpointWriter(CheckpointKind kind);

  // Adds a section named `name` (1..31 characters of [A-Za-z0-9_.-], unique in the file) whose
  // content is written by fill(SectionWriter&). Throws std::invalid_argument for a bad name.
  void add_section(std::string_view name, const std::function<void(SectionWriter&)>& fill);

  // The whole file as bytes (what write() puts on disk).
  std::vector<std::byte> bytes() const;
  // Atomic write (see the file comment), straight from the section buffers. Throws
  // FileWriteError (atomic_file.h) naming the path and the system's reason on failure.
  void write(const std::filesystem::path& path) const;

  CheckpointKind kind() const { return kind_; }
  std::size_t num_sections() const { return sections_.size(); }

 private:
  struct Section {
    std::string name;
    std::vector<char> bytes;
  };
  std::vector<std::byte> head_() const;  // header, table and header checksum
  CheckpointKind kind_;
  std::vector<Section> sections_;
  std::set<std::string, std::less<>> names_;
};

// ---- reading -----------------------------------------------------------------------------------

// Reads one section from memory. Every length prefix is checked before anything is resized:
// against the bytes left in the section and against the caller's maximum. Errors throw
// CheckpointError "<path>: section '<name>': <what> (<expected>)".
class SectionReader {
 public:
  SectionReader(std::span<const char> bytes, std::string context);
  ~SectionReader();
  SectionReader(const SectionReader&) = delete;
  SectionReader& operator=(const SectionReader&) = delete;

  template <class T>
  void value(T& x);  // arithmetic or enum
  template <class T>
  T value() {
    T x{};
    value(x);
    return x;
  }
  // `what` names the field in error messages.
  std::string string(std::size_t max_size, std::string_view what);
  // Any length up to max_count elements.
  template <class T>
  void values(std::vector<T>& out, std::size_t max_count, std::string_view what);
  // Exactly out.size() elements, read into existing memory (no allocation).
  template <class T>
  void values_exact(std::span<T> out, std::string_view what);
  void floats(std::vector<float>& out, std::size_t max_count, std::string_view what) {
    values<float>(out, max_count, what);
  }
  // Matrix of any shape within the bounds, or (exact) of the given shape.
  void matrix(Eigen::MatrixXf& m, std::int64_t max_rows, std::int64_t max_cols,
              std::string_view what);
  void matrix_exact(Eigen::Ref<Eigen::MatrixXf> m, std::string_view what);
  void vector(Eigen::VectorXf& v, std::int64_t max_size, std::string_view what);
  void vector_exact(Eigen::Ref<Eigen::VectorXf> v, std::string_view what);

  // Reads a length prefix and checks it: <= max_count and count*element_size <= remaining().
  std::uint64_t length(std::size_t element_size, std::uint64_t max_count, std::string_view what);

  std::uint64_t remaining() const;
  const std::string& context() const { return context_; }
  // Throws CheckpointError "<context>: <what> (<expected>)".
  [[noreturn]] void fail(std::string_view what, std::string_view expected) const;

 private:
  void read_bytes_(void* data, std::size_t bytes, std::size_t element_size);
  std::uint64_t read_u64_();
  std::string context_;
  std::unique_ptr<std::streambuf> buf_;
  std::unique_ptr<std::istream> stream_;
  std::unique_ptr<cereal::PortableBinaryInputArchive> archive_;
};

// Opens and fully validates a file: size, magic, version, kind, table, no trailing bytes, every
// checksum. It reads the fixed header first, then the table, and the sections only once the
// table has been checked against the file size. Sections are then parsed on demand from the
// verified bytes in memory.
class CheckpointReader {
 public:
  CheckpointReader(const std::filesystem::path& path, CheckpointKind expected_kind);
  // The same checks on bytes already in memory; `name` stands for the path in messages.
  CheckpointReader(std::vector<std::byte> bytes, std::string name, CheckpointKind expected_kind);

  const std::string& name() const { return name_; }
  std::uint32_t format_version() const { return version_; }
  bool has_section(std::string_view section) const;
  std::vector<std::string> section_names() const;
  std::uint64_t section_size(std::string_view section) const;

  // Parses section `section` with parse(SectionReader&); requires the section to exist and to be
  // consumed exactly. Any cereal::Exception, std::bad_alloc, std::length_error or
  // std::invalid_argument thrown inside becomes a CheckpointError naming file and section.
  void read_section(std::string_view section,
                    const std::function<void(SectionReader&)>& parse) const;

  // Throws CheckpointError "<path>: <what> (<expected>)".
  [[noreturn]] void fail(std::string_view what, std::string_view expected) const;

 private:
  struct Section {
    std::string name;
    std::uint64_t offset;
    std::uint64_t size;
    std::uint64_t hash;
  };
  // load_prefix(n) makes bytes_ hold at least the file's first n bytes (n <= file_size).
  void parse_(CheckpointKind expected_kind, std::uint64_t file_size,
              const std::function<void(std::uint64_t)>& load_prefix);
  const Section& find_(std::string_view section) const;
  std::string name_;
  std::vector<std::byte> bytes_;
  std::uint32_t version_ = 0;
  std::vector<Section> sections_;
};

// Reads the kind of a checkpoint file without validating the rest (for `formation inspect`).
// Throws CheckpointError when the file is too small or its magic is wrong.
CheckpointKind peek_checkpoint_kind(const std::filesystem::path& path);

// ---- templates ---------------------------------------------------------------------------------

template <class T>
void SectionWriter::value(const T& x) {
  if constexpr (std::is_enum_v<T>) {
    const auto u = static_cast<std::underlying_type_t<T>>(x);
    value(u);
  } else {
    static_assert(std::is_arithmetic_v<T>, "SectionWriter::value: arithmetic or enum types only");
    write_bytes_(&x, sizeof(T), sizeof(T));
  }
}

template <class T>
void SectionWriter::values(std::span<const T> xs) {
  static_assert(std::is_arithmetic_v<T>, "SectionWriter::values: arithmetic types only");
  write_u64_(xs.size());
  write_bytes_(xs.data(), xs.size_bytes(), sizeof(T));
}

template <class T>
void SectionReader::value(T& x) {
  if constexpr (std::is_enum_v<T>) {
    std::underlying_type_t<T> u{};
    value(u);
    x = static_cast<T>(u);
  } else if constexpr (std::is_same_v<T, bool>) {
    std::uint8_t b = 0;
    read_bytes_(&b, 1, 1);
    if (b > 1) fail("bool value " + std::to_string(b), "0 or 1");
    x = b != 0;
  } else {
    static_assert(std::is_arithmetic_v<T>, "SectionReader::value: arithmetic or enum types only");
    read_bytes_(&x, sizeof(T), sizeof(T));
  }
}

template <class T>
void SectionReader::values(std::vector<T>& out, std::size_t max_count, std::string_view what) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>,
                "SectionReader::values: arithmetic types only");
  const std::uint64_t n = length(sizeof(T), max_count, what);
  out.resize(static_cast<std::size_t>(n));
  read_bytes_(out.data(), static_cast<std::size_t>(n) * sizeof(T), sizeof(T));
}

template <class T>
void SectionReader::values_exact(std::span<T> out, std::string_view what) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>,
                "SectionReader::values_exact: arithmetic types only");
  const std::uint64_t n = length(sizeof(T), std::numeric_limits<std::uint64_t>::max(), what);
  if (n != out.size()) {
    fail(std::string(what) + " has " + std::to_string(n) + " elements",
         "expected " + std::to_string(out.size()));
  }
  read_bytes_(out.data(), out.size_bytes(), sizeof(T));
}

}  // namespace formation
