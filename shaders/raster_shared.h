// Layouts shared by the light-view compute shaders and the Vulkan backend (C++): the projected
// points, the descriptor bindings, and the push constants of every pass. This file compiles as
// GLSL (included by shaders/*.comp) and as C++ (included by native/src/vulkan/); every struct is
// std430-compatible by construction (scalars only, no vec3) and its C++ size is static_asserted.
#ifndef HS_RASTER_SHARED_H
#define HS_RASTER_SHARED_H

#include "shared_lang.h"

#ifdef __cplusplus
#include <cstdint>
namespace hs::gpu {
using uint = uint32_t;
#endif

// Texels per tile side: one 16x16 workgroup owns one tile (hs::cpu::kTileSize is this value).
#define HS_TILE_SIZE 16
// Segments staged in shared memory per batch (a StagedSegment is 88 bytes: 11 KiB, under the 16 KiB
// that Vulkan guarantees).
#define HS_SEGMENT_BATCH 128
// Segments per iteration of a tile's inner loop (unrolled): the loop's back-edges per tile are
// entries / HS_SEGMENT_UNROLL + 2 entries / HS_SEGMENT_BATCH.
#define HS_SEGMENT_UNROLL 8

// Tile programs (dc_tiles.comp): one 8x8 workgroup per block of a tile, staging HS_BLOCK_BATCH
// segments at a time (one per invocation) and keeping the block's fragments (a float depth and a
// float b each: 8 bytes) in shared memory, up to the permutation's capacity: 3328 fit 32 KiB
// (lavapipe's maxComputeSharedMemorySize) beside the staged segments and the lists' offsets,
// 5376 fit 48 KiB (what discrete GPUs give a workgroup without opting in).
#define HS_BLOCK_SIDE 8
#define HS_BLOCK_BATCH 64
#define HS_BLOCK_FRAGMENTS_32K 3328
#define HS_BLOCK_FRAGMENTS_48K 5376

// Descriptor set 0: every pass of a build sees the same buffers; each shader declares the ones it
// uses. Unused bindings hold a small placeholder buffer.
#define HS_BINDING_POINTS 0          // GpuPoint[points]
#define HS_BINDING_SEGMENTS 1        // uint[segments]: first point of each segment (joins p and p + 1)
#define HS_BINDING_TILE_OFFSETS 2    // uint[tiles + 1]: CSR offsets into the tile lists
#define HS_BINDING_TILE_SEGMENTS 3   // uint[entries]: segment indices per tile, ascending
#define HS_BINDING_CDF 4             // float[1025]: texel::gaussian_cdf_table()
#define HS_BINDING_OPAQUE_DEPTH 5    // float[texels]: mesh depth + mesh_bias; hair behind it is dropped
#define HS_BINDING_TILE_FRAGMENTS 6  // uint[workgroups]: fragments rasterized per tile (first geometry pass),
                                     // per block in a tile program
#define HS_BINDING_DEPTH_RANGE 7     // float[2 texels]: (z_min, z_max) per texel
#define HS_BINDING_SUMS 8            // float[texels * acc * K]: per-cluster sums, the CPU's layout
#define HS_BINDING_MEANS 9           // float[texels * K]: cluster means mu_k
#define HS_BINDING_CLUSTER_COUNT 10  // uint[texels]: non-empty clusters per texel
#define HS_BINDING_TEXELS 11         // float[texels * stride]: the VisibilityMap layout, read back as is
#define HS_BINDING_EXACT_OFFSETS 12  // uint[texels + 1]: exact: fragment counts, then CSR offsets
#define HS_BINDING_EXACT_DEPTH 13    // float[fragments]: exact: depths, sorted per texel by the sort pass
#define HS_BINDING_EXACT_T 14        // float[fragments]: exact: b, then T just after each fragment
// Setup on the device (projection and tile binning, bin_*.comp), before the passes above:
#define HS_BINDING_STRAND_POINTS 15  // GpuStrandPoint[points]: world position, radius, opacity
#define HS_BINDING_PROJECTION 16     // GpuProjection: world -> raster of this build
#define HS_BINDING_TILE_COUNTS 17    // uint[tiles + 3]: entries per tile, then fill cursors; then
                                     // the total entries, the densest tile's count, an overflow flag
// Meshes on the device (mesh_*.comp): setup, binned like the segments (their own tile lists, in
// their own descriptor set), then rasterized per tile.
#define HS_BINDING_MESH_VERTICES 18  // GpuMeshVertex[vertices]
#define HS_BINDING_MESH_INDICES 19   // uint[3 triangles]
#define HS_BINDING_SCREEN_TRIANGLES 20  // GpuScreenTriangle[2 triangles]: after near-plane clipping
#define HS_BINDING_SURFACE 21        // GpuSurface[pixels]: the meshes' visibility buffer
#define HS_BINDING_STATUS 22         // uint[HS_STATUS_WORDS]: the HS_STATUS_* counters below
#define HS_BINDING_SPILL 23          // vec2[spill_capacity]: tile programs: (depth, b) of the blocks whose
                                     // fragments do not fit shared memory, each in the region it reserved
#define HS_BINDING_COUNT 24          // the light views' pipeline layout
// The camera view's layout extends it (camera_shared.h): bindings 0..23 as above over the camera
// raster, then these.
#define HS_BINDING_POINT_OBJECT 24   // uint[points]: hair object of each point
#define HS_BINDING_HAIR_OBJECTS 25   // GpuHairObject[objects]
#define HS_BINDING_LIGHTS 26         // GpuLight[lights]
#define HS_BINDING_LIGHT_TEXELS 27   // float[]: every light's VisibilityMap::texels and opaque_depth
#define HS_BINDING_LIGHT_EXACT 28    // uint[]: exact lights' CSR offsets, depths and T (float bits)
#define HS_BINDING_FRAME 29          // GpuFrame
#define HS_BINDING_IMAGE 30          // float[8 pixels]: HS_IMAGE_* channels per pixel
#define HS_CAMERA_BINDING_COUNT 31   // lavapipe allows 32 per stage

// HS_BINDING_STATUS, a build's counters (zero at its start). Every rasterizing pass:
#define HS_STATUS_LOOPS_CUT 0        // invocations whose loops the driver ended early (refused)
// Tile programs, per 8x8 block on the raster: where it kept its fragments, and the spill buffer.
#define HS_STATUS_BLOCKS_REWALKED 1  // blocks that re-walked the segments per pass
#define HS_STATUS_BLOCK_PEAK 2       // the fullest block's fragments
#define HS_STATUS_BLOCKS_SPILLED 3   // blocks whose lists went to the spill buffer
#define HS_STATUS_SPILL_CURSOR 4     // fragments of the spill buffer reserved so far
#define HS_STATUS_SPILL_WANTED 5     // fragments of every block that did not fit shared memory
#define HS_STATUS_BLOCKS_SHARED 6    // blocks whose lists fit shared memory
#define HS_STATUS_WORDS 8
// Tries of a block's compare-and-swap on the spill cursor before it re-walks instead (each failed
// try means another block reserved in between: a bound on the loop, not a limit on the spill).
#define HS_SPILL_TRIES 64

// PassParams::flags
#define HS_FLAG_COUNT_FRAGMENTS 1u   // write HS_BINDING_TILE_FRAGMENTS
#define HS_FLAG_OPAQUE_DEPTH 2u      // test fragments against HS_BINDING_OPAQUE_DEPTH
#define HS_FLAG_EXACT 4u             // camera resolve: the eye-space map is exact's CSR lists
#define HS_FLAG_BIN_TRIANGLES 8u     // bin_tiles: bin screen triangles, not segments
#define HS_FLAG_MESH_LIGHT 16u       // mesh_raster: write a light's opaque depth (depth + mesh_bias)
#define HS_FLAG_DCPLUS_BITS 32u      // dcplus_lloyd: the last step, which sets the occupancy bits
#define HS_FLAG_DCPLUS_FRONT_CELLS 64u  // dcplus_lloyd: ... in cells widening toward the back

// A point of a strand in light-view terms: hs::cpu::ProjectedPoint, field for field (24 bytes,
// scalar alignment, so the host uploads the CPU's projected points unchanged).
struct GpuPoint {
  float x;        // texel coordinates
  float y;
  float depth;    // normalised linear depth
  float inv_z;    // 1 / view distance (1 under an orthographic light)
  float width;    // projected strand width in texels
  float opacity;  // strand opacity times opacity_scale, in [0, 1]
};
HS_SHARED_SIZE(GpuPoint, 24)

// Push constants of every pass (88 bytes; Vulkan guarantees 128).
struct PassParams {
  int width;          // raster size in texels
  int height;
  int tiles_x;        // tiles per row: tile = tile_y * tiles_x + tile_x
  int layers;         // K clusters (dc), N bins (uniform), N slices (osm), K layers (dom)
  uint flags;         // HS_FLAG_*
  float sigma;        // Gaussian sigma of the strand prefilter, in texels (kernel_width)
  float support;      // 3 sigma: the footprint's reach beyond the strand, in texels
  float init_scale;   // dc: initial centres scaled toward z_min (Settings::init_scale)
  float dom_layer_end[HS_MAX_K];  // dom: D_k of texel::dom_layer_end for span 1, computed on the host
                                  // so both backends cut layers at the same depths (std::pow and
                                  // GLSL pow may differ in the last bit)
  int occ_bits;       // occ: occupancy bits per texel (layers holds its slabs)
  float occ_threshold;  // occ: a fragment sets its bit when b > this x the texel's largest b
  int init_slices;    // dc-plus: the quantile histogram's slices (0: uniform centres)
  uint format;        // dc-plus: HS_DCPLUS_* (texel_layout_shared.h)
  uint block_fragments;  // tile programs: a lower fragment budget per block (tests); 0: the capacity
  uint spill_capacity;   // tile programs: fragments HS_BINDING_SPILL holds (0: none, blocks re-walk)
  int lloyd_steps;       // dc-plus's tile program: the Lloyd steps (the dispatch per pass: a pass each)
};
HS_SHARED_SIZE(PassParams, 92)

// A strand point as the host uploads it (Strands: position, radius, opacity).
struct GpuStrandPoint {
  float x, y, z;
  float radius;
  float opacity;
};
HS_SHARED_SIZE(GpuStrandPoint, 20)

// How bin_project.comp maps world points into the raster: a light view (light_point of
// projection_shared.h, mode HS_PROJECT_LIGHT) or the camera (camera_point, mode HS_PROJECT_CAMERA).
#define HS_PROJECT_LIGHT 0u
#define HS_PROJECT_CAMERA 1u
struct GpuProjection {
  float view[16];      // world -> view, column-major (glm)
  uint mode;
  uint perspective;
  float scale;         // light: texels per unit (of tan angle); camera: scale_x
  float scale_y;       // camera
  float center_x, center_y;  // light
  float offset_x, offset_y;  // camera
  int resolution;      // light: the map's side
  int height;          // camera: image height (flip_y)
  uint flip_y;         // camera
  float clip_start, clip_end;  // camera: points outside are off-raster
  float near_z, far_z;
  float opacity_scale;
  uint point_count;
  uint segment_count;
  float support;       // 3 sigma of the prefilter, in texels (binning)
  uint clip_triangles; // mesh_setup: clip at clip_start (perspective, or the camera's ortho clip)
  float mesh_bias;     // mesh_raster under HS_FLAG_MESH_LIGHT: added to the opaque depth
  uint pad0;
};
HS_SHARED_SIZE(GpuProjection, 152)

// A mesh vertex (the camera view reads normal and colour too).
struct GpuMeshVertex {
  float px, py, pz;
  float nx, ny, nz;  // zero: flat (the face normal)
  float r, g, b;
};
HS_SHARED_SIZE(GpuMeshVertex, 36)

// cpu::SurfaceSample without view_z.
struct GpuSurface {
  uint triangle;  // HS_NO_TRIANGLE where none
  float depth;    // normalised depth; > 1 where none
  float b1, b2;
};
HS_SHARED_SIZE(GpuSurface, 16)
#define HS_NO_TRIANGLE 0xffffffffu

// One triangle after near-plane clipping, projected (screen_triangle of triangle_raster_shared.h).
struct GpuScreenTriangle {
  float x0, x1, x2, y0, y1, y2;
  float q0, q1, q2;      // 1 / z (perspective) or 1
  float dq0, dq1, dq2;   // depth * q
  float b1q0, b1q1, b1q2, b2q0, b2q1, b2q2;
  float min_y, max_y;
  uint triangle;         // the source triangle
  uint valid;            // 0: clipped away, off-screen or not finite
};
HS_SHARED_SIZE(GpuScreenTriangle, 88)

#ifdef __cplusplus
}  // namespace hs::gpu
#endif

#endif  // HS_RASTER_SHARED_H
