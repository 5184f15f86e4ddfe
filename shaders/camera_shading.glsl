// The camera view's shading on the GPU: the shared kernels of camera_shading_shared.h (light
// irradiance, Kajiya-Kay, Lambert) over GpuLight, and the lookups of VisibilityMap::transmittance /
// texel_optical_depth (native/src/shadow/visibility_map.cpp), reading every light's map from the
// concatenated buffers of camera_shared.h.
#ifndef HS_CAMERA_SHADING_GLSL
#define HS_CAMERA_SHADING_GLSL

#include "camera_resolve_shared.h"
#include "camera_shading_shared.h"
#include "camera_shared.h"
#include "projection_shared.h"
#include "texel_math.glsl"

layout(std430, set = 0, binding = HS_BINDING_LIGHTS) readonly buffer LightsBuffer { GpuLight lights[]; };
layout(std430, set = 0, binding = HS_BINDING_LIGHT_TEXELS) readonly buffer LightTexelsBuffer {
  float light_texels[];
};
layout(std430, set = 0, binding = HS_BINDING_LIGHT_EXACT) readonly buffer LightExactBuffer { uint light_exact[]; };
layout(std430, set = 0, binding = HS_BINDING_FRAME) readonly buffer FrameBuffer { GpuFrame frame; };

const float kOpaque = 1e30;  // the optical depth behind a depth map's caster (the CPU's infinity)

// The lookups are compiled per method family (HS_LOOKUP_*, one pipeline each): a frame's lights
// all use one method, and code for the others would still run on llvmpipe, which executes every
// branch under a mask and counts every loop it enters against its loop limit.
#if !defined(HS_LOOKUP_BINS) && !defined(HS_LOOKUP_UNIFORM) && !defined(HS_LOOKUP_DOM) && \
    !defined(HS_LOOKUP_DEPTH) && !defined(HS_LOOKUP_EXACT) && !defined(HS_LOOKUP_DCPLUS)
#error "define one HS_LOOKUP_* (cmake/HsVulkanBackend.cmake)"
#endif

#include "visibility_lookup_shared.h"  // reads light_texels
#if defined(HS_LOOKUP_DCPLUS)
// The same buffer as words: dc-plus's packed fields (HS_TEXEL_WORD).
layout(std430, set = 0, binding = HS_BINDING_LIGHT_TEXELS) readonly buffer LightTexelWordsBuffer {
  uint light_texel_words[];
};
#define HS_DCPLUS_LOOKUP
#include "dc_plus_shared.h"
#endif

// VisibilityMap::texel_optical_depth, for this pipeline's method family.
float light_texel_optical_depth(uint l, int x, int y, float s) {
  const uint texel = uint(y) * uint(lights[l].resolution) + uint(x);
  const int K = lights[l].layers;
  float T = 0.0;
#if defined(HS_LOOKUP_EXACT)
  // T(s) = sum of b over fragments strictly in front of s: lower_bound, then the prefix before it.
  const uint o = lights[l].exact_offset + texel;
  const uint begin = light_exact[o];
  uint lo = begin, hi = light_exact[o + 1u];
  const uint depth_at = lights[l].exact_depth_at;
  [[unroll]] for (int step = 0; step < 32; ++step)  // unrolled: no loop back-edges (llvmpipe)
    if (lo < hi) {
      const uint mid = lo + (hi - lo) / 2u;
      if (uintBitsToFloat(light_exact[depth_at + mid]) < s) lo = mid + 1u;
      else hi = mid;
    }
  T = lo == begin ? 0.0 : uintBitsToFloat(light_exact[lights[l].exact_t_at + lo - 1u]);
#else
  const uint t = lights[l].texel_offset + texel * uint(lights[l].stride);
#if defined(HS_LOOKUP_BINS)  // dc, dc-fused
  float L[HS_MAX_K], R[HS_MAX_K], B[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    L[k] = k < K ? light_texels[t + uint(HS_BINS_LEFT_AT(K) + k)] : 0.0;
    R[k] = k < K ? light_texels[t + uint(HS_BINS_RIGHT_AT(K) + k)] : 0.0;
    B[k] = k < K ? light_texels[t + uint(HS_BINS_WEIGHT_AT(K) + k)] : 0.0;
  }
  T = optical_depth_bins(L, R, B, K, s);
#elif defined(HS_LOOKUP_UNIFORM)  // uniform (z_min, z_max, B[N]), osm (B[N] over [0, 1])
  const bool osm = lights[l].method == HS_METHOD_OSM;
  const float lo = osm ? 0.0 : light_texels[t + uint(HS_UNIFORM_Z_MIN_AT)], hi = osm ? 1.0 : light_texels[t + uint(HS_UNIFORM_Z_MAX_AT)];
  T = osm || hi >= lo ? optical_depth_uniform(lo, hi, t + uint(osm ? HS_OSM_WEIGHT_AT : HS_UNIFORM_WEIGHT_AT), K, s) : 0.0;
#elif defined(HS_LOOKUP_DOM)
  float B[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) B[k] = k < K ? light_texels[t + uint(HS_DOM_WEIGHT_AT + k)] : 0.0;
  T = optical_depth_dom(light_texels[t + uint(HS_DOM_FRONT_AT)], B, K, lights[l].dom_layer_end, s);
#elif defined(HS_LOOKUP_DCPLUS)
  DcPlusTexel c;
  dcplus_decode(t, K, lights[l].format, c);
  T = dcplus_optical_depth(c, K, lights[l].format, s);
#else  // depth
  T = s > light_texels[t + uint(HS_DEPTH_Z_AT)] ? kOpaque : 0.0;
#endif
#endif
  return T;
}

