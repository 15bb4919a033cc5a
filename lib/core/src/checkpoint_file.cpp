#include "formation/core/checkpoint_file.h"

#include "formation/core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
// Header-only xxHash: formation::core then needs no extra library at link time (deploy/).
#define XXH_INLINE_ALL
#include <xxhash.h>
#include <cereal/archives/portable_binary.hpp>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <new>
#include <system_error>

namespace formation {
namespace {

// ---- little-endian fields of the header --------------------------------------------------------

void put_u32(std::vector<std::byte>& out, std::uint32_t x) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::byte>((x >> (8 * i)) & 0xFFU));
}
void put_u64(std::vector<std::byte>& out, std::uint64_t x) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::byte>((x >> (8 * i)) & 0xFFU));
}
std::uint32_t get_u32(const std::byte* p) {
  std::uint32_t x = 0;
  for (int i = 0; i < 4; ++i) x |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return x;
}
std::uint64_t get_u64(const std::byte* p) {
  std::uint64_t x = 0;
  for (int i = 0; i < 8; ++i) x |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return x;
}

std::string hex64(std::uint64_t x) {
  char buf[19];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(x));
  return buf;
}

bool valid_name_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == '-';
}

// Printable form of untrusted bytes for messages.
std::string escaped(const std::byte* p, std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(p[i]);
    if (c >= 0x20 && c < 0x7F && c != '\\') {
      s.push_back(static_cast<char>(c));
    } else {
      char buf[5];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      s += buf;
    }
  }
  return s;
}

std::string kind_text(std::uint32_t kind) {
  switch (kind) {
    case static_cast<std::uint32_t>(CheckpointKind::actor_export):
    case static_cast<std::uint32_t>(CheckpointKind::learner_state):
      return std::string(to_string(static_cast<CheckpointKind>(kind))) + " (" +
             std::to_string(kind) + ")";
    default:
      return "unknown kind " + std::to_string(kind);
  }
}

std::string system_reason(int err) { return std::generic_category().message(err); }

}  // namespace

std::string_view to_string(CheckpointKind kind) {
  switch (kind) {
    case CheckpointKind::actor_export:
      return "actor_export";
    case CheckpointKind::learner_state:
      return "learner_state";
  }
  return "unknown";
}

// ---- CheckpointWriter --------------------------------------------------------------------------

CheckpointWriter::CheckpointWriter(CheckpointKind kind) : kind_(kind) {}

void CheckpointWriter::add_section(std::string_view name,
                                   const std::function<void(SectionWriter&)>& fill) {
  if (name.empty() || name.size() > checkpoint_section_name_max ||
      !std::all_of(name.begin(), name.end(), valid_name_char)) {
    throw std::invalid_argument("checkpoint: section name '" + std::string(name) +
                                "' is invalid (1..31 characters of A-Z a-z 0-9 _ . -)");
  }
  if (!names_.insert(std::string(name)).second) {
    throw std::invalid_argument("checkpoint: section name '" + std::string(name) +
                                "' is used twice (section names are unique)");
  }
  if (sections_.size() >= max_checkpoint_sections) {
    throw std::invalid_argument("checkpoint: more than " + std::to_string(max_checkpoint_sections) +
                                " sections");
  }
  Section section{std::string(name), {}};
  {
    SectionWriter writer(section.bytes);
    fill(writer);
  }
  sections_.push_back(std::move(section));
}

std::vector<std::byte> CheckpointWriter::head_() const {
  const std::size_t n = sections_.size();
  std::vector<std::byte> out;
  out.reserve(checkpoint_header_bytes + n * checkpoint_table_entry_bytes + 8);
  for (char c : checkpoint_magic) out.push_back(static_cast<std::byte>(c));
  put_u32(out, checkpoint_format_version);
  put_u32(out, static_cast<std::uint32_t>(kind_));
  put_u32(out, static_cast<std::uint32_t>(n));
  put_u32(out, 0);
  std::uint64_t offset = checkpoint_header_bytes + n * checkpoint_table_entry_bytes + 8;
  for (const Section& s : sections_) {
    char name[32] = {};
    std::memcpy(name, s.name.data(), s.name.size());
    for (char c : name) out.push_back(static_cast<std::byte>(c));
    put_u64(out, offset);
    put_u64(out, s.bytes.size());
    put_u64(out, XXH64(s.bytes.data(), s.bytes.size(), 0));
    offset += s.bytes.size();
  }
  put_u64(out, XXH64(out.data(), out.size(), 0));
  return out;
}

