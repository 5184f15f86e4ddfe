// A built visibility map: per-texel data in the method's own layout, the light view it was built
// in, and the build's statistics. Lookups are backend-independent: both backends fill the same
// layout, and evaluation filters *evaluated* visibility bilinearly (never the parameters).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "core/block_stats.h"
#include "core/large_blocks.h"
#include "core/light_view.h"
#include "core/settings.h"
#include "shadow/method.h"

namespace hs {

struct PassTiming {
  std::string name;
  double ms = 0.0;
  bool geometry = false;  // one of the method's geometry passes (what "passes" counts): on the
                          // device a rasterization of every segment, on the CPU a sweep over
                          // each tile's fragments, rasterized once
  double core_ms = 0.0;   // CPU tile stages: core time summed over threads (ms is its wall share)
};

struct BuildStats {
  Method method = Method::Dc;
  std::string backend = "cpu";
  int geometry_passes = 0;
  std::vector<PassTiming> passes;   // in order; "setup" (projection and tile binning) first
  double build_ms = 0.0;            // sum of all stages, setup included
  double wall_ms = 0.0;             // the whole build as the caller waits for it, allocation included
  int rasterizations = 0;           // walks over every segment (CPU: 1, exact 2; device: per pass)
  uint64_t scratch_bytes = 0;       // CPU: per-thread tile buffers held (reused by the next build)
  uint64_t fallback_tiles = 0;      // CPU: tiles too dense for the buffer, re-rasterized per pass
  double bytes_per_texel = 0.0;     // of the stored lookup data (exact: its average)
  uint64_t fragments = 0;           // fragments per geometry pass
  uint64_t covered_texels = 0;      // texels reached by at least one fragment
  uint64_t peak_bytes = 0;          // largest working set of the build
  BlockStats block_stats;           // a device tile program's blocks (core/block_stats.h)
};

// Per-texel layouts (floats, `stride` per texel; offsets and sentinels in
// shaders/texel_layout_shared.h, read through shadow/method_plan.h):
//   dc, dc-fused: L[K], R[K], B[K]       (dropped clusters have B = 0)
//   uniform:      z_min, z_max, B[N]
//   osm:          B[N] over slices j/N .. (j+1)/N of [0, 1]
//   dom:          z0, B[K] per layer     (z0 = 2 where no fragment: never reached)
//   depth:        z_min                  (2 where no fragment)
//   occ, avsm, moments, fom: see shaders/texel_layout_shared.h and shadow/baseline_math.h
//   dc-plus:      z_min, z_max, K clusters (mu, sigma, W; fp32 or packed), occupancy bits
//   exact:        no texel array; CSR lists of (depth, T after this fragment), depth-sorted
struct VisibilityMap {
  Method method = Method::Dc;
  LightView view;
  int resolution = 0;
  int layers = 0;  // K clusters, N bins or slices, K layers; 1 for depth
  int stride = 0;
  uint32_t format = 0;  // dc-plus: HS_DCPLUS_* (texel_layout_shared.h)
  float receiver_bias = 0.0f;
  float dom_exponent = 0.0f;
  int occ_bits = 0;                   // occ: occupancy bits per texel (its layers are the slabs)
  float moment_bias = 0.0f;           // moments: the lookup's bias and overestimation (settings)
  float moment_overestimation = 0.0f;
  float dom_layer_end[8] = {};  // dom: the layer ends D_k for span 1 (set_dom_exponent), once per map
  LargeVector<float> texels;  // reused storage (core/large_blocks.h): no fresh pages per build
  std::vector<uint32_t> exact_offsets;  // resolution^2 + 1
  LargeVector<float> exact_depth;       // sorted per texel
  LargeVector<float> exact_optical_depth;  // T just after each fragment (prefix sum, in double)
  LargeVector<float> opaque_depth;         // per texel, where meshes block all light; empty = no meshes (reused storage)
  BuildStats stats;
  // Set while the backend that built the map still holds its own copy of it (during one frame, see
  // Backend::begin_frame), so that frame's camera view can use that copy. Opaque to everyone but
  // that backend, which recognises its own maps by `owner`.
  struct Residency {
    const void* owner = nullptr;
    uint64_t id = 0;
  } residency;

