// The segment rasterizer's kernel (paper §3.4), written once for both backends: each segment is a
// screen-aligned ribbon whose opacity profile is the strand's width (a box) convolved with a
// Gaussian of sigma = kernel_width texels, across and along the segment. Along the segment the box
// is [0, L], so consecutive segments of a strand sum to one seamless ribbon.
//
// The CPU (cpu/segment_raster.h) walks a segment's rows and each row's span of texels; the device
// (tile_raster.glsl) has one invocation per texel, which takes the span of its own row and keeps
// the texel if it lies in it. Both run stage_segment, row_span and fragment_at below, so a texel
// gets the same fragment, to the bit, on both. The dialect is shaders/shared_lang.h.
#ifndef HS_SEGMENT_RASTER_SHARED_H
#define HS_SEGMENT_RASTER_SHARED_H

#include "raster_shared.h"
#include "shared_lang.h"
#ifndef __cplusplus
#include "texel_math.glsl"
#endif

#ifdef __cplusplus
#include "texel_math_shared.h"
namespace hs::raster {
using gpu::GpuPoint;
using namespace hs::texel;
#endif

// Fragments below this opacity are dropped; every method sees the same fragment set.
HS_CONST float kMinFragmentOpacity = 1e-6f;

// A segment with what every texel's evaluation shares, computed once: its direction and reach,
// rows [y_lo, y_hi) of the tile it can touch, and a column range [x_lo, x_hi) holding every row's
// span (the ribbon's bounding box plus a texel), so most texels reject it with integer compares.
struct StagedSegment {
  GpuPoint p0, p1;
  uint first;  // index of p0: the segment joins points first and first + 1
  float len, inv_len, ux, uy, reach;
  int y_lo, y_hi, x_lo, x_hi;  // empty (y_lo = y_hi) for segments seen end-on
};

HS_INLINE int clip_to(float v, int lo, int hi) { return int(min(max(v, float(lo)), float(hi))); }

// The tiles (inclusive) a segment's ribbon can touch, or false if it misses the raster: binning.
// The ribbon is a rectangle, `support` beyond each end and `reach` across; its corners stick out
// support |ux| + reach |uy| beyond the end points in x (and likewise in y).
HS_INLINE bool segment_tile_range(HS_IN(GpuPoint) a, HS_IN(GpuPoint) b, float support, int width, int height,
                                  HS_OUT(int) tile_x0, HS_OUT(int) tile_y0, HS_OUT(int) tile_x1, HS_OUT(int) tile_y1) {
  tile_x0 = 0;
  tile_y0 = 0;
  tile_x1 = 0;
  tile_y1 = 0;
  HS_PRECISE float reach = 0.5f * max(a.width, b.width) + support;
  HS_PRECISE float ex = b.x - a.x;
  HS_PRECISE float ey = b.y - a.y;
  HS_PRECISE float len = sqrt(ex * ex + ey * ey);
  HS_PRECISE float ux = len > 0.0f ? abs(ex) / len : 1.0f;
  HS_PRECISE float uy = len > 0.0f ? abs(ey) / len : 1.0f;
  HS_PRECISE float mx = support * ux + reach * uy;
  HS_PRECISE float my = support * uy + reach * ux;
  HS_PRECISE float x0 = min(a.x, b.x) - mx;
  HS_PRECISE float x1 = max(a.x, b.x) + mx;
  HS_PRECISE float y0 = min(a.y, b.y) - my;
  HS_PRECISE float y1 = max(a.y, b.y) + my;
  if (!(x1 >= 0.0f && y1 >= 0.0f && x0 < float(width) && y0 < float(height))) return false;  // also rejects NaN
  tile_x0 = int(max(x0, 0.0f)) / HS_TILE_SIZE;  // clamp in float: int() of a huge float is undefined
  tile_y0 = int(max(y0, 0.0f)) / HS_TILE_SIZE;
  tile_x1 = int(min(x1, float(width - 1))) / HS_TILE_SIZE;
  tile_y1 = int(min(y1, float(height - 1))) / HS_TILE_SIZE;
  return true;
}

// `support`: 3 sigma, the Gaussian tail beyond it is dropped (0.27% of a thin strand's coverage).
// [tx0, tx1) x [ty0, ty1): the tile.
HS_INLINE StagedSegment stage_segment(HS_IN(GpuPoint) p0, HS_IN(GpuPoint) p1, uint first, float support, int tx0, int ty0,
                                      int tx1, int ty1) {
  StagedSegment s;
  s.p0 = p0;
  s.p1 = p1;
  s.first = first;
  s.y_lo = 0;
  s.y_hi = 0;
  s.x_lo = 0;
  s.x_hi = 0;
  s.len = 0.0f;
  s.inv_len = 0.0f;
  s.ux = 0.0f;
  s.uy = 0.0f;
  s.reach = 0.0f;
  HS_PRECISE float ex = p1.x - p0.x;
  HS_PRECISE float ey = p1.y - p0.y;
  HS_PRECISE float len2 = ex * ex + ey * ey;
  if (!(len2 > 1e-12f)) return s;  // seen end-on or zero length: no projected area along the light
  HS_PRECISE float len = sqrt(len2);
  HS_PRECISE float inv_len = 1.0f / len;
  HS_PRECISE float ux = ex * inv_len;  // unit direction along the ribbon
  HS_PRECISE float uy = ey * inv_len;
  HS_PRECISE float reach = 0.5f * max(p0.width, p1.width) + support;
  // The ribbon is the intersection of two slabs in texel space: |across| <= reach and
  // -support <= along <= len + support. Its corners lie support |uy| + reach |ux| beyond the end
  // points in y (a margin of just `reach` would cut the corners off diagonal ribbons), and
  // likewise in x.
  HS_PRECISE float reach_y = support * abs(uy) + reach * abs(ux);
  HS_PRECISE float reach_x = support * abs(ux) + reach * abs(uy);
  s.len = len;
  s.inv_len = inv_len;
  s.ux = ux;
  s.uy = uy;
  s.reach = reach;
  s.y_lo = clip_to(floor(min(p0.y, p1.y) - reach_y), ty0, ty1);
  s.y_hi = clip_to(ceil(max(p0.y, p1.y) + reach_y), ty0, ty1);
  s.x_lo = clip_to(floor(min(p0.x, p1.x) - reach_x) - 1.0f, tx0, tx1);
  s.x_hi = clip_to(ceil(max(p0.x, p1.x) + reach_x) + 1.0f, tx0, tx1);
  return s;
}

// Row y's span [x_lo, x_hi) of texels whose centres lie in both slabs; false where it is empty.
// Each row gets its own span, so long diagonal segments do not scan their whole bounding box.
HS_INLINE bool row_span(HS_IN(StagedSegment) s, int y, float support, int tx0, int tx1, HS_OUT(int) x_lo,
                        HS_OUT(int) x_hi) {
  x_lo = 0;
  x_hi = 0;
  HS_PRECISE float cy = float(y) + 0.5f - s.p0.y;
  HS_PRECISE float lo = float(tx0) + 0.5f - s.p0.x;  // texel centres, relative to p0
  HS_PRECISE float hi = float(tx1) - 0.5f - s.p0.x;
  // across = cx * uy - cy * ux in [-reach, reach]
  if (abs(s.uy) > 1e-6f) {
    HS_PRECISE float a = (cy * s.ux - s.reach) / s.uy;
    HS_PRECISE float b = (cy * s.ux + s.reach) / s.uy;
    lo = max(lo, min(a, b));
    hi = min(hi, max(a, b));
  } else if (abs(cy) > s.reach) {
    return false;
  }
  // along = cx * ux + cy * uy in [-support, len + support]
  if (abs(s.ux) > 1e-6f) {
    HS_PRECISE float a = (-support - cy * s.uy) / s.ux;
    HS_PRECISE float b = (s.len + support - cy * s.uy) / s.ux;
    lo = max(lo, min(a, b));
    hi = min(hi, max(a, b));
  }
  if (lo > hi) return false;
  x_lo = clip_to(ceil(lo + s.p0.x - 0.5f), tx0, tx1);
  x_hi = clip_to(floor(hi + s.p0.x - 0.5f) + 1.0f, tx0, tx1);
  return x_lo < x_hi;
}

// What a segment leaves on one texel; the optical weight b = optical_weight(a) is the caller's,
// after its own tests (a mesh in front), so a hidden fragment costs no logarithm.
struct FragmentSample {
  float depth;  // normalised depth of the segment's nearest point
  float a;      // opacity: coverage times strand opacity
  float t;      // position of the nearest point along the segment, [0, 1]
  bool core;    // inside the strand's own 1-texel-wide core: what a plain depth map rasterizes
};

// The fragment of segment s at texel (x, y) of its row span; false where it has none (outside the
// ribbon by float edge cases, or below kMinFragmentOpacity).
HS_INLINE bool fragment_at(HS_IN(StagedSegment) s, int x, int y, float support, float inv_sigma, HS_CDF_PARAM
                           HS_OUT(FragmentSample) f) {
  f.depth = 0.0f;
  f.a = 0.0f;
  f.t = 0.0f;
  f.core = false;
  HS_PRECISE float cx = float(x) + 0.5f - s.p0.x;
  HS_PRECISE float cy = float(y) + 0.5f - s.p0.y;
  HS_PRECISE float along = cx * s.ux + cy * s.uy;  // texels from p0 along the segment
  HS_PRECISE float across = abs(cx * s.uy - cy * s.ux);
  if (along < -support || along > s.len + support || across > s.reach) return false;
  HS_PRECISE float t = min(max(along * s.inv_len, 0.0f), 1.0f);
  HS_PRECISE float half_width = 0.5f * (s.p0.width + t * (s.p1.width - s.p0.width));
  HS_PRECISE float opacity = s.p0.opacity + t * (s.p1.opacity - s.p0.opacity);
  // Box (strand width) x box (segment length), both convolved with the Gaussian footprint.
  HS_PRECISE float cover_across = gaussian_cdf(HS_CDF_ARG(half_width - across) * inv_sigma) -
                                  gaussian_cdf(HS_CDF_ARG(-half_width - across) * inv_sigma);
  HS_PRECISE float cover_along = 1.0f;
  if (!(along > support && along < s.len - support))
    cover_along = gaussian_cdf(HS_CDF_ARG(s.len - along) * inv_sigma) - gaussian_cdf(HS_CDF_ARG - along * inv_sigma);
  HS_PRECISE float a = opacity * cover_across * cover_along;
  if (a < kMinFragmentOpacity) return false;
  // Perspective-correct depth at the nearest point: 1/z is linear in screen space (inv_z is 1
  // under an orthographic light, where this is the plain interpolation).
  HS_PRECISE float depth;
  if (s.p0.inv_z != 1.0f || s.p1.inv_z != 1.0f) {
    HS_PRECISE float q = s.p0.inv_z + t * (s.p1.inv_z - s.p0.inv_z);
    depth = (s.p0.depth * s.p0.inv_z + t * (s.p1.depth * s.p1.inv_z - s.p0.depth * s.p0.inv_z)) / q;
  } else {
    depth = s.p0.depth + t * (s.p1.depth - s.p0.depth);
  }
  f.depth = depth;
  f.a = a;
  f.t = t;
  f.core = across <= max(half_width, 0.5f) && along >= 0.0f && along < s.len;
  return true;
}

#ifdef __cplusplus
}  // namespace hs::raster
#endif

#endif  // HS_SEGMENT_RASTER_SHARED_H
