#include "core/large_blocks.h"

#include <sys/mman.h>

#include <cstdlib>
#include <deque>
#include <mutex>
#include <unordered_map>

namespace hs::large_blocks {
namespace {

constexpr size_t kHuge = size_t(2) << 20;

size_t mapped_size(size_t bytes) { return (bytes + kHuge - 1) & ~(kHuge - 1); }

struct Block {
  void* p;
  size_t size;  // mapped_size of the request that made it
};

// Never destroyed: maps may outlive static destructors at exit.
struct Cache {
  std::mutex mutex;
  std::deque<Block> free;  // oldest first
  std::unordered_map<void*, size_t> in_use;  // mapped size of every block handed out
  size_t bytes = 0;
  uint64_t reuses = 0;
};
Cache& cache() {
  static Cache* c = new Cache;
  return *c;
}

void* map_block(size_t size) {
  // Over-map by one huge page so the block can start on a 2 MiB boundary, then unmap the slack:
  // only aligned ranges get huge pages.
  void* raw = mmap(nullptr, size + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const uintptr_t begin = reinterpret_cast<uintptr_t>(raw);
  const uintptr_t aligned = (begin + kHuge - 1) & ~uintptr_t(kHuge - 1);
  if (aligned > begin) munmap(raw, aligned - begin);
  const uintptr_t end = begin + size + kHuge;
  if (end > aligned + size) munmap(reinterpret_cast<void*>(aligned + size), end - (aligned + size));
#ifdef MADV_HUGEPAGE
  madvise(reinterpret_cast<void*>(aligned), size, MADV_HUGEPAGE);  // advice: 4 KiB pages where unsupported
#endif
  return reinterpret_cast<void*>(aligned);
}

}  // namespace

void* allocate(size_t bytes) {
  if (bytes < kMinBytes) {
    void* p = std::malloc(bytes ? bytes : 1);
    if (!p) throw std::bad_alloc();
    return p;
  }
  const size_t size = mapped_size(bytes);
  Cache& c = cache();
  {
    std::lock_guard<std::mutex> lock(c.mutex);
    // The smallest cached block that holds it, if not more than twice its size.
    auto best = c.free.end();
    for (auto it = c.free.begin(); it != c.free.end(); ++it)
      if (it->size >= size && it->size <= 2 * size && (best == c.free.end() || it->size < best->size)) best = it;
    if (best != c.free.end()) {
      void* p = best->p;
      c.bytes -= best->size;
      c.in_use[p] = best->size;
      c.free.erase(best);
      ++c.reuses;
      return p;
    }
  }
  void* p = map_block(size);
  try {
    std::lock_guard<std::mutex> lock(c.mutex);
    c.in_use[p] = size;
  } catch (...) {
    munmap(p, size);
    throw std::bad_alloc();
  }
  return p;
}

void release(void* p, size_t bytes) noexcept {
  if (!p) return;
  if (bytes < kMinBytes) {
    std::free(p);
    return;
  }
  std::deque<Block> evicted;
  {
    Cache& c = cache();
    std::lock_guard<std::mutex> lock(c.mutex);
    // The mapping's own size: a reused block may be larger than the request it served.
    const auto it = c.in_use.find(p);
    const size_t size = it != c.in_use.end() ? it->second : mapped_size(bytes);
    if (it != c.in_use.end()) c.in_use.erase(it);
    try {
      c.free.push_back({p, size});
    } catch (...) {  // no memory for the bookkeeping: give the block back instead
      evicted.clear();
      munmap(p, size);
      return;
    }
    c.bytes += size;
    while (c.bytes > kCacheBytes && !c.free.empty()) {
      evicted.push_back(c.free.front());
      c.bytes -= c.free.front().size;
      c.free.pop_front();
    }
  }
  for (const Block& b : evicted) munmap(b.p, b.size);
}

size_t cached_bytes() {
  std::lock_guard<std::mutex> lock(cache().mutex);
  return cache().bytes;
}

uint64_t reuses() {
  std::lock_guard<std::mutex> lock(cache().mutex);
  return cache().reuses;
}

void trim() noexcept {
  std::deque<Block> all;
  {
    std::lock_guard<std::mutex> lock(cache().mutex);
    all.swap(cache().free);
    cache().bytes = 0;
  }
  for (const Block& b : all) munmap(b.p, b.size);
}

}  // namespace hs::large_blocks
