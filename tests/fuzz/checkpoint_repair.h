// Fuzz inputs for the checkpoint readers. A mutated checkpoint almost never gets past the
// framing's checksums, so a target runs each input twice: as it is (the framing's checks) and
// repaired (what the section parsers behind the checks see): the sections made contiguous in
// table order, the last one taking the rest of the file, and every checksum recomputed. The
// layout is the one formation/core/checkpoint_file.h documents, rewritten here on purpose
// rather than taken from the implementation under test.
#pragma once

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace formation::fuzz {

inline std::uint64_t read_le(const std::byte* p, int bytes) {
  std::uint64_t x = 0;
  for (int i = 0; i < bytes; ++i) x |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return x;
}

inline void write_le(std::byte* p, std::uint64_t x, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<std::byte>((x >> (8 * i)) & 0xFFU);
}

// The input as bytes, unchanged.
inline std::vector<std::byte> as_bytes(const std::uint8_t* data, std::size_t size) {
  const auto* p = reinterpret_cast<const std::byte*>(data);
  return {p, p + size};
}

// The input with offsets, sizes and checksums made consistent; unchanged when its header or
// section table does not fit in it.
inline std::vector<std::byte> repaired_checkpoint(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t header = 24, entry = 56;
  std::vector<std::byte> b = as_bytes(data, size);
  if (b.size() < header + 8) return b;
  const std::uint64_t count = read_le(b.data() + 16, 4);
  const std::uint64_t head = header + count * entry;
  if (head + 8 > b.size()) return b;
  std::uint64_t offset = head + 8;
  for (std::uint64_t i = 0; i < count; ++i) {
    std::byte* e = b.data() + header + i * entry;
    const std::uint64_t left = b.size() - offset;
    const std::uint64_t stored = read_le(e + 40, 8);
    const std::uint64_t length = i + 1 == count ? left : std::min(stored, left);
    write_le(e + 32, offset, 8);
    write_le(e + 40, length, 8);
    write_le(e + 48, XXH64(b.data() + offset, length, 0), 8);
    offset += length;
  }
  write_le(b.data() + head, XXH64(b.data(), head, 0), 8);
  return b;
}

}  // namespace formation::fuzz
