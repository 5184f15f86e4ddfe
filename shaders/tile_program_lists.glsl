// The fragment lists of a tile program (dc_tiles.comp, dcplus_tiles.comp), written once for both:
// one 8x8 workgroup per block of a 16x16 tile, whose walk 1 counts each texel's fragments; the
// counts' prefix sum places each texel's list; the block keeps its lists in shared memory when
// its fragments fit HS_BLOCK_FRAGMENTS (and params.block_fragments, a test's lower budget), else
// in a region of the spill buffer (HS_BINDING_SPILL) that it reserves with a compare-and-swap on
// a cursor, while the buffer has room; else (the fallback) each later pass re-walks the segments.
// Walk 2 fills the lists in segment order, so every sweep sees a texel's fragments in the CPU's
// order. Which blocks get the spill buffer's room depends on the order blocks reach the cursor;
// the maps do not. HS_BINDING_STATUS counts the blocks of each kind (HS_STATUS_*).
//
// The includer defines HS_WALK_KINDS, HS_GROUP_SIDE HS_BLOCK_SIDE and HS_RASTER_BATCH
// HS_BLOCK_BATCH, includes tile_raster.glsl, then this, and defines the per-fragment steps
//   void add_range(float depth, float b);               walk 1's (WALK_RANGE)
//   void add_fragment(int walk, float depth, float b);  a later pass's (its own WALK_* from 2, a
//                                                       constant at each call)
// Its main() leaves at once where block_past_raster(), sets walk 1's state, calls build_lists()
// from uniform control flow, then runs each later pass as sweep_lists(walk, lists), also from
// uniform control flow (a re-walking block walks, with barriers).
#ifndef HS_TILE_PROGRAM_LISTS_GLSL
#define HS_TILE_PROGRAM_LISTS_GLSL

#ifndef HS_BLOCK_FRAGMENTS
#error "HS_BLOCK_FRAGMENTS: the shared fragment lists' capacity (CMake sets it per permutation)"
#endif

// The spilled blocks' lists, (depth, b) per fragment: each invocation reads back only what it wrote.
layout(std430, set = 0, binding = HS_BINDING_SPILL) buffer SpillBuffer { vec2 spill[]; };

// The block's fragments, texel by texel (CSR by s_offset), in segment order within a texel.
shared float s_depth[HS_BLOCK_FRAGMENTS];
shared float s_b[HS_BLOCK_FRAGMENTS];
shared uint s_offset[HS_GROUP_INVOCATIONS + 1];
// Where the block keeps its lists (BLOCK_*), and a spilled block's first fragment in the spill buffer.
shared uint s_block_kind, s_spill_base;
#define BLOCK_SHARED 0u
#define BLOCK_SPILLED 1u
#define BLOCK_REWALKED 2u

// The walks visit() knows itself; the includer's number from 2.
#define WALK_RANGE 0
#define WALK_FILL 1

void add_range(float depth, float b);
void add_fragment(int walk, float depth, float b);

uint g_count;  // walk 1: the texel's fragments; walk 2: the next free entry of its list
bool g_spilled;  // the lists are in the spill buffer, from g_spill_base
uint g_spill_base;

// The invocation's list, [begin, end) of the block's, and where the block keeps it (BLOCK_*: the
// same for the whole workgroup, so the passes stay uniform).
struct BlockLists {
  uint begin, end;
  uint kind;
  bool owner;
};

void visit(int walk, Fragment f) {
  if (walk == WALK_RANGE) {
    add_range(f.depth, f.b);
    ++g_count;
  } else if (walk == WALK_FILL) {
    if (g_spilled) {
      spill[g_spill_base + g_count] = vec2(f.depth, f.b);
    } else {
      s_depth[g_count] = f.depth;
      s_b[g_count] = f.b;
    }
    ++g_count;
  } else {
    add_fragment(walk, f.depth, f.b);
  }
}

// Blocks past the raster's edge (a partial tile's) own no texel: the whole workgroup leaves,
// counting no fragment.
bool block_past_raster() {
  const bool past =
      int(gl_WorkGroupID.x) * HS_GROUP_SIDE >= params.width || int(gl_WorkGroupID.y) * HS_GROUP_SIDE >= params.height;
  if (past && gl_LocalInvocationIndex == 0u && (params.flags & HS_FLAG_COUNT_FRAGMENTS) != 0u)
    tile_fragments[gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x] = 0u;
  return past;
}

