// The camera view's "resolve" pass: the resolve and composite of camera_resolve_shared.h (the CPU's
// too, cpu/camera_view.cpp) in one geometry pass over the camera raster. Each invocation owns one pixel: it walks the tile's
// hair fragments, weights each by its transmittance from the camera, w = a exp(-T(d)), read from
// the eye-space map the dc-fused (or exact) passes left in HS_BINDING_TEXELS (or the exact
// lists), shades it (Kajiya-Kay times each light's V), then shades the pixel's mesh surface and
// composites hair over mesh into HS_BINDING_IMAGE. No atomics: one owner per pixel.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"
#include "camera_shading.glsl"
#include "camera_resolve_shared.h"

layout(std430, set = 0, binding = HS_BINDING_TEXELS) readonly buffer EyeTexelsBuffer { float eye_texels[]; };
layout(std430, set = 0, binding = HS_BINDING_EXACT_OFFSETS) readonly buffer EyeExactOffsetsBuffer {
  uint eye_exact_offsets[];
};
layout(std430, set = 0, binding = HS_BINDING_EXACT_DEPTH) readonly buffer EyeExactDepthBuffer {
  float eye_exact_depth[];
};
layout(std430, set = 0, binding = HS_BINDING_EXACT_T) readonly buffer EyeExactTBuffer { float eye_exact_t[]; };
layout(std430, set = 0, binding = HS_BINDING_STRAND_POINTS) readonly buffer StrandPointsBuffer {
  GpuStrandPoint strand_points[];
};
layout(std430, set = 0, binding = HS_BINDING_POINT_OBJECT) readonly buffer PointObjectBuffer {
  uint point_object[];
};
layout(std430, set = 0, binding = HS_BINDING_HAIR_OBJECTS) readonly buffer HairObjectsBuffer {
  GpuHairObject hair_objects[];
};
layout(std430, set = 0, binding = HS_BINDING_SURFACE) readonly buffer SurfaceBuffer { GpuSurface surface[]; };
layout(std430, set = 0, binding = HS_BINDING_MESH_VERTICES) readonly buffer MeshVerticesBuffer {
  GpuMeshVertex mesh_vertices[];
};
layout(std430, set = 0, binding = HS_BINDING_MESH_INDICES) readonly buffer MeshIndicesBuffer {
  uint mesh_indices[];
};
layout(std430, set = 0, binding = HS_BINDING_IMAGE) writeonly buffer ImageBuffer { float image[]; };

// The owned pixel's eye-space map: K bins (clustered) or a CSR list (sorted).
int g_K;
float g_L[HS_MAX_K], g_R[HS_MAX_K], g_B[HS_MAX_K];
uint g_begin, g_end;
// Sums over its fragments.
ResolveSums g_sums;

// T in front of depth d from the camera.
float front_optical_depth(float d) {
  if ((params.flags & HS_FLAG_EXACT) == 0u) return optical_depth_bins(g_L, g_R, g_B, g_K, d);
  // Strictly in front: the sorted reference composites over the fragments before this one.
  uint lo = g_begin, hi = g_end;
  [[unroll]] for (int step = 0; step < 32; ++step)  // unrolled: no loop back-edges (llvmpipe)
    if (lo < hi) {
      const uint mid = lo + (hi - lo) / 2u;
      if (eye_exact_depth[mid] < d) lo = mid + 1u;
      else hi = mid;
    }
  return lo == g_begin ? 0.0 : eye_exact_t[lo - 1u];
}

vec3 world_point(uint i) { return vec3(strand_points[i].x, strand_points[i].y, strand_points[i].z); }

void visit(Fragment f) {
  const float T_front = front_optical_depth(f.depth);
  if (!resolve_reaches(g_sums, T_front, f.b, f.depth, frame.resolve_cutoff)) return;
  const float w = resolve_weight(f.a, T_front);
  const vec3 A = world_point(f.first_point), B = world_point(f.first_point + 1u);
  const vec3 P = A + f.t * (B - A);
  const vec3 T = normalize(B - A);
  const uint o = point_object[f.first_point];
  const vec3 color = vec3(hair_objects[o].color_r, hair_objects[o].color_g, hair_objects[o].color_b);
  float visibility;
  const vec3 radiance =
      shade(P, true, T, to_eye(P), color, hair_objects[o].exponent1, hair_objects[o].exponent2, visibility);
  resolve_add(g_sums, w, radiance, frame.ambient, color, visibility);
}

