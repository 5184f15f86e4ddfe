// The camera view's shading of its records (and of its mesh surfaces: shade_surfaces_simd),
// vectorized with Highway (one record a lane; AVX-512, AVX2, SSE4 and the portable fallback
// compiled, the best this CPU runs chosen at run time). Each lane runs the scalar resolve's IEEE
// operations in its order (cpu/camera_view.cpp's shade over LightTerms and MapLookup,
// shading::kajiya_kay), the dc and dc-fused lookups included (gathered texels); only exp and pow
// differ, vector forms built from Highway's Exp and Log, unless `ResolveMath::Libm` asks for libm's
// per lane, which makes every lane the scalar result bit for bit (Render tests, every target).
// dc-plus maps without ramps at K 4 and 8 too (dcplus_depth_simd); other methods' maps are looked
// up per lane through MapLookup. The eye-space weights of a dc or
// dc-fused eye map are vectorized here too (eye_weights_simd: a pixel's fragments a lane).
#pragma once

#include <cstddef>
#include <cstdint>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "backend/shading.h"
#include "shadow/visibility_map.h"

namespace hs::cpu {

// A hair fragment the resolve shades, as the eye-space work leaves it: its weight w = a exp(-T_front)
// and where it lies (the first point of its segment, the position along it). Only fragments that
// reach (shading::resolve_reaches) get one.
struct ShadeRecord {
  float w, t;
  uint32_t p0;
};

struct ResolveLight {
  LightTerms terms;
  glm::vec3 color;
  const MapLookup* map;  // null: V = 1
};

// What shading a record needs of its frame.
struct ResolveShading {
  const glm::vec3* world;            // the raster's points in world space, in its order
  const uint32_t* point_object;      // per point: its object's index in hair_shading
  const HairShading* hair_shading;
  size_t hair_objects;
  bool perspective;                  // shading::to_eye's operands
  glm::vec3 eye, view_direction;
  const ResolveLight* lights;
  size_t light_count;
};

enum class ResolveMath {
  Vector,  // exp and pow in vector form (Highway's Exp and Log): the fast path
  Libm,    // std::exp and std::pow per lane: the scalar resolve bit for bit (for tests)
};

// Each record's radiance (rgb: sum over lights of colour x irradiance x V x Kajiya-Kay) and its
// irradiance-weighted V (a), as the scalar resolve's shade returns them. Deterministic: a record's
// result does not depend on the others in the call.
void shade_records_simd(const ResolveShading& frame, const ShadeRecord* records, size_t count, glm::vec4* out,
                        ResolveMath math);

// A mesh surface the camera sees: its point, shading normal (shading::surface_normal) and albedo.
struct SurfacePoint {
  glm::vec3 p, n, albedo;
};

// Each point's radiance (rgb: sum over lights of colour x irradiance x V x Lambert, V of a mesh
// receiver: the maps without their opaque depths) and its irradiance-weighted V (a), as the scalar
// mesh shading's shade returns them; exp as in shade_records_simd for `math`.
void shade_surfaces_simd(const ResolveLight* lights, size_t light_count, const SurfacePoint* points, size_t count,
                         glm::vec4* out, ResolveMath math);

// The eye-space half for one pixel's n fragments (depth, a) against its dc or dc-fused eye texel
// (`texel`: L[K], R[K], B[K], the map's HS_BINS layout), a fragment a lane: T_front[j] is
// MapLookup::optical_depth(x, y, depth[j]) bit for bit and w[j] shading::resolve_weight(a[j],
// T_front[j]), bit for bit with ResolveMath::Libm, through exp_neg's vector Exp otherwise.
void eye_weights_simd(const float* texel, int K, const float* depth, const float* a, size_t n, float* T_front,
                      float* w, ResolveMath math);

// T(s) of n (texel, s) pairs of a dc-plus map (texel: y * resolution + x), a pair a lane, through
// the vector resolve's lookup: MapLookup::optical_depth bit for bit, on every target. False, with
// nothing written, where the map has no vector form (a K other than 4 and 8, ramps): the resolve
// looks those up per lane through MapLookup.
bool dcplus_depth_simd(const MapLookup& map, const uint32_t* texel, const float* s, size_t n, float* T);

// Whether shade_records_simd beats the scalar resolve on this CPU: not where its best Highway target
// is the portable one, a lane at a time through both sides of every choice.
bool resolve_simd_pays();

// The Highway target shade_records_simd runs now ("AVX3", "AVX2", ...); the targets are chosen with
// cpu/tile_raster_simd.h's force_simd_raster_target, which is process-wide.
const char* resolve_simd_target_name();

}  // namespace hs::cpu