// Where a block of `total` fragments keeps its lists (BLOCK_*), and a spilled block's `base`.
// Called by one invocation of the block.
uint block_kind(uint total, out uint base) {
  const uint budget = params.block_fragments != 0u ? min(params.block_fragments, uint(HS_BLOCK_FRAGMENTS))
                                                   : uint(HS_BLOCK_FRAGMENTS);
  uint kind = BLOCK_SHARED;
  base = 0u;
  if (total > budget) {
    // Reserve [base, base + total) of the spill buffer if it has room after the blocks before.
    // A compare-and-swap, not an add: a block that does not fit leaves the cursor as it was
    // (so a smaller one after it may still fit), and the cursor never passes the capacity.
    atomicAdd(pass_status[HS_STATUS_SPILL_WANTED], total);
    kind = BLOCK_REWALKED;
    const uint capacity = params.spill_capacity;
    uint seen = 0u;  // the cursor as last read: a failed swap returns its current value
    for (uint tries = 0u; tries < uint(HS_SPILL_TRIES) && kind == BLOCK_REWALKED; ++tries) {
      if (seen > capacity || total > capacity - seen) break;
      const uint was = atomicCompSwap(pass_status[HS_STATUS_SPILL_CURSOR], seen, seen + total);
      if (was == seen) {
        kind = BLOCK_SPILLED, base = seen;
      } else {
        seen = was;
      }
    }
  }
  return kind;
}

// Walk 1 (add_range per fragment, counting each texel's), the lists' offsets and place, then walk
// 2, which fills them (unless the block re-walks).
BlockLists build_lists() {
  const uint lane = gl_LocalInvocationIndex;
  g_count = 0u;
  rasterize_tile_walk(WALK_RANGE, (params.flags & HS_FLAG_COUNT_FRAGMENTS) != 0u, true);
  s_offset[lane + 1u] = g_count;
  barrier();
  if (lane == 0u) {
    s_offset[0] = 0u;
    for (uint i = 1u; i <= uint(HS_GROUP_INVOCATIONS); ++i) s_offset[i] += s_offset[i - 1u];
    const uint total = s_offset[HS_GROUP_INVOCATIONS];
    atomicMax(pass_status[HS_STATUS_BLOCK_PEAK], total);
    uint base;
    const uint kind = block_kind(total, base);
    atomicAdd(pass_status[kind == BLOCK_SHARED    ? HS_STATUS_BLOCKS_SHARED
                          : kind == BLOCK_SPILLED ? HS_STATUS_BLOCKS_SPILLED
                                                  : HS_STATUS_BLOCKS_REWALKED],
              1u);
    s_block_kind = kind;
    s_spill_base = base;
  }
  barrier();
  BlockLists lists;
  lists.begin = s_offset[lane], lists.end = s_offset[lane + 1u];
  lists.kind = s_block_kind;
  lists.owner = owns_texel();
  g_spilled = lists.kind == BLOCK_SPILLED;
  g_spill_base = s_spill_base;
  if (lists.kind != BLOCK_REWALKED) {
    g_count = lists.begin;
    rasterize_tile_walk(WALK_FILL, false, true);  // an invocation reads only its own list: no barrier needed after
  }
  return lists;
}

// One sweep over the invocation's own list, in shared memory or (`spilled`, a constant at each
// call: each call keeps one kind of load) in the spill buffer; counts its iterations so that a
// driver ending the loop early is refused like a cut walk.
void sweep_list(int walk, BlockLists lists, bool spilled) {
  uint swept = 0u;
  for (uint j = lists.begin; j < lists.end; ++j) {
    ++swept;
    float d, b;
    if (spilled) {
      const vec2 f = spill[g_spill_base + j];
      d = f.x, b = f.y;
    } else {
      d = s_depth[j], b = s_b[j];
    }
    add_fragment(walk, d, b);
  }
  if (lists.owner && swept != lists.end - lists.begin) atomicAdd(pass_status[HS_STATUS_LOOPS_CUT], 1u);
}

// One later pass (add_fragment(walk, ...) per fragment, `walk` a constant at each call): a sweep
// over the lists, or a re-walking block's fallback walk (rolled: the rare fallback walks stay
// small to compile).
void sweep_lists(int walk, BlockLists lists) {
  if (lists.kind == BLOCK_SHARED) {
    sweep_list(walk, lists, false);
  } else if (lists.kind == BLOCK_SPILLED) {
    sweep_list(walk, lists, true);
  } else {
    rasterize_tile_walk(walk, false, false);
  }
}

#endif  // HS_TILE_PROGRAM_LISTS_GLSL
