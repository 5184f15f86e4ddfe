#include "cpu/triangle_raster.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "triangle_raster_shared.h"

namespace hs::cpu {
namespace {

constexpr int kBandRows = 16;

using raster::GpuScreenTriangle;

}  // namespace

namespace {

// The triangles clipped and projected into screen triangles (0, 1 or 2 each, in triangle order),
// and per band of rows the ones overlapping it, in triangle order.
struct ScreenBands {
  std::vector<std::vector<GpuScreenTriangle>> per_tri;
  std::vector<std::vector<const GpuScreenTriangle*>> bands;
};

void screen_bands(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices,
                  const RasterProjection& proj, float clip_z, bool clip_ortho, ScreenBands& out) {
  const int H = proj.height;
  const size_t n_tris = indices.size() / 3;
  // View-space vertices once.
  std::vector<glm::vec3> view(positions.size());
  tbb::parallel_for(size_t(0), positions.size(),
                    [&](size_t i) { view[i] = raster::world_to_view(proj.world_to_view, positions[i]); });

  // Clip each triangle against z >= clip_z and project: 0, 1 or 2 screen triangles each. Kept in
  // triangle order so the band lists below are ordered.
  const bool clip = proj.perspective || clip_ortho;
  std::vector<std::vector<GpuScreenTriangle>>& per_tri = out.per_tri;
  per_tri.assign(n_tris, {});
  tbb::parallel_for(size_t(0), n_tris, [&](size_t t) {
    raster::ClipVertex in[3] = {raster::clip_vertex(view[indices[3 * t]], 0.0f, 0.0f),
                                raster::clip_vertex(view[indices[3 * t + 1]], 1.0f, 0.0f),
                                raster::clip_vertex(view[indices[3 * t + 2]], 0.0f, 1.0f)};
    raster::ClipVertex poly[4];
    const int n = raster::clip_triangle(in, clip, clip_z, poly);
    for (int k = 1; k + 1 < n; ++k) {
      const GpuScreenTriangle st =
          raster::screen_triangle(poly[0], poly[k], poly[k + 1], uint32_t(t), proj.perspective, proj.scale_x,
                                  proj.scale_y, proj.offset_x, proj.offset_y, H, proj.flip_y, proj.near_z, proj.far_z);
      if (st.valid) per_tri[t].push_back(st);
    }
  });

  // Bands of rows, each with the screen triangles overlapping it, in triangle order.
  const int n_bands = (H + kBandRows - 1) / kBandRows;
  out.bands.assign(static_cast<size_t>(n_bands), {});
  for (const auto& list : per_tri)
    for (const GpuScreenTriangle& st : list) {
      const int b0 = std::max(0, int(std::max(std::floor(st.min_y - 0.5f), 0.0f)) / kBandRows);
      const int b1 = std::min(n_bands - 1, int(std::min(st.max_y, float(H))) / kBandRows);
      for (int b = b0; b <= b1; ++b) out.bands[size_t(b)].push_back(&st);
    }
}

// Calls f(st, inv_area, px0, py, px1) for each row span of each triangle of `band`, rows of the band only.
template <class F>
void band_rows(const ScreenBands& sb, int band, int W, int H, F&& f) {
  const int y0 = band * kBandRows, y1 = std::min(H, y0 + kBandRows);
  for (const GpuScreenTriangle* st : sb.bands[size_t(band)]) {
    float inv_area;
    if (!raster::triangle_inv_area(*st, inv_area)) continue;
    int px0, py0, px1, py1;
    if (!raster::triangle_pixels(*st, W, H, px0, py0, px1, py1)) continue;
    py0 = std::max(py0, y0);
    py1 = std::min(py1, y1 - 1);
    for (int py = py0; py <= py1; ++py) f(*st, inv_area, px0, py, px1);
  }
}

}  // namespace

LargeVector<SurfaceSample> rasterize_triangles(const std::vector<glm::vec3>& positions,
                                              const std::vector<uint32_t>& indices, const RasterProjection& proj,
                                              float clip_z, bool clip_ortho) {
  const int W = proj.width, H = proj.height;
  LargeVector<SurfaceSample> out(size_t(W) * size_t(H));
  if (indices.size() / 3 == 0) return out;
  ScreenBands sb;
  screen_bands(positions, indices, proj, clip_z, clip_ortho, sb);
  tbb::parallel_for(0, int(sb.bands.size()), [&](int band) {
    band_rows(sb, band, W, H, [&](const GpuScreenTriangle& st, float inv_area, int px0, int py, int px1) {
      const float cy = float(py) + 0.5f;
      for (int px = px0; px <= px1; ++px) {
        const float cx = float(px) + 0.5f;
        glm::vec3 w;
        if (!raster::triangle_weights(st, inv_area, cx, cy, w)) continue;
        float q;
        const float depth = raster::triangle_depth(st, w, q);
        SurfaceSample& s = out[size_t(py) * size_t(W) + size_t(px)];
        if (!(depth < s.depth)) continue;  // ties keep the earlier (lower-index) triangle
        const glm::vec2 b = raster::triangle_barycentrics(st, w, q);
        s.depth = depth;
        s.triangle = st.triangle;
        s.b1 = b.x;
        s.b2 = b.y;
      }
    });
  });
  return out;
}

void rasterize_triangle_depth(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices,
                              const RasterProjection& proj, float clip_z, float bias, float none, float* out) {
  const int W = proj.width, H = proj.height;
  ScreenBands sb;
  if (indices.size() / 3 > 0) screen_bands(positions, indices, proj, clip_z, false, sb);
  const int n_bands = (H + kBandRows - 1) / kBandRows;
  tbb::parallel_for(0, n_bands, [&](int band) {
    // SurfaceSample's empty depth, so that the nearest surface is rasterize_triangles' to the bit.
    constexpr float kEmpty = SurfaceSample{}.depth;
    const int y0 = band * kBandRows, y1 = std::min(H, y0 + kBandRows);
    float* const rows = out + size_t(y0) * size_t(W);
    std::fill(rows, rows + size_t(y1 - y0) * size_t(W), kEmpty);
    if (!sb.bands.empty())
      band_rows(sb, band, W, H, [&](const GpuScreenTriangle& st, float inv_area, int px0, int py, int px1) {
        const float cy = float(py) + 0.5f;
        float* const row = out + size_t(py) * size_t(W);
        // Without branches, so that the compiler vectorizes the span: the depth of a pixel outside
        // is computed too (a division by whatever q is there) and never kept. Inside, the kernel's
        // operations give rasterize_triangles' depth to the bit.
        for (int px = px0; px <= px1; ++px) {
          glm::vec3 w;
          raster::triangle_weights(st, inv_area, float(px) + 0.5f, cy, w);
          // The kernel's test, !(w0 < 0 || w1 < 0 || w2 < 0), with no short circuit.
          const bool inside = !((w.x < 0.0f) | (w.y < 0.0f) | (w.z < 0.0f));
          float q;
          const float depth = raster::triangle_depth(st, w, q);
          row[px] = inside & (depth < row[px]) ? depth : row[px];
        }
      });
    // Stored only below kEmpty: those texels have a surface.
    const size_t n = size_t(y1 - y0) * size_t(W);
    for (size_t i = 0; i < n; ++i) {
      const float d = rows[i], biased = d + bias;
      rows[i] = d < kEmpty ? biased : none;
    }
  });
}

}  // namespace hs::cpu
