// The segment rasterizer of the light view on the GPU: hs::cpu::SegmentRaster::rasterize_tile
// (native/src/cpu/segment_raster.h) with one invocation per texel, over the same kernel
// (segment_raster_shared.h).
//
// One 16x16 workgroup owns one tile and one invocation owns one texel of it. The workgroup stages
// the tile's segment list in shared memory, batch by batch, and every invocation walks the
// segments in list order (ascending index, as on the CPU) and evaluates the fragment that lands on
// its own texel. Each texel is therefore written by exactly one invocation, in the CPU's order:
// no atomics, and per-texel float sums are summed in the same order as the reference.
//
// A tile program (HS_GROUP_SIDE 8, before the includes) runs one 8x8 workgroup per block of a
// tile instead: each block walks its whole tile's list, with the tile's bounds (so every span is
// the CPU's, to the bit), and evaluates its own 64 texels; it stages HS_RASTER_BATCH segments
// at a time (one per invocation).
//
// The includer defines
//   void visit(Fragment f);   called for each fragment of the invocation's texel (declared below)
// and calls rasterize_tile() from main() in uniform control flow (it contains barriers). A shader
// with several kinds of walk (a tile program) defines HS_WALK_KINDS before the includes, and
//   void visit(int walk, Fragment f);
// instead, and calls rasterize_tile_walk(walk, count) with a constant `walk`: once inlined, each
// walk keeps only its own visitor (llvmpipe would otherwise run every visitor under a mask).
#ifndef HS_TILE_RASTER_GLSL
#define HS_TILE_RASTER_GLSL

#include "pass_common.glsl"
#include "segment_raster_shared.h"

layout(std430, set = 0, binding = HS_BINDING_POINTS) readonly buffer PointsBuffer { GpuPoint points[]; };
layout(std430, set = 0, binding = HS_BINDING_SEGMENTS) readonly buffer SegmentsBuffer {
  uint segment_first_point[];
};
layout(std430, set = 0, binding = HS_BINDING_TILE_OFFSETS) readonly buffer TileOffsetsBuffer {
  uint tile_offsets[];
};
layout(std430, set = 0, binding = HS_BINDING_TILE_SEGMENTS) readonly buffer TileSegmentsBuffer {
  uint tile_segments[];
};
layout(std430, set = 0, binding = HS_BINDING_OPAQUE_DEPTH) readonly buffer OpaqueDepthBuffer {
  float opaque_depth[];
};
layout(std430, set = 0, binding = HS_BINDING_TILE_FRAGMENTS) writeonly buffer TileFragmentsBuffer {
  uint tile_fragments[];
};
layout(std430, set = 0, binding = HS_BINDING_STATUS) buffer StatusBuffer { uint pass_status[]; };

// One fragment: hs::cpu::Fragment, with the segment's first point instead of its index (the camera
// resolve reads the segment's world points; the light passes ignore it).
struct Fragment {
  uint first_point;  // the segment joins points first_point and first_point + 1
  uint texel;   // y * width + x
  float depth;  // normalised depth of the nearest point of the segment
  float b;      // optical weight -ln(1 - a)
  float a;      // opacity (coverage times strand opacity)
  float t;      // position of the nearest point along the segment, [0, 1]
  bool core;    // inside the strand's 1-texel-wide core: what a plain depth map rasterizes
};

#ifdef HS_WALK_KINDS
void visit(int walk, Fragment f);
#define HS_VISIT(walk, f) visit(walk, f)
#else
void visit(Fragment f);
#define HS_VISIT(walk, f) visit(f)
#endif

#ifndef HS_RASTER_BATCH
#define HS_RASTER_BATCH HS_SEGMENT_BATCH
#endif
shared StagedSegment s_segments[HS_RASTER_BATCH];
shared uint s_fragments;

// rasterize_segment restricted to texel (x, y): the texel gets a fragment exactly when the CPU's
// row span visits it, with the same value. Returns the fragment count (0 or 1).
uint rasterize_segment_texel(int walk, uint j, int x, int y, int tx0, int tx1) {
  if (y < s_segments[j].y_lo || y >= s_segments[j].y_hi || x < s_segments[j].x_lo || x >= s_segments[j].x_hi)
    return 0u;
  const StagedSegment s = s_segments[j];
  int x_lo, x_hi;
  if (!row_span(s, y, params.support, tx0, tx1, x_lo, x_hi) || x < x_lo || x >= x_hi) return 0u;
  FragmentSample hit;
  if (!fragment_at(s, x, y, params.support, 1.0 / params.sigma, hit)) return 0u;
  Fragment f;
  f.first_point = s.first;
  f.texel = uint(y) * uint(params.width) + uint(x);
  const bool behind_mesh = (params.flags & HS_FLAG_OPAQUE_DEPTH) != 0u && hit.depth > opaque_depth[f.texel];
  if (behind_mesh) return 0u;
  f.depth = hit.depth;
  f.a = hit.a;
  f.b = optical_weight(hit.a);
  f.t = hit.t;
  f.core = hit.core;
  HS_VISIT(walk, f);
  return 1u;
}

