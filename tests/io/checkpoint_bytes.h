// Reading and patching checkpoint bytes in tests, from the layout documented in
// checkpoint_file.h (recomputed here independently of the implementation).
#pragma once

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace formation::test {

inline std::uint32_t get_u32(const std::vector<std::byte>& b, std::size_t at) {
  std::uint32_t x = 0;
  for (std::size_t i = 0; i < 4; ++i) x |= static_cast<std::uint32_t>(b.at(at + i)) << (8 * i);
  return x;
}
inline std::uint64_t get_u64(const std::vector<std::byte>& b, std::size_t at) {
  std::uint64_t x = 0;
  for (std::size_t i = 0; i < 8; ++i) x |= static_cast<std::uint64_t>(b.at(at + i)) << (8 * i);
  return x;
}
inline void put_u32(std::vector<std::byte>& b, std::size_t at, std::uint32_t x) {
  if (b.size() < at + 4) throw std::out_of_range("put_u32 outside the file");
  std::byte le[4];
  for (int i = 0; i < 4; ++i) le[i] = static_cast<std::byte>((x >> (8 * i)) & 0xFFU);
  std::memcpy(b.data() + at, le, sizeof le);
}
inline void put_u64(std::vector<std::byte>& b, std::size_t at, std::uint64_t x) {
  if (b.size() < at + 8) throw std::out_of_range("put_u64 outside the file");
  std::byte le[8];
  for (int i = 0; i < 8; ++i) le[i] = static_cast<std::byte>((x >> (8 * i)) & 0xFFU);
  std::memcpy(b.data() + at, le, sizeof le);
}

inline std::size_t head_bytes(const std::vector<std::byte>& b) {
  return 24 + 56 * std::size_t{get_u32(b, 16)};
}
inline std::size_t entry_at(std::size_t i) { return 24 + 56 * i; }
inline std::uint64_t section_offset(const std::vector<std::byte>& b, std::size_t i) {
  return get_u64(b, entry_at(i) + 32);
}
inline std::uint64_t section_size(const std::vector<std::byte>& b, std::size_t i) {
  return get_u64(b, entry_at(i) + 40);
}
// Index of the section called `name` in the table; throws when absent.
inline std::size_t section_index(const std::vector<std::byte>& b, const char* name) {
  const std::size_t n = get_u32(b, 16);
  for (std::size_t i = 0; i < n; ++i) {
    if (std::strncmp(reinterpret_cast<const char*>(b.data() + entry_at(i)), name, 32) == 0)
      return i;
  }
  throw std::out_of_range(std::string("no section ") + name);
}
inline std::size_t section_count(const std::vector<std::byte>& b) { return get_u32(b, 16); }
inline std::string section_name(const std::vector<std::byte>& b, std::size_t i) {
  const char* name = reinterpret_cast<const char*>(b.data() + entry_at(i));
  return std::string(name, strnlen(name, 32));
}
// Section i's bytes (cereal's endianness flag first).
inline std::vector<std::byte> section_bytes(const std::vector<std::byte>& b, std::size_t i) {
  const auto begin = b.begin() + static_cast<std::ptrdiff_t>(section_offset(b, i));
  return {begin, begin + static_cast<std::ptrdiff_t>(section_size(b, i))};
}
inline void rehash_header(std::vector<std::byte>& b) {
  const std::size_t head = head_bytes(b);
  put_u64(b, head, XXH64(b.data(), head, 0));
}
// Recomputes section i's checksum and then the header's, as a buggy or malicious writer would.
inline void rehash_section(std::vector<std::byte>& b, std::size_t i) {
  put_u64(b, entry_at(i) + 48, XXH64(b.data() + section_offset(b, i), section_size(b, i), 0));
  rehash_header(b);
}

}  // namespace formation::test