std::vector<std::byte> CheckpointWriter::bytes() const {
  std::vector<std::byte> out = head_();
  std::size_t total = out.size();
  for (const Section& s : sections_) total += s.bytes.size();
  out.reserve(total);
  for (const Section& s : sections_) {
    const auto* p = reinterpret_cast<const std::byte*>(s.bytes.data());
    out.insert(out.end(), p, p + s.bytes.size());
  }
  return out;
}

void CheckpointWriter::write(const std::filesystem::path& path) const {
  // Header and table, then every section straight from its buffer: no copy of the payload.
  const std::vector<std::byte> head = head_();
  std::vector<std::span<const std::byte>> pieces;
  pieces.reserve(sections_.size() + 1);
  pieces.emplace_back(head);
  for (const Section& s : sections_) {
    pieces.emplace_back(reinterpret_cast<const std::byte*>(s.bytes.data()), s.bytes.size());
  }
  write_pieces_atomically(path, pieces);
}

// ---- CheckpointReader --------------------------------------------------------------------------

namespace {
// An open checkpoint file; reads grow a byte vector on demand, so nothing is allocated beyond
// what the already validated header and table say the file holds.
class InputFile {
 public:
  explicit InputFile(const std::filesystem::path& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) {
      const int err = errno;
      throw CheckpointError(path.string() + ": cannot open checkpoint: " + system_reason(err) +
                            " (a readable checkpoint file)");
    }
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw CheckpointError(path.string() + ": not a regular file (a checkpoint file)");
    }
    size_ = static_cast<std::uint64_t>(st.st_size);
  }
  ~InputFile() { ::close(fd_); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  std::uint64_t size() const { return size_; }

  // Extends `bytes` (the file's first bytes.size() bytes) to the first n bytes; n <= size().
  void read_to(std::vector<std::byte>& bytes, std::uint64_t n) const {
    std::size_t done = bytes.size();
    if (done >= n) return;
    try {
      bytes.resize(static_cast<std::size_t>(n));
    } catch (const std::bad_alloc&) {
      throw CheckpointError(path_.string() + ": a checkpoint of " + std::to_string(n) +
                            " bytes does not fit in memory (less than the free memory)");
    }
    while (done < bytes.size()) {
      const ssize_t r =
          ::pread(fd_, bytes.data() + done, bytes.size() - done, static_cast<off_t>(done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        const int err = r < 0 ? errno : 0;
        throw CheckpointError(path_.string() + ": read failed after " + std::to_string(done) +
                              " bytes: " + (r < 0 ? system_reason(err) : "the file shrank") + " (" +
                              std::to_string(size_) + " bytes)");
      }
      done += static_cast<std::size_t>(r);
    }
  }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};
}  // namespace

CheckpointReader::CheckpointReader(const std::filesystem::path& path, CheckpointKind expected_kind)
    : name_(path.string()) {
  const InputFile file(path);
  parse_(expected_kind, file.size(), [&](std::uint64_t n) { file.read_to(bytes_, n); });
}

CheckpointReader::CheckpointReader(std::vector<std::byte> bytes, std::string name,
                                   CheckpointKind expected_kind)
    : name_(std::move(name)), bytes_(std::move(bytes)) {
  parse_(expected_kind, bytes_.size(), [](std::uint64_t) {});
}

void CheckpointReader::fail(std::string_view what, std::string_view expected) const {
  throw CheckpointError(name_ + ": " + std::string(what) + " (" + std::string(expected) + ")");
}

