// Opaque triangles into a raster: near-plane clipping in view space, edge functions at pixel
// centres, perspective-correct barycentrics (the kernel is shaders/triangle_raster_shared.h, which
// the device's mesh passes run too). Used for meshes in light views (their depth makes
// every method's V drop to 0 behind them) and in the camera view (depth-tested surfaces).
//
// Parallel over bands of rows; within a band triangles are visited in index order and a depth
// tie keeps the lower index, so the result is independent of the thread count.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "core/large_blocks.h"
#include "core/projection.h"

namespace hs::cpu {

struct SurfaceSample {
  float depth = 2.0f;         // normalised depth of the nearest surface; > 1 where none
  uint32_t triangle = ~0u;    // index into the triangle list, ~0u where none
  float b1 = 0.0f, b2 = 0.0f; // perspective-correct barycentrics of vertices 1 and 2
};

// Rasterizes triangles (positions world space, 3 indices each) and keeps the nearest surface per
// pixel. `clip_z`: view distance below which geometry is clipped away (camera clip_start, or a
// small epsilon for perspective lights); ignored for orthographic projections unless clip_ortho.
// The raster lives in reused storage (core/large_blocks.h): a frame-size buffer, no fresh pages per
// frame or build.
LargeVector<SurfaceSample> rasterize_triangles(const std::vector<glm::vec3>& positions,
                                              const std::vector<uint32_t>& indices, const RasterProjection& proj,
                                              float clip_z, bool clip_ortho);

// The nearest surface's depth alone (a light view's opaque depth): per pixel of `out` (width x
// height), rasterize_triangles' depth + `bias` where a triangle covers it, else `none`.
// Orthographic projections are not clipped.
void rasterize_triangle_depth(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices,
                              const RasterProjection& proj, float clip_z, float bias, float none, float* out);

}  // namespace hs::cpu
