// Looking a receiver up in a light's visibility map, written once for both backends: which four
// texels filter it and with what weights, and the per-method decodes that read more of a texel
// than the registers of texel_math_shared.h hold (uniform bins and opacity slices, up to 256).
// VisibilityMap::transmittance (shadow/visibility_map.cpp) and the resolve shader's
// light_transmittance (camera_shading.glsl) run the same text.
//
// A texel's floats are addressed through HS_TEXELS, the type of "where a texel's floats start"
// (a pointer in C++; in GLSL an index into the includer's `light_texels` buffer), and read with
// HS_TEXEL(at, i), or as a word (dc-plus's packed fields; GLSL: the includer's `light_texel_words`,
// the same buffer as uint) with HS_TEXEL_WORD(at, i). The dialect is shaders/shared_lang.h.
#ifndef HS_VISIBILITY_LOOKUP_SHARED_H
#define HS_VISIBILITY_LOOKUP_SHARED_H

#include "shared_lang.h"

#ifdef __cplusplus
#define HS_TEXELS const float*
#define HS_TEXEL(at, i) (at)[i]
#define HS_TEXEL_WORD(at, i) floatBitsToUint((at)[i])
namespace hs::lookup {
using namespace hs::glsl;
#else
#define HS_TEXELS uint
#define HS_TEXEL(at, i) light_texels[(at) + uint(i)]
#define HS_TEXEL_WORD(at, i) light_texel_words[(at) + uint(i)]
#endif

// The four texel centres (at i + 0.5) around a receiver at texel coordinates (sx, sy), and its
// bilinear weights. The filter is applied to evaluated V, never to the method's parameters.
struct TexelFootprint {
  int x0, y0;
  float wx, wy;
};

// False where the receiver lies off the map (V = 1 there).
HS_INLINE bool texel_footprint(float sx, float sy, int resolution, HS_OUT(TexelFootprint) fp) {
  HS_PRECISE float fx = sx - 0.5f;
  HS_PRECISE float fy = sy - 0.5f;
  fp.x0 = 0;
  fp.y0 = 0;
  fp.wx = 0.0f;
  fp.wy = 0.0f;
  if (!(fx > -1.0f && fy > -1.0f && fx < float(resolution) && fy < float(resolution))) return false;
  fp.x0 = int(floor(fx));
  fp.y0 = int(floor(fy));
  HS_PRECISE float wx = fx - float(fp.x0);
  HS_PRECISE float wy = fy - float(fp.y0);
  fp.wx = wx;
  fp.wy = wy;
  return true;
}

// The weight of texel (x0 + i, y0 + j), i and j in {0, 1}.
HS_INLINE float footprint_weight(HS_IN(TexelFootprint) fp, int i, int j) {
  HS_PRECISE float w = (i == 1 ? fp.wx : 1.0f - fp.wx) * (j == 1 ? fp.wy : 1.0f - fp.wy);
  return w;
}

// T(s) of N equal bins between lo and hi holding B[j] each (uniform), or N slices over [0, 1]
// (osm, lo = 0, hi = 1), spread uniformly across each bin. One loop, 8 bins an iteration, that
// computes both cases (a depth range collapsed to one depth is a single step of the total): on
// llvmpipe a loop counts against its loop limit even where no invocation takes it.
HS_INLINE float optical_depth_uniform(float lo, float hi, HS_TEXELS B, int N, float s) {
  const bool single_step = !(hi > lo);  // every fragment at one depth
  HS_PRECISE float x = single_step ? 0.0f : (s - lo) / (hi - lo) * float(N);  // in bin units
  HS_PRECISE float T = 0.0f;
  HS_PRECISE float total = 0.0f;
  for (int j = 0; j < N; j += 8) {
    HS_UNROLL for (int u = 0; u < 8; ++u) {
      if (j + u < N) {
        HS_PRECISE float f = x - float(j + u);
        f = f < 0.0f ? 0.0f : (f > 1.0f ? 1.0f : f);
        const float b = HS_TEXEL(B, j + u);
        T += b * f;
        total += b;
      }
    }
  }
  return single_step ? (s > lo ? total : 0.0f) : T;
}

#ifdef __cplusplus
}  // namespace hs::lookup
#endif

#endif  // HS_VISIBILITY_LOOKUP_SHARED_H