// Checks in the order of the file, reading only what the checks so far allow: the fixed header,
// then the table (at most 65536 entries), then the sections the table describes.
void CheckpointReader::parse_(CheckpointKind expected_kind, std::uint64_t file_size,
                              const std::function<void(std::uint64_t)>& load_prefix) {
  constexpr std::uint64_t min_size = checkpoint_header_bytes + 8;
  if (file_size < min_size) {
    fail("file is " + std::to_string(file_size) + " bytes, too small for a checkpoint header",
         "at least " + std::to_string(min_size) + " bytes");
  }
  load_prefix(checkpoint_header_bytes);
  const std::byte* p = bytes_.data();
  if (std::memcmp(p, checkpoint_magic, sizeof checkpoint_magic) != 0) {
    fail("not a formation checkpoint: magic is \"" + escaped(p, 8) + "\"", "expected \"FORMCKPT\"");
  }
  version_ = get_u32(p + 8);
  if (version_ < checkpoint_min_format_version || version_ > checkpoint_max_format_version) {
    fail("format version " + std::to_string(version_) + " is not supported",
         "this build reads versions " + std::to_string(checkpoint_min_format_version) + ".." +
             std::to_string(checkpoint_max_format_version));
  }
  const std::uint32_t kind = get_u32(p + 12);
  if (kind != static_cast<std::uint32_t>(expected_kind)) {
    fail("checkpoint kind is " + kind_text(kind),
         "expected " + kind_text(static_cast<std::uint32_t>(expected_kind)));
  }
  const std::uint32_t count = get_u32(p + 16);
  if (count > max_checkpoint_sections) {
    fail("section count " + std::to_string(count) + " is too large",
         "at most " + std::to_string(max_checkpoint_sections));
  }
  const std::uint64_t head =
      checkpoint_header_bytes + std::uint64_t{count} * checkpoint_table_entry_bytes;
  if (head + 8 > file_size) {
    fail("section table of " + std::to_string(count) + " entries needs " +
             std::to_string(head + 8) + " bytes but the file has " + std::to_string(file_size),
         "truncated or corrupted file");
  }
  const std::uint32_t reserved = get_u32(p + 20);
  if (reserved != 0) fail("reserved header field is " + std::to_string(reserved), "expected 0");
  load_prefix(head + 8);
  p = bytes_.data();
  const std::uint64_t stored_head_hash = get_u64(p + head);
  const std::uint64_t head_hash = XXH64(p, head, 0);
  if (head_hash != stored_head_hash) {
    fail("header checksum mismatch: computed " + hex64(head_hash) + ", stored " +
             hex64(stored_head_hash),
         "header and section table unmodified");
  }
  std::uint64_t expected_offset = head + 8;
  sections_.reserve(count);
  std::set<std::string, std::less<>> seen;
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::byte* e =
        p + checkpoint_header_bytes + std::uint64_t{i} * checkpoint_table_entry_bytes;
    std::size_t len = 0;
    while (len < 32 && e[len] != std::byte{0}) ++len;
    const std::string entry = "section table entry " + std::to_string(i);
    if (len == 0 || len > checkpoint_section_name_max) {
      fail(entry + " has a name of " + std::to_string(len) + " characters", "1..31 characters");
    }
    for (std::size_t k = len; k < 32; ++k) {
      if (e[k] != std::byte{0}) fail(entry + " has garbage after its name", "zero padding");
    }
    std::string name(reinterpret_cast<const char*>(e), len);
    if (!std::all_of(name.begin(), name.end(), valid_name_char)) {
      fail(entry + " has the name \"" + escaped(e, len) + "\"", "characters A-Z a-z 0-9 _ . -");
    }
    const std::uint64_t offset = get_u64(e + 32);
    const std::uint64_t size = get_u64(e + 40);
    const std::uint64_t hash = get_u64(e + 48);
    if (offset != expected_offset) {
      fail("section '" + name + "' starts at byte " + std::to_string(offset),
           "expected " + std::to_string(expected_offset) + ": sections are contiguous");
    }
    if (size > file_size - offset) {
      fail("section '" + name + "' of " + std::to_string(size) + " bytes at offset " +
               std::to_string(offset) + " extends beyond the end of the " +
               std::to_string(file_size) + "-byte file",
           "at most " + std::to_string(file_size - offset) + " bytes");
    }
    if (!seen.insert(name).second) {
      fail("section '" + name + "' appears twice", "unique section names");
    }
    sections_.push_back({std::move(name), offset, size, hash});
    expected_offset = offset + size;
  }
  if (expected_offset != file_size) {
    fail(std::to_string(file_size - expected_offset) + " trailing bytes after the last section",
         "file ends at byte " + std::to_string(expected_offset));
  }
  load_prefix(file_size);
  p = bytes_.data();
  for (const Section& s : sections_) {
    const std::uint64_t actual = XXH64(p + s.offset, s.size, 0);
    if (actual != s.hash) {
      fail("section '" + s.name + "' checksum mismatch: computed " + hex64(actual) + ", stored " +
               hex64(s.hash),
           "section content unmodified");
    }
  }
}

