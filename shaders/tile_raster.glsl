// The segment rasterizer of the light view on the GPU: GLSL mirror of
// hs::cpu::SegmentRaster::rasterize_tile / rasterize_segment (native/src/cpu/segment_raster.h).
//
// One 16x16 workgroup owns one tile and one invocation owns one texel of it. The workgroup stages
// the tile's segment list in shared memory, batch by batch, and every invocation walks the
// segments in list order (ascending index, as on the CPU) and evaluates the fragment that lands on
// its own texel. Each texel is therefore written by exactly one invocation, in the CPU's order:
// no atomics, and per-texel float sums are summed in the same order as the reference.
//
// The includer defines
//   void visit(Fragment f);   called for each fragment of the invocation's texel (declared below)
// and calls rasterize_tile() from main() in uniform control flow (it contains barriers).
#ifndef HS_TILE_RASTER_GLSL
#define HS_TILE_RASTER_GLSL

#include "pass_common.glsl"
#include "texel_math.glsl"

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

const float kMinFragmentOpacity = 1e-6;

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

void visit(Fragment f);

int clip_to(float v, int lo, int hi) { return int(min(max(v, float(lo)), float(hi))); }

// A segment as the workgroup stages it: its points, the per-segment quantities of
// rasterize_segment (computed once by the staging invocation, with the same expressions, so every
// invocation sees the values it would have computed itself) and the texels it can reach in this
// tile: rows [y_lo, y_hi) exactly as the CPU clips them, and a column range that contains every
// row span (the ribbon's bounding box plus a texel), so most invocations reject a segment with
// four integer compares.
struct StagedSegment {
  GpuPoint p0, p1;
  uint first;  // index of p0
  float len, ux, uy, reach;
  int y_lo, y_hi, x_lo, x_hi;  // empty (y_lo = y_hi) for segments seen end-on
};

shared StagedSegment s_segments[HS_SEGMENT_BATCH];
shared uint s_fragments;

StagedSegment stage_segment(GpuPoint p0, GpuPoint p1, int tx0, int ty0, int tx1, int ty1) {
  StagedSegment s;
  s.first = 0u;
  s.p0 = p0;
  s.p1 = p1;
  s.y_lo = 0, s.y_hi = 0, s.x_lo = 0, s.x_hi = 0;
  s.len = 0.0, s.ux = 0.0, s.uy = 0.0, s.reach = 0.0;
  precise float ex = p1.x - p0.x, ey = p1.y - p0.y;
  precise float len2 = ex * ex + ey * ey;
  if (!(len2 > 1e-12)) return s;  // seen end-on or zero length: no projected area along the light
  precise float len = sqrt(len2);
  precise float ux = ex / len, uy = ey / len;
  precise float max_half_width = 0.5 * max(p0.width, p1.width);
  precise float reach = max_half_width + params.support;
  precise float reach_y = params.support * abs(uy) + reach * abs(ux);
  s.len = len, s.ux = ux, s.uy = uy, s.reach = reach;
  s.y_lo = clip_to(floor(min(p0.y, p1.y) - reach_y), ty0, ty1);
  s.y_hi = clip_to(ceil(max(p0.y, p1.y) + reach_y), ty0, ty1);
  const float reach_x = params.support * abs(ux) + reach * abs(uy);
  s.x_lo = clip_to(floor(min(p0.x, p1.x) - reach_x) - 1.0, tx0, tx1);
  s.x_hi = clip_to(ceil(max(p0.x, p1.x) + reach_x) + 1.0, tx0, tx1);
  return s;
}

