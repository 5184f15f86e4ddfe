#include "cpu/triangle_raster.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>
#include <tbb/parallel_for.h>

namespace hs::cpu {
namespace {

constexpr int kBandRows = 16;

struct ClipVertex {
  glm::vec3 view;   // view space, z already positive distance
  float b1, b2;     // barycentrics of the original triangle's vertices 1 and 2
};

// One screen-space triangle after clipping, ready for edge functions.
struct ScreenTriangle {
  float x[3], y[3];
  float q[3];       // 1 / z for perspective, 1 for orthographic (perspective-correct weights)
  float dq[3];      // depth * q
  float b1q[3], b2q[3];
  float zq[3];      // view z * q
  uint32_t triangle;
  float min_y, max_y;
};

}  // namespace

std::vector<SurfaceSample> rasterize_triangles(const std::vector<glm::vec3>& positions,
                                               const std::vector<uint32_t>& indices, const RasterProjection& proj,
                                               float clip_z, bool clip_ortho) {
  const int W = proj.width, H = proj.height;
  std::vector<SurfaceSample> out(size_t(W) * size_t(H));
  const size_t n_tris = indices.size() / 3;
  if (n_tris == 0) return out;

  // View-space vertices once.
  std::vector<glm::vec3> view(positions.size());
  tbb::parallel_for(size_t(0), positions.size(), [&](size_t i) {
    const glm::vec4 v = proj.world_to_view * glm::vec4(positions[i], 1.0f);
    view[i] = glm::vec3(v.x, v.y, -v.z);
  });

  // Clip each triangle against z >= clip_z and project: 0, 1 or 2 screen triangles each. Kept in
  // triangle order so the band lists below are ordered.
  const bool clip = proj.perspective || clip_ortho;
  std::vector<std::vector<ScreenTriangle>> per_tri(n_tris);
  tbb::parallel_for(size_t(0), n_tris, [&](size_t t) {
    ClipVertex in[3] = {{view[indices[3 * t]], 0, 0}, {view[indices[3 * t + 1]], 1, 0}, {view[indices[3 * t + 2]], 0, 1}};
    ClipVertex poly[4];
    int n = 0;
    if (!clip) {
      for (int i = 0; i < 3; ++i) poly[n++] = in[i];
    } else {
      for (int i = 0; i < 3; ++i) {
        const ClipVertex& a = in[i];
        const ClipVertex& b = in[(i + 1) % 3];
        const bool a_in = a.view.z >= clip_z, b_in = b.view.z >= clip_z;
        if (a_in) poly[n++] = a;
        if (a_in != b_in) {
          const float s = (clip_z - a.view.z) / (b.view.z - a.view.z);
          poly[n++] = {a.view + s * (b.view - a.view), a.b1 + s * (b.b1 - a.b1), a.b2 + s * (b.b2 - a.b2)};
        }
      }
    }
    for (int k = 1; k + 1 < n; ++k) {
      const ClipVertex* v[3] = {&poly[0], &poly[k], &poly[k + 1]};
      ScreenTriangle st;
      st.triangle = uint32_t(t);
      for (int i = 0; i < 3; ++i) {
        proj.to_pixel(v[i]->view, v[i]->view.z, st.x[i], st.y[i]);
        st.q[i] = proj.perspective ? 1.0f / v[i]->view.z : 1.0f;
        st.dq[i] = proj.depth(v[i]->view.z) * st.q[i];
        st.zq[i] = v[i]->view.z * st.q[i];
        st.b1q[i] = v[i]->b1 * st.q[i];
        st.b2q[i] = v[i]->b2 * st.q[i];
      }
      if (!(std::isfinite(st.x[0] + st.x[1] + st.x[2] + st.y[0] + st.y[1] + st.y[2]))) continue;
      st.min_y = std::min({st.y[0], st.y[1], st.y[2]});
      st.max_y = std::max({st.y[0], st.y[1], st.y[2]});
      if (st.max_y < 0.0f || st.min_y > float(H)) continue;
      per_tri[t].push_back(st);
    }
  });

  // Bands of rows, each with the screen triangles overlapping it, in triangle order.
  const int n_bands = (H + kBandRows - 1) / kBandRows;
  std::vector<std::vector<const ScreenTriangle*>> bands(static_cast<size_t>(n_bands));
  for (const auto& list : per_tri)
    for (const ScreenTriangle& st : list) {
      const int b0 = std::max(0, int(std::max(std::floor(st.min_y - 0.5f), 0.0f)) / kBandRows);
      const int b1 = std::min(n_bands - 1, int(std::min(st.max_y, float(H))) / kBandRows);
      for (int b = b0; b <= b1; ++b) bands[size_t(b)].push_back(&st);
    }

  tbb::parallel_for(0, n_bands, [&](int band) {
    const int y0 = band * kBandRows, y1 = std::min(H, y0 + kBandRows);
    for (const ScreenTriangle* st : bands[size_t(band)]) {
      const float* X = st->x;
      const float* Y = st->y;
      const float area = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0]);
      if (std::fabs(area) < 1e-12f) continue;
      const float inv_area = 1.0f / area;
      // Clamped in float first: int() of a huge float (a vertex near the clip plane) is undefined.
      const int py0 = std::max(y0, int(std::max(std::ceil(st->min_y - 0.5f), -1.0f)));
      const int py1 = std::min(y1 - 1, int(std::min(std::floor(st->max_y - 0.5f), float(H))));
      const float fx0 = std::max(0.0f, std::min({X[0], X[1], X[2]}) - 0.5f);
      const float fx1 = std::min(float(W - 1), std::max({X[0], X[1], X[2]}) - 0.5f);
      if (fx0 > fx1) continue;
      const int px0 = int(std::ceil(fx0)), px1 = int(std::floor(fx1));
      for (int py = py0; py <= py1; ++py) {
        const float cy = float(py) + 0.5f;
        for (int px = px0; px <= px1; ++px) {
          const float cx = float(px) + 0.5f;
          // Screen-space barycentrics from edge functions (either winding).
          const float w0 = ((X[1] - cx) * (Y[2] - cy) - (X[2] - cx) * (Y[1] - cy)) * inv_area;
          const float w1 = ((X[2] - cx) * (Y[0] - cy) - (X[0] - cx) * (Y[2] - cy)) * inv_area;
          const float w2 = 1.0f - w0 - w1;
          if (w0 < 0.0f || w1 < 0.0f || w2 < 0.0f) continue;
          const float q = w0 * st->q[0] + w1 * st->q[1] + w2 * st->q[2];
          const float depth = (w0 * st->dq[0] + w1 * st->dq[1] + w2 * st->dq[2]) / q;
          SurfaceSample& s = out[size_t(py) * size_t(W) + size_t(px)];
          if (!(depth < s.depth)) continue;  // ties keep the earlier (lower-index) triangle
          s.depth = depth;
          s.triangle = st->triangle;
          s.b1 = (w0 * st->b1q[0] + w1 * st->b1q[1] + w2 * st->b1q[2]) / q;
          s.b2 = (w0 * st->b2q[0] + w1 * st->b2q[1] + w2 * st->b2q[2]) / q;
          s.view_z = (w0 * st->zq[0] + w1 * st->zq[1] + w2 * st->zq[2]) / q;
        }
      }
    }
  });
  return out;
}

}  // namespace hs::cpu