bool CheckpointReader::has_section(std::string_view section) const {
  return std::any_of(sections_.begin(), sections_.end(),
                     [&](const Section& s) { return s.name == section; });
}

std::vector<std::string> CheckpointReader::section_names() const {
  std::vector<std::string> names;
  names.reserve(sections_.size());
  for (const Section& s : sections_) names.push_back(s.name);
  return names;
}

const CheckpointReader::Section& CheckpointReader::find_(std::string_view section) const {
  for (const Section& s : sections_) {
    if (s.name == section) return s;
  }
  std::string present;
  for (const Section& s : sections_) {
    if (present.size() > 200) {
      present += ", ...";
      break;
    }
    present += (present.empty() ? "" : ", ") + s.name;
  }
  fail("section '" + std::string(section) + "' is missing",
       present.empty() ? std::string("the file has no sections") : "sections present: " + present);
}

std::uint64_t CheckpointReader::section_size(std::string_view section) const {
  return find_(section).size;
}

void CheckpointReader::read_section(std::string_view section,
                                    const std::function<void(SectionReader&)>& parse) const {
  const Section& s = find_(section);
  const std::string context = name_ + ": section '" + s.name + "'";
  const std::span<const char> bytes(reinterpret_cast<const char*>(bytes_.data() + s.offset),
                                    static_cast<std::size_t>(s.size));
  try {
    SectionReader reader(bytes, context);
    parse(reader);
    if (reader.remaining() != 0) {
      reader.fail(std::to_string(reader.remaining()) + " unread bytes at the end",
                  "the section is consumed exactly");
    }
  } catch (const CheckpointError&) {
    throw;
  } catch (const cereal::Exception& e) {
    throw CheckpointError(context + ": " + e.what() + " (a well-formed section)");
  } catch (const std::bad_alloc&) {
    throw CheckpointError(context + ": out of memory while parsing (sizes within the file)");
  } catch (const std::length_error& e) {
    throw CheckpointError(context + ": " + e.what() + " (sizes within the file)");
  } catch (const std::invalid_argument& e) {
    throw CheckpointError(context + ": " + e.what() + " (valid content)");
  }
}

CheckpointKind peek_checkpoint_kind(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError(path.string() + ": cannot open checkpoint (a readable file)");
  char head[16] = {};
  in.read(head, sizeof head);
  if (in.gcount() != sizeof head) {
    throw CheckpointError(path.string() + ": file is too small for a checkpoint header (at least " +
                          std::to_string(checkpoint_header_bytes + 8) + " bytes)");
  }
  if (std::memcmp(head, checkpoint_magic, sizeof checkpoint_magic) != 0) {
    throw CheckpointError(path.string() +
                          ": not a formation checkpoint: bad magic (expected \"FORMCKPT\")");
  }
  std::uint32_t kind = 0;
  for (int i = 0; i < 4; ++i) {
    kind |= static_cast<std::uint32_t>(static_cast<unsigned char>(head[12 + i])) << (8 * i);
  }
  if (kind != 1 && kind != 2) {
    throw CheckpointError(path.string() + ": " + kind_text(kind) +
                          " (actor_export (1) or learner_state (2))");
  }
  return static_cast<CheckpointKind>(kind);
}

}  // namespace formation
