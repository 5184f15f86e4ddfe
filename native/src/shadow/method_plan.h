// What a shadow method is, once, for both backends: the per-texel layout of its map, the bytes it
// stores and works in (the budget check_memory applies), and its passes in order, each with the
// name its timing is recorded under and the compute shader the device runs for it. The CPU
// (cpu/cpu_backend.cpp) runs a lambda per pass id; the Vulkan backend loops over the passes.
#pragma once

#include <cstdint>
#include <vector>

#include "core/settings.h"
#include "shadow/method.h"
#include "texel_layout_shared.h"

namespace hs {

// Sentinels of the layouts (shaders/texel_layout_shared.h: the shaders use the same values).
inline constexpr float kNoFragmentDepth = float(HS_NO_FRAGMENT_DEPTH);  // z_min / z0 nothing reached
inline constexpr float kNoOccluderDepth = float(HS_NO_OCCLUDER_DEPTH);  // opaque depth where no mesh

// Where a method's fields sit in a texel's `stride` floats; -1 where the method has no such field.
struct TexelLayout {
  int layers = 0;  // K clusters, N bins or slices, K layers; 1 for depth; 0 for exact (no texels)
  int stride = 0;  // floats per texel
  int left = -1, right = -1;  // dc, dc-fused: bin k spans [L[k], R[k]]
  int weights = -1;           // B[k]: dc, dc-fused, uniform, osm, dom (optical depth per bin / layer)
  int z_min = -1, z_max = -1;  // uniform: the texel's depth range; depth: its z_min
  int z_front = -1;            // dom: z0, the front depth the layers start at
  int bits = -1, occ_bits = 0;  // occ: where its occupancy bits start, and how many
  int node_depth = -1;          // avsm: node depths (weights: T behind each node)
  uint32_t format = 0;         // dc-plus: HS_DCPLUS_* bits (storage, occupancy, ramp)
  int clusters = -1, occupancy = -1;  // dc-plus: its cluster words, its two words of bits (or -1)