vec3 mesh_vertex_position(uint v) { return vec3(mesh_vertices[v].px, mesh_vertices[v].py, mesh_vertices[v].pz); }
vec3 mesh_vertex_normal(uint v) { return vec3(mesh_vertices[v].nx, mesh_vertices[v].ny, mesh_vertices[v].nz); }

void main() {
  const bool owner = owns_texel();
  const uint pixel = owner ? owned_texel_index() : 0u;
  const int K = params.layers;
  g_K = owner ? K : 0;
  g_begin = 0u, g_end = 0u;
  const bool exact = (params.flags & HS_FLAG_EXACT) != 0u;
  const bool hair = owner && frame.has_hair != 0u;
  if (hair && exact) g_begin = eye_exact_offsets[pixel], g_end = eye_exact_offsets[pixel + 1u];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    const bool used = hair && !exact && k < K;
    const uint t = pixel * uint(HS_BINS_STRIDE(K));
    g_L[k] = used ? eye_texels[t + uint(HS_BINS_LEFT_AT(K) + k)] : 0.0;
    g_R[k] = used ? eye_texels[t + uint(HS_BINS_RIGHT_AT(K) + k)] : 0.0;
    g_B[k] = used ? eye_texels[t + uint(HS_BINS_WEIGHT_AT(K) + k)] : 0.0;
  }
  g_sums = resolve_sums();
  if (frame.has_hair != 0u) rasterize_tile();  // uniform: the frame is the same for every invocation
  if (!owner) return;

  float T_total;
  if (exact) T_total = g_end > g_begin ? eye_exact_t[g_end - 1u] : 0.0;
  else T_total = optical_depth_bins(g_L, g_R, g_B, g_K, 2.0);
  const ResolvedHair resolved = resolve_hair(g_sums, T_total);

  // Mesh: the visible surface from the host's visibility buffer, shaded here.
  const GpuSurface s = surface[pixel];
  const bool mesh = s.triangle != HS_NO_OFFSET && s.depth <= 1.0;
  vec3 mesh_rgb = vec3(0.0);
  float mesh_vis = 1.0;
  if (mesh) {
    const uint i0 = mesh_indices[3u * s.triangle], i1 = mesh_indices[3u * s.triangle + 1u],
               i2 = mesh_indices[3u * s.triangle + 2u];
    const vec3 P0 = mesh_vertex_position(i0), P1 = mesh_vertex_position(i1), P2 = mesh_vertex_position(i2);
    const vec3 p = surface_point(P0, P1, P2, s.b1, s.b2);
    const vec3 n = surface_normal(P0, P1, P2, mesh_vertex_normal(i0), mesh_vertex_normal(i1), mesh_vertex_normal(i2),
                                  s.b1, s.b2, to_eye(p));
    const vec3 albedo = vec3(mesh_vertices[i0].r, mesh_vertices[i0].g, mesh_vertices[i0].b);
    mesh_rgb = shade(p, false, n, vec3(0.0), albedo, 0.0, 0.0, mesh_vis) + frame.ambient * albedo;
  }

  // Composite: hair over the meshes over a transparent background.
  const CompositedPixel c = composite(resolved, mesh, mesh_rgb, mesh_vis, s.depth, frame.clip_start, frame.clip_range);
  const uint o = pixel * uint(HS_IMAGE_STRIDE);
  image[o + 0u] = c.rgb.r;
  image[o + 1u] = c.rgb.g;
  image[o + 2u] = c.rgb.b;
  image[o + HS_IMAGE_A] = c.a;
  image[o + HS_IMAGE_DEPTH] = c.z;
  image[o + HS_IMAGE_HAIR_ALPHA] = resolved.alpha;
  image[o + HS_IMAGE_VISIBILITY] = c.visibility;
  image[o + 7u] = 0.0;
}
