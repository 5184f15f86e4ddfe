// core/large_blocks: large arrays are kept for reuse after they are freed, by their mapped size.
#include <gtest/gtest.h>

#include <cstring>

#include "core/large_blocks.h"

namespace {

namespace lb = hs::large_blocks;

TEST(LargeBlocks, FreedBlocksAreReusedForRequestsOfAboutTheirSize) {
  lb::trim();
  const size_t mib = size_t(1) << 20;
  void* a = lb::allocate(48 * mib);
  std::memset(a, 1, 48 * mib);  // usable over its whole length
  lb::release(a, 48 * mib);
  EXPECT_GE(lb::cached_bytes(), 48 * mib);
  const uint64_t reuses = lb::reuses();
  void* b = lb::allocate(40 * mib);  // fits the cached 48 MiB block (not more than twice its size)
  EXPECT_EQ(b, a);
  EXPECT_EQ(lb::reuses(), reuses + 1);
  EXPECT_EQ(lb::cached_bytes(), 0u);
  // Released with the smaller request's size, the block is still cached as its mapped 48 MiB.
  lb::release(b, 40 * mib);
  EXPECT_EQ(lb::cached_bytes(), 48 * mib);
  void* c = lb::allocate(47 * mib);
  EXPECT_EQ(c, a);
  lb::release(c, 47 * mib);
  // A request less than half the cached block's size gets a block of its own.
  void* d = lb::allocate(8 * mib);
  EXPECT_NE(d, a);
  lb::release(d, 8 * mib);
  lb::trim();
  EXPECT_EQ(lb::cached_bytes(), 0u);
}

TEST(LargeBlocks, SmallBlocksAndVectorsWork) {
  void* p = lb::allocate(100);
  ASSERT_NE(p, nullptr);
  lb::release(p, 100);
  hs::LargeVector<float> v(size_t(3) << 20, 2.0f);  // 12 MiB: a large block
  EXPECT_EQ(v.front(), 2.0f);
  EXPECT_EQ(v.back(), 2.0f);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(v.data()) % (size_t(2) << 20), 0u) << "huge-page aligned";
}

}  // namespace