  // dom: the exponent of the layer distribution, and the layer ends from it (`layers` set first).
  void set_dom_exponent(float exponent);

  // Optical depth T(s) of texel (x, y) at normalised depth s (no bias applied here).
  float texel_optical_depth(int x, int y, float s) const;
  // V at a world point: projected, biased by receiver_bias, bilinear over the 4 nearest texels.
  // Points off the map or in front of the near plane are unshadowed (V = 1).
  // `with_opaque` = false leaves meshes out (hair transmittance only): mesh receivers use it, since
  // the map covers the hair, not the meshes, and mesh self-shadowing would stop at its border.
  float transmittance(const glm::vec3& p, bool with_opaque = true) const;
  // Batch form for arrays of receivers; parallel, deterministic.
  void transmittance(const glm::vec3* points, size_t count, float* out) const;
};

// One map's lookup with what is constant per map resolved once (its layout, the method's decode,
// the texel pointers), for the camera view's per-fragment use: VisibilityMap::texel_optical_depth
// and transmittance bit for bit (ShadowMethods.MapLookupMatchesTheMapBitForBit, every method),
// without re-deriving the layout and switching on the method per texel. dc and dc-fused, the
// defaults of the light maps and the eye-space clustering, get the kernel instantiated for their K;
// dc-plus without ramps (its default) gets its K and format as constants, decoded straight from the
// texel's words, with the flat parts of each cluster's CDF taken as the 0 or 1 the table returns there.
// Holds pointers into the map: valid while the map lives and
// its storage is not reallocated.
class MapLookup {
 public:
  explicit MapLookup(const VisibilityMap& map);
  // T(s) of texel (x, y): VisibilityMap::texel_optical_depth.
  float optical_depth(int x, int y, float s) const {
    return (this->*optical_depth_)(size_t(y) * size_t(resolution_) + size_t(x), s);
  }
  LightSample project(const glm::vec3& p) const { return map_->view.project(p); }
  // VisibilityMap::transmittance of the receiver projected to `ls`.
  float transmittance(const LightSample& ls, bool with_opaque = true) const {
    return (this->*transmittance_)(ls, with_opaque);
  }
  float transmittance(const glm::vec3& p, bool with_opaque = true) const { return transmittance(project(p), with_opaque); }

  // What a vectorized lookup (cpu/camera_resolve_simd.cpp) needs to run the same kernel: K where the
  // map is dc or dc-fused (texel::optical_depth_bins over L[K], R[K], B[K]), else 0.
  int bins_k() const { return bins_k_; }
  // K and the format where the map is dc-plus without ramps (the formats with a MapLookup kernel,
  // dcplus_depth_words), else 0: a vectorized lookup runs that kernel from the texel's words and
  // the CDF table.
  int dcplus_k() const { return dcplus_k_; }
  uint32_t dcplus_format() const { return dcplus_format_; }
  const float* cdf_table() const { return cdf_; }
  const LightView& view() const { return map_->view; }
  int resolution() const { return resolution_; }
  float receiver_bias() const { return receiver_bias_; }
  const float* texels() const { return texels_; }
  const float* opaque() const { return opaque_; }  // null without meshes

 private:
  template <int K>
  float bins_depth(size_t texel, float s) const;
  template <int K, uint32_t kFormat>
  float dcplus_depth(size_t texel, float s) const;
  template <int K, uint32_t kFormat>
  float dcplus_transmittance(const LightSample& ls, bool with_opaque) const;
  template <int K>
  void select_dcplus(uint32_t format);
  float generic_depth(size_t texel, float s) const;
  template <int K>
  float bins_transmittance(const LightSample& ls, bool with_opaque) const;
  float generic_transmittance(const LightSample& ls, bool with_opaque) const;

  const VisibilityMap* map_;
  int resolution_;
  float receiver_bias_;
  const float* texels_;
  const float* opaque_;  // null without meshes
  const float* cdf_;     // texel::gaussian_cdf_table()
  int bins_k_ = 0;
  int dcplus_k_ = 0;
  uint32_t dcplus_format_ = 0;
  float (MapLookup::*optical_depth_)(size_t, float) const;
  float (MapLookup::*transmittance_)(const LightSample&, bool) const;
};

}  // namespace hs
