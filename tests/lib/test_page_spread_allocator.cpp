#include "formation/core/page_spread_allocator.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <set>
#include <vector>

namespace formation {
namespace {

std::uintptr_t address(const void* p) { return reinterpret_cast<std::uintptr_t>(p); }

TEST(PageSpreadAllocator, LargeArraysStartAtDistinctLineOffsetsOfAPage) {
  // 64 arrays of 256 KiB each (one N x B field at B = 16384): plain std::vectors of this size
  // all start at the same page offset (glibc maps them); these take all 64 line offsets.
  std::vector<SpreadVector<float>> fields;
  std::set<std::uintptr_t> line_offsets;
  for (int f = 0; f < 64; ++f) {
    fields.emplace_back(4 * 16384, static_cast<float>(f));
    const std::uintptr_t at = address(fields.back().data());
    EXPECT_EQ(at % detail::kSpreadLine, 0U) << "field " << f;
    line_offsets.insert(at % detail::kSpreadPage / detail::kSpreadLine);
  }
  EXPECT_EQ(line_offsets.size(), 64U);
  // Neighbours in allocation order are 17 lines apart: more than one 256-float chunk of a row.
  for (int f = 1; f < 64; ++f) {
    const std::uintptr_t a = address(fields[static_cast<std::size_t>(f - 1)].data()) % 4096;
    const std::uintptr_t b = address(fields[static_cast<std::size_t>(f)].data()) % 4096;
    EXPECT_EQ((b + 4096 - a) % 4096, 17U * 64U) << "field " << f;
  }
  for (int f = 0; f < 64; ++f) {  // the storage is usable to its last element
    const SpreadVector<float>& v = fields[static_cast<std::size_t>(f)];
    EXPECT_EQ(v.front(), static_cast<float>(f));
    EXPECT_EQ(v.back(), static_cast<float>(f));
  }
}

TEST(PageSpreadAllocator, SmallArraysAreLineAlignedAndVectorsBehaveAsVectors) {
  SpreadVector<std::uint8_t> small(100, 7);
  EXPECT_EQ(address(small.data()) % detail::kSpreadLine, 0U);
  SpreadVector<double> grown;
  for (int k = 0; k < 100000; ++k) grown.push_back(k);  // crosses the small/large threshold
  EXPECT_EQ(address(grown.data()) % detail::kSpreadLine, 0U);
  EXPECT_EQ(grown[99999], 99999.0);
  SpreadVector<double> copy = grown;
  EXPECT_EQ(copy, grown);
  EXPECT_NE(copy.data(), grown.data());
  copy.clear();
  copy.shrink_to_fit();
  EXPECT_EQ(copy.capacity(), 0U);
}

TEST(PageSpreadAllocator, ImpossibleSizesThrowInsteadOfWrapping) {
  PageSpreadAllocator<float> allocator;
  EXPECT_THROW((void)allocator.allocate(std::numeric_limits<std::size_t>::max() / 2),
               std::bad_array_new_length);
}

}  // namespace
}  // namespace formation