// Walks the workgroup's tile. Call from uniform control flow: every invocation, owner or not,
// takes part in staging the segments. `walk`: passed to visit() (HS_WALK_KINDS). `count`: write
// the fragments the workgroup's texels got to HS_BINDING_TILE_FRAGMENTS (at the workgroup's
// index: the tile, or a tile program's block). `unrolled` (a constant at each call): the segment
// loop unrolled by 8, or rolled (a back-edge per segment), which keeps a tile program's rare
// fallback walks small: llvmpipe takes about 50 s to compile five unrolled walks.
void rasterize_tile_walk(int walk, bool count, bool unrolled) {
  const uvec2 tile_xy = gl_WorkGroupID.xy / uint(HS_GROUPS_PER_TILE_SIDE);
  const uint tile = tile_xy.y * uint(params.tiles_x) + tile_xy.x;
  const int tx0 = int(tile_xy.x) * HS_TILE_SIZE, ty0 = int(tile_xy.y) * HS_TILE_SIZE;
  const int tx1 = min(tx0 + HS_TILE_SIZE, params.width), ty1 = min(ty0 + HS_TILE_SIZE, params.height);
  const ivec2 p = owned_texel();
  const bool owner = owns_texel();
  const uint begin = tile_offsets[tile], end = tile_offsets[tile + 1];
  const uint lane = gl_LocalInvocationIndex;
  if (lane == 0u) s_fragments = 0u;
  barrier();
  uint fragments = 0u;
  uint visited = 0u;  // segments walked: fewer than the tile's if the driver ended the loop early
  for (uint base = begin; base < end; base += HS_RASTER_BATCH) {
    if (lane < HS_RASTER_BATCH && base + lane < end) {
      const uint first = segment_first_point[tile_segments[base + lane]];
      s_segments[lane] = stage_segment(points[first], points[first + 1u], first, params.support, tx0, ty0, tx1, ty1);
    }
    barrier();
    const uint n = min(uint(HS_RASTER_BATCH), end - base);
    // Unrolled by 8: llvmpipe (Mesa 22) ends an invocation's loops after 65535 back-edges in all.
    // A tile program's by hand: spirv-opt leaves an [[unroll]] loop rolled in a shader with
    // several walks, and llvmpipe then pays a masked loop per segment.
#if HS_SEGMENT_UNROLL != 8
#error "tile_raster.glsl unrolls the segment loop by 8"
#endif
#define HS_WALK_SEGMENT(u)                                                    \
  if (j + u < n) {                                                            \
    ++visited;                                                                \
    fragments += rasterize_segment_texel(walk, j + u, p.x, p.y, tx0, tx1);    \
  }
    if (owner && unrolled)
      for (uint j = 0u; j < n; j += HS_SEGMENT_UNROLL) {
#ifdef HS_WALK_KINDS
        HS_WALK_SEGMENT(0u)
        HS_WALK_SEGMENT(1u)
        HS_WALK_SEGMENT(2u)
        HS_WALK_SEGMENT(3u)
        HS_WALK_SEGMENT(4u)
        HS_WALK_SEGMENT(5u)
        HS_WALK_SEGMENT(6u)
        HS_WALK_SEGMENT(7u)
#else
        [[unroll]] for (uint u = 0u; u < HS_SEGMENT_UNROLL; ++u) HS_WALK_SEGMENT(u)
#endif
      }
    if (owner && !unrolled)
      for (uint j = 0u; j < n; ++j) {
        ++visited;
        fragments += rasterize_segment_texel(walk, j, p.x, p.y, tx0, tx1);
      }
#undef HS_WALK_SEGMENT
    barrier();
  }
  if (owner && visited != end - begin) atomicAdd(pass_status[0], 1u);  // the host refuses the result
  if (count) {
    if (fragments != 0u) atomicAdd(s_fragments, fragments);
    barrier();
    if (lane == 0u) tile_fragments[gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x] = s_fragments;
  }
}

#ifndef HS_WALK_KINDS
void rasterize_tile() { rasterize_tile_walk(0, (params.flags & HS_FLAG_COUNT_FRAGMENTS) != 0u, true); }
#endif

#endif  // HS_TILE_RASTER_GLSL