// VisibilityMap::transmittance: projected, biased, bilinear over the 4 nearest texels of
// evaluated V; off the map or in front of the near plane V = 1.
float light_transmittance(uint l, vec3 p, bool with_opaque) {
  if (lights[l].has_map == 0u) return 1.0;
  const int res = lights[l].resolution;
  const float m[16] = lights[l].view;
  const mat4 view = mat4(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], m[9], m[10], m[11], m[12], m[13],
                         m[14], m[15]);
  // LightView::project (projection_shared.h); a point behind a perspective light gets depth 0.
  const vec4 ls = light_sample(world_to_view(view, p), lights[l].perspective != 0u, lights[l].scale, lights[l].center_x,
                               lights[l].center_y, res, lights[l].near_z, lights[l].far_z);
  const float sx = ls.x, sy = ls.y;
  precise float s = ls.z - lights[l].receiver_bias;
  if (!(s > 0.0)) return 1.0;
  TexelFootprint fp;
  if (!texel_footprint(sx, sy, res, fp)) return 1.0;
  const bool opaque = with_opaque && lights[l].opaque_offset != HS_NO_OFFSET;
  precise float v = 0.0;
  [[unroll]] for (int j = 0; j < 2; ++j)
    [[unroll]] for (int i = 0; i < 2; ++i) {
      const int tx = fp.x0 + i, ty = fp.y0 + j;
      const float w = footprint_weight(fp, i, j);
      if (w != 0.0) {
        const bool inside = tx >= 0 && ty >= 0 && tx < res && ty < res;
        if (!inside) {
          v += w;
        } else {
          const uint texel = uint(ty) * uint(res) + uint(tx);
          const bool blocked = opaque && s > light_texels[lights[l].opaque_offset + texel];  // V = 0
          if (!blocked) v += w * exp(-light_texel_optical_depth(l, tx, ty, s));
        }
      }
    }
  return v;
}

float light_irradiance(uint l, vec3 p, out vec3 to_light) {
  return light_irradiance(lights[l].type, vec3(lights[l].position_x, lights[l].position_y, lights[l].position_z),
                          vec3(lights[l].direction_x, lights[l].direction_y, lights[l].direction_z),
                          lights[l].power, lights[l].cos_half, lights[l].spot_blend, p, to_light);
}

vec3 light_color(uint l) { return vec3(lights[l].color_r, lights[l].color_g, lights[l].color_b); }

vec3 to_eye(vec3 p) {
  return to_eye(frame.perspective != 0u, vec3(frame.eye_x, frame.eye_y, frame.eye_z),
                vec3(frame.view_x, frame.view_y, frame.view_z), p);
}

// cpu/camera_view.cpp's shade(): each light's irradiance x V x BRDF at p. A hair fragment (tangent T,
// Kajiya-Kay) sees meshes' shadows too; a mesh pixel (normal n, Lambert) does not: the maps cover
// the hair, not the meshes. Returns the radiance; the irradiance-weighted V goes to `visibility`
// (1 without lit lights).
vec3 shade(vec3 p, bool hair, vec3 T_or_n, vec3 E, vec3 color, float exponent1, float exponent2,
           out float visibility) {
  vec3 radiance = vec3(0.0);
  float e_sum = 0.0, ev_sum = 0.0;
  for (uint l = 0u; l < frame.light_count; ++l) {
    vec3 L;
    const float e = light_irradiance(l, p, L);
    if (e > 0.0) {
      const float v = light_transmittance(l, p, hair);
      const vec3 brdf = hair ? kajiya_kay(T_or_n, L, E, color, exponent1, exponent2) : lambert(color, T_or_n, L);
      radiance += light_color(l) * (e * v) * brdf;
      e_sum += e;
      ev_sum += e * v;
    }
  }
  visibility = e_sum > 0.0 ? ev_sum / e_sum : 1.0;
  return radiance;
}

#endif  // HS_CAMERA_SHADING_GLSL