  float L(const float* t, int k) const { return t[left + k]; }
  float R(const float* t, int k) const { return t[right + k]; }
  float B(const float* t, int k) const { return t[weights + k]; }
  const float* bins(const float* t) const { return t + weights; }
};

// The layout of `method` with `layers` clusters, bins, slices or layers (VisibilityMap::layers);
// dc-plus: its `format` (VisibilityMap::format); occ: `layers` slabs and `occ_bits` bits
// (VisibilityMap::occ_bits); avsm: nodes; moments: moments; fom: Fourier terms.
inline TexelLayout texel_layout(Method method, int layers, uint32_t format = 0, int occ_bits = 0) {
  TexelLayout l;
  l.layers = layers;
  switch (method) {
    case Method::DcPlus:
      l.format = format;
      l.stride = HS_DCPLUS_STRIDE(layers, format);
      l.z_min = HS_DCPLUS_Z_MIN_AT, l.z_max = HS_DCPLUS_Z_MAX_AT, l.clusters = HS_DCPLUS_CLUSTERS_AT;
      if (format & HS_DCPLUS_OCCUPANCY) l.occupancy = HS_DCPLUS_BITS_AT(layers, format);
      break;
    case Method::Dc:
    case Method::DcFused:
      l.stride = HS_BINS_STRIDE(layers);
      l.left = HS_BINS_LEFT_AT(layers), l.right = HS_BINS_RIGHT_AT(layers), l.weights = HS_BINS_WEIGHT_AT(layers);
      break;
    case Method::Uniform:
      l.stride = HS_UNIFORM_STRIDE(layers);
      l.z_min = HS_UNIFORM_Z_MIN_AT, l.z_max = HS_UNIFORM_Z_MAX_AT, l.weights = HS_UNIFORM_WEIGHT_AT;
      break;
    case Method::Osm:
      l.stride = HS_OSM_STRIDE(layers);
      l.weights = HS_OSM_WEIGHT_AT;
      break;
    case Method::Dom:
      l.stride = HS_DOM_STRIDE(layers);
      l.z_front = HS_DOM_FRONT_AT, l.weights = HS_DOM_WEIGHT_AT;
      break;
    case Method::Depth:
      l.layers = 1, l.stride = HS_DEPTH_STRIDE;
      l.z_min = HS_DEPTH_Z_AT;
      break;
    case Method::Exact: l.layers = 0; break;
    case Method::Occ:
      l.stride = HS_OCC_STRIDE(layers, occ_bits);
      l.z_min = HS_OCC_Z_MIN_AT, l.z_max = HS_OCC_Z_MAX_AT, l.weights = HS_OCC_SLAB_AT;
      l.bits = HS_OCC_BITS_AT(layers), l.occ_bits = occ_bits;
      break;
    case Method::Avsm:
      l.stride = HS_AVSM_STRIDE(layers);
      l.node_depth = HS_AVSM_DEPTH_AT, l.weights = HS_AVSM_T_AT(layers);
      break;
    case Method::Moments:
      l.stride = HS_MOMENTS_STRIDE(layers);
      l.z_min = HS_MOMENTS_Z_MIN_AT, l.z_max = HS_MOMENTS_Z_MAX_AT, l.weights = HS_MOMENTS_B0_AT;
      break;
    case Method::Fom:
      l.stride = HS_FOM_STRIDE(layers);
      l.z_min = HS_FOM_Z_MIN_AT, l.z_max = HS_FOM_Z_MAX_AT, l.weights = HS_FOM_A_AT;
      break;
  }
  return l;
}
// The layers `settings` give `method`.
int method_layers(Method method, const Settings& settings);
// dc-plus: the HS_DCPLUS_* format bits `settings` give (0 for every other method).
uint32_t method_format(Method method, const Settings& settings);

enum class PassId {
  DepthRange,          // dc, dc-fused, uniform: nearest and farthest fragment
  ClusterMeans,        // dc: k-means step from uniform centres (W, M)
  Means,               // dc: mu = M / W
  ClusterSpread,       // dc: spread about the means (W', S)
  Bins,                // dc: bin bounds from means and spreads
  ClusterMeansSpread,  // dc-fused: W, M', Q about the initial centres in one pass
  BinsFused,           // dc-fused: means, spreads and bin bounds from those sums
  Histogram,           // dc, dc-fused: optical depth into the bins
  UniformHistogram,    // uniform: N equal bins over the depth range
  Slices,              // osm: N slices over [0, 1]
  FrontDepth,          // dom: z0
  Layers,              // dom: K layers from z0
  Depth,               // depth: nearest core fragment
  ExactCount,          // exact: fragments per texel
  ExactFill,           // exact: every fragment into its texel's list
  ExactSort,           // exact: sort each list, prefix-sum T
  // The baselines (CPU only: no device pipeline).
  OccRange,            // occ: z_min, z_max and the largest b
  OccBits,             // occ: occupancy bits and slab optical depths
  AvsmNodes,           // avsm: every fragment inserted into its texel's nodes, in raster order
  MomentsSums,         // moments: b0 and the power moments (in double), normalised
  FomSums,             // fom: the Fourier coefficients
  DcPlusRange,         // dc-plus: z_min, z_max, max b and the quantile histogram
  DcPlusCentres,       // dc-plus: initial centres
  DcPlusLloyd,         // dc-plus: a Lloyd step (the last one also sets the occupancy bits)
  DcPlusHistogram,     // dc-plus, ramp: optical depth into the bins
  DcPlusPack,          // dc-plus: the texels in the map's format
};

enum class PassKind {
  Geometry,  // a rasterization of every segment (BuildStats::geometry_passes counts these)
  PerTexel,  // a step per texel over the map
};

struct PassPlan {
  PassId id;
  PassKind kind;
  const char* name;          // in BuildStats::passes, on both backends
  const char* pipeline;      // the device's compute shader (shaders/<pipeline>.comp); nullptr: none
                             // (a baseline the device backend refuses)
  const char* pipeline_f64;  // the one to use instead with shaderFloat64; nullptr = the same
};

// Device working buffers a method needs besides the tile lists, per texel.
// dc-plus: DepthRange (z_min, z_max, max b), ClusterSums (the quantile histogram), ClusterMeans
// (mu[K], sigma[K], W[K]), ClusterCounts (n, then the bits' two words).
enum class WorkBuffer { DepthRange, ClusterSums, ClusterMeans, ClusterCounts, Texels, ExactOffsets };
struct WorkBufferPlan {
  WorkBuffer id;
  const char* name;          // names the buffer in device errors
  uint64_t bytes_per_texel;  // ExactOffsets: per texel, plus one entry
};

struct MethodPlan {
  Method method;
  TexelLayout layout;
  double bytes_per_texel = 0.0;  // of the stored map (exact: see exact_bytes_per_texel)
  // check_memory(working_bytes(n_texels), budget, budget_name) before a build allocates: the
  // CPU's working set (its per-texel arrays and the map), applied by both backends.
  uint64_t working_bytes_per_texel = 0;
  const char* budget_name = "";
  std::vector<PassPlan> passes;
  std::vector<WorkBufferPlan> buffers;

  uint64_t working_bytes(uint64_t n_texels) const { return n_texels * working_bytes_per_texel; }
  // The passes that walk the fragments (PassKind::Geometry).
  uint64_t geometry_passes() const {
    uint64_t n = 0;
    for (const PassPlan& p : passes) n += p.kind == PassKind::Geometry;
    return n;
  }
  const PassPlan& pass(PassId id) const;  // Internal error if the method has no such pass
};

MethodPlan method_plan(Method method, const Settings& settings);
// Whether every pass of `method` has a device pipeline (the baselines have none).
bool has_device_passes(Method method);

// exact: the second budget, once the fragments are counted, and the stored bytes per texel.
inline constexpr const char* kExactFragmentsBudgetName = "exact reference (every fragment)";
uint64_t exact_fragment_bytes(uint64_t n_texels, uint64_t fragments);
double exact_bytes_per_texel(uint64_t n_texels, uint64_t fragments);

}  // namespace hs
