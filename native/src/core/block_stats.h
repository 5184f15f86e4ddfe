// What a device tile program (shaders/dc_tiles.comp) did with its 8x8 blocks: where each kept its
// fragment lists, and how much of the spill buffer they took. Zero for builds without one (the CPU,
// a dispatch per pass). BuildStats::block_stats.
#pragma once

#include <cstdint>

namespace hs {

struct BlockStats {
  uint64_t peak_fragments = 0;    // the fullest block's fragments
  uint64_t shared_blocks = 0;     // blocks whose lists fit shared memory
  uint64_t spilled_blocks = 0;    // blocks whose lists went to the spill buffer
  uint64_t rewalked_blocks = 0;   // blocks that re-walked the segments per pass (no room left)
  uint64_t spill_bytes = 0;       // of the spill buffer, what the spilled blocks' lists took
  uint64_t spill_capacity_bytes = 0;  // what the build could use of it (bounded by memory_limit_mb)
  uint64_t spill_wanted_bytes = 0;    // what every block that did not fit shared memory asked for
};

}  // namespace hs
