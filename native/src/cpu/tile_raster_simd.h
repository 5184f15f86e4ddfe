// The SIMD form of rasterize_tile_into (cpu/tile_fragments.h), written with Highway and compiled
// for several instruction sets (AVX-512, AVX2, SSE4 and Highway's portable fallback:
// SCALAR with GCC before 12.3, EMU128 otherwise); the best one this CPU
// supports is chosen at run time. It gives the same fragments, bit for bit and in the same order,
// as rasterize_tile_into_scalar (the tests compare every compiled target against it).
#pragma once

#include <cstdint>
#include <vector>

#include "cpu/tile_fragments.h"

namespace hs::cpu {

bool rasterize_tile_into_simd(const SegmentRaster& raster, uint32_t tile, TileFragments& out);
// rasterize_band_into_scalar's SIMD form (cpu/tile_fragments.h).
bool rasterize_band_into_simd(const SegmentRaster& raster, uint32_t tile, int bx0, int by0, int bx1, int by1,
                              TileFragments& out);

// rasterize_tile_into and rasterize_band_into run the SIMD form unless told to run the scalar reference, here or by
// HS_RASTER=scalar in the environment (read once, at the first call), or unless the CPU has only
// Highway's portable target, which is slower than the reference. For tests and benchmarks.
void set_scalar_raster(bool scalar);
bool scalar_raster();

// The Highway targets (HWY_AVX2, ... bits) compiled into rasterize_tile_into_simd that this CPU
// runs, best first.
std::vector<int64_t> simd_raster_targets();
// Makes rasterize_tile_into_simd run `target` (one of simd_raster_targets()), or the best again
// for 0. For tests and benchmarks: it changes Highway's choice for the whole process, so call it
// while nothing rasterizes.
void force_simd_raster_target(int64_t target);
// The name of the target rasterize_tile_into_simd runs now ("AVX2", "AVX3", ...).
const char* simd_raster_target_name();
const char* simd_target_name(int64_t target);

}  // namespace hs::cpu