// rasterize_segment restricted to texel (x, y): the same spans, tests and arithmetic, so the
// texel gets a fragment exactly when the CPU's row span visits it (up to the last bit of a
// division: see tests/native/test_vulkan_parity.cpp). Returns the fragment count (0 or 1).
uint rasterize_segment_texel(uint j, int x, int y, int tx0, int tx1) {
  if (y < s_segments[j].y_lo || y >= s_segments[j].y_hi || x < s_segments[j].x_lo || x >= s_segments[j].x_hi)
    return 0u;
  const GpuPoint p0 = s_segments[j].p0, p1 = s_segments[j].p1;
  const float len = s_segments[j].len, ux = s_segments[j].ux, uy = s_segments[j].uy;
  const float reach = s_segments[j].reach;
  const float support = params.support;
  precise float inv_sigma = 1.0 / params.sigma;
  precise float cy = float(y) + 0.5 - p0.y;
  precise float lo = float(tx0) + 0.5 - p0.x, hi = float(tx1) - 0.5 - p0.x;  // texel centres, relative to p0
  // across = cx * uy - cy * ux in [-reach, reach]
  if (abs(uy) > 1e-6) {
    precise float a = (cy * ux - reach) / uy, b = (cy * ux + reach) / uy;
    lo = max(lo, min(a, b)), hi = min(hi, max(a, b));
  } else if (abs(cy) > reach) {
    return 0u;
  }
  // along = cx * ux + cy * uy in [-support, len + support]
  if (abs(ux) > 1e-6) {
    precise float a = (-support - cy * uy) / ux, b = (len + support - cy * uy) / ux;
    lo = max(lo, min(a, b)), hi = min(hi, max(a, b));
  }
  if (lo > hi) return 0u;
  const int x_lo = clip_to(ceil(lo + p0.x - 0.5), tx0, tx1);
  const int x_hi = clip_to(floor(hi + p0.x - 0.5) + 1.0, tx0, tx1);
  if (x < x_lo || x >= x_hi) return 0u;
  precise float cx = float(x) + 0.5 - p0.x;
  precise float along = cx * ux + cy * uy;  // texels from p0 along the segment
  precise float across = abs(cx * uy - cy * ux);
  if (along < -support || along > len + support || across > reach) return 0u;  // float edge cases
  precise float t = min(max(along / len, 0.0), 1.0);
  precise float half_width = 0.5 * (p0.width + t * (p1.width - p0.width));
  precise float opacity = p0.opacity + t * (p1.opacity - p0.opacity);
  // Box (strand width) x box (segment length), both convolved with the Gaussian footprint.
  precise float cover_across = gaussian_cdf((half_width - across) * inv_sigma) -
                               gaussian_cdf((-half_width - across) * inv_sigma);
  precise float cover_along =
      (along > support && along < len - support)
          ? 1.0
          : gaussian_cdf((len - along) * inv_sigma) - gaussian_cdf(-along * inv_sigma);
  precise float a = opacity * cover_across * cover_along;
  if (a < kMinFragmentOpacity) return 0u;
  // Perspective-correct depth at the nearest point: 1/z is linear in screen space.
  precise float q = p0.inv_z + t * (p1.inv_z - p0.inv_z);
  precise float depth = (p0.depth * p0.inv_z + t * (p1.depth * p1.inv_z - p0.depth * p0.inv_z)) / q;
  Fragment f;
  f.first_point = s_segments[j].first;
  f.texel = uint(y) * uint(params.width) + uint(x);
  const bool behind_mesh = (params.flags & HS_FLAG_OPAQUE_DEPTH) != 0u && depth > opaque_depth[f.texel];
  if (behind_mesh) return 0u;
  f.depth = depth;
  f.a = a;
  f.b = optical_weight(a);
  f.t = t;
  f.core = across <= max(half_width, 0.5) && along >= 0.0 && along < len;
  visit(f);
  return 1u;
}

// Walks the workgroup's tile. Call from uniform control flow: every invocation, owner or not,
// takes part in staging the segments.
void rasterize_tile() {
  const uint tile = gl_WorkGroupID.y * uint(params.tiles_x) + gl_WorkGroupID.x;
  const int tx0 = int(gl_WorkGroupID.x) * HS_TILE_SIZE, ty0 = int(gl_WorkGroupID.y) * HS_TILE_SIZE;
  const int tx1 = min(tx0 + HS_TILE_SIZE, params.width), ty1 = min(ty0 + HS_TILE_SIZE, params.height);
  const ivec2 p = owned_texel();
  const bool owner = owns_texel();
  const uint begin = tile_offsets[tile], end = tile_offsets[tile + 1];
  const uint lane = gl_LocalInvocationIndex;
  if (lane == 0u) s_fragments = 0u;
  barrier();
  uint fragments = 0u;
  uint visited = 0u;  // segments walked: fewer than the tile's if the driver ended the loop early
  for (uint base = begin; base < end; base += HS_SEGMENT_BATCH) {
    if (lane < HS_SEGMENT_BATCH && base + lane < end) {
      const uint first = segment_first_point[tile_segments[base + lane]];
      s_segments[lane] = stage_segment(points[first], points[first + 1u], tx0, ty0, tx1, ty1);
      s_segments[lane].first = first;
    }
    barrier();
    const uint n = min(uint(HS_SEGMENT_BATCH), end - base);
    // Unrolled by 8: llvmpipe (Mesa 22) ends an invocation's loops after 65535 back-edges in all.
    if (owner)
      for (uint j = 0u; j < n; j += HS_SEGMENT_UNROLL) {
        [[unroll]] for (uint u = 0u; u < HS_SEGMENT_UNROLL; ++u)
          if (j + u < n) {
            ++visited;
            fragments += rasterize_segment_texel(j + u, p.x, p.y, tx0, tx1);
          }
      }
    barrier();
  }
  if (owner && visited != end - begin) atomicAdd(pass_status[0], 1u);  // the host refuses the result
  if ((params.flags & HS_FLAG_COUNT_FRAGMENTS) != 0u) {
    if (fragments != 0u) atomicAdd(s_fragments, fragments);
    barrier();
    if (lane == 0u) tile_fragments[tile] = s_fragments;
  }
}

#endif  // HS_TILE_RASTER_GLSL
