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
// A section is one cereal PortableBinary archive (it starts with cereal's endianness byte),
// written through SectionWriter and read through SectionReader (checkpoint_section.h), whose
// every length prefix is checked against the bytes left in the section (and a caller-given
// maximum) before anything is allocated; a section must be consumed exactly.
//
// Files are byte-identical for the same content: no timestamps, no padding with garbage.
//
// Writes are atomic (atomic_file.h): the file is built in memory and replaces `<path>` through a
// temporary in the same directory. A reader sees the old file or the new one, never half; a
// failed write removes its temporary file and leaves the old file untouched.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/checkpoint_section.h"

namespace formation {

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

}  // namespace formation
