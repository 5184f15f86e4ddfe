// Storage for the large arrays a frame allocates again and again (visibility maps, per-pixel
// sums), kept from one use to the next. On the machines measured, the first touch of a fresh
// 4 KiB page costs 3-6 ms per MiB: a 48 MB map paid 160-300 ms before any work. Blocks of 1 MiB
// and more are therefore mapped with transparent huge pages advised (10 ms for the same map) and,
// when freed, kept in a process-wide cache of at most kCacheBytes for the next block of about
// their size, so steady-state frames touch no fresh pages at all. Smaller blocks go to malloc.
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

namespace hs {

namespace large_blocks {
inline constexpr size_t kMinBytes = size_t(1) << 20;   // below this: plain malloc
inline constexpr size_t kCacheBytes = size_t(1) << 30;  // freed blocks kept for reuse, at most
// Throws std::bad_alloc when the system has no memory left.
void* allocate(size_t bytes);
void release(void* p, size_t bytes) noexcept;
// Bytes held in the cache now (not in use), and blocks handed out from it so far (the tests).
size_t cached_bytes();
uint64_t reuses();
// Returns every cached block to the system.
void trim() noexcept;
}  // namespace large_blocks

template <class T>
struct LargeBlockAllocator {
  using value_type = T;
  LargeBlockAllocator() = default;
  template <class U>
  LargeBlockAllocator(const LargeBlockAllocator<U>&) {}
  T* allocate(size_t n) {
    if (n > size_t(-1) / sizeof(T)) throw std::bad_alloc();
    return static_cast<T*>(large_blocks::allocate(n * sizeof(T)));
  }
  void deallocate(T* p, size_t n) noexcept { large_blocks::release(p, n * sizeof(T)); }
  template <class U>
  bool operator==(const LargeBlockAllocator<U>&) const { return true; }
  template <class U>
  bool operator!=(const LargeBlockAllocator<U>&) const { return false; }
};

template <class T>
using LargeVector = std::vector<T, LargeBlockAllocator<T>>;

}  // namespace hs
