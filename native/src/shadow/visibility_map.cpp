#include "shadow/visibility_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>

#include "shadow/baseline_math.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"

namespace hs {

void VisibilityMap::set_dom_exponent(float exponent) {
  static_assert(sizeof(dom_layer_end) / sizeof(float) == texel::kMaxK, "a layer end per layer");
  dom_exponent = exponent;
  const texel::DomLayerEnds ends(layers, exponent, 1.0f);
  std::copy(ends.end, ends.end + texel::kMaxK, dom_layer_end);
}

float VisibilityMap::texel_optical_depth(int x, int y, float s) const {
  const size_t texel = size_t(y) * size_t(resolution) + size_t(x);
  if (method == Method::Exact) {
    const uint32_t begin = exact_offsets[texel], end = exact_offsets[texel + 1];
    // T(s) = sum of b over fragments strictly in front of s (eq. 2).
    const auto it = std::lower_bound(exact_depth.begin() + begin, exact_depth.begin() + end, s);
    const size_t n_front = size_t(it - (exact_depth.begin() + begin));
    return n_front == 0 ? 0.0f : exact_optical_depth[begin + n_front - 1];
  }
  const float* t = texels.data() + texel * size_t(stride);
  const TexelLayout lay = texel_layout(method, layers, format, occ_bits);
  const int K = layers;
  switch (method) {
    case Method::Dc:
    case Method::DcFused: return texel::optical_depth_bins(t + lay.left, t + lay.right, lay.bins(t), K, s);
    case Method::Uniform: {
      const float z_min = t[lay.z_min], z_max = t[lay.z_max];
      return z_max >= z_min ? texel::optical_depth_uniform(z_min, z_max, lay.bins(t), K, s) : 0.0f;
    }
    case Method::Osm: return texel::optical_depth_uniform(0.0f, 1.0f, lay.bins(t), K, s);
    case Method::Dom: return texel::optical_depth_dom(t[lay.z_front], lay.bins(t), K, dom_layer_end, s);
    case Method::Depth: return s > t[lay.z_min] ? std::numeric_limits<float>::infinity() : 0.0f;
    case Method::Exact: break;
    case Method::Occ:
      return baseline::occ_optical_depth(t[lay.z_min], t[lay.z_max], lay.bins(t), K, t + lay.bits, lay.occ_bits, s);
    case Method::Avsm: return baseline::avsm_optical_depth(t + lay.node_depth, lay.bins(t), K, s);
    case Method::Moments:
      return baseline::moments_optical_depth(t[lay.z_min], t[lay.z_max], t[lay.weights], t + lay.weights + 1, K,
                                             moment_bias, moment_overestimation, s);
    case Method::Fom:
      return baseline::fom_optical_depth(t[lay.z_min], t[lay.z_max], lay.bins(t), lay.bins(t) + K + 1, K, s);
    case Method::DcPlus: {
      texel::DcPlusTexel c;
      texel::dcplus_decode(t, K, format, c);
      return texel::dcplus_optical_depth(texel::gaussian_cdf_table().value, c, K, format, s);
    }
  }
  return 0.0f;
}

float VisibilityMap::transmittance(const glm::vec3& p, bool with_opaque) const {
  const LightSample ls = view.project(p);
  const float s = ls.depth - receiver_bias;
  if (!(s > 0.0f)) return 1.0f;  // in front of every caster (or behind a perspective light)
  lookup::TexelFootprint fp;
  if (!lookup::texel_footprint(ls.x, ls.y, resolution, fp)) return 1.0f;
  float v = 0.0f;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const int x = fp.x0 + i, y = fp.y0 + j;
      const float w = lookup::footprint_weight(fp, i, j);
      if (w == 0.0f) continue;
      const bool inside = x >= 0 && y >= 0 && x < resolution && y < resolution;
      if (!inside) {
        v += w;
        continue;
      }
      if (with_opaque && !opaque_depth.empty() && s > opaque_depth[size_t(y) * size_t(resolution) + size_t(x)]) continue;  // V = 0
      v += w * std::exp(-texel_optical_depth(x, y, s));
    }
  return v;
}

void VisibilityMap::transmittance(const glm::vec3* points, size_t count, float* out) const {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) out[i] = transmittance(points[i]);
  });
}

}  // namespace hs
