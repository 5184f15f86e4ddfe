// One build on the device (a light's visibility map, or the camera view): its buffers, its
// descriptor sets from one pool, and its passes recorded by one GpuPassRunner, with the setup
// steps every build shares (strands binned into tiles, meshes rasterized) and a method's passes
// from its plan (shadow/method_plan.h). Reads of device results go through download(), which
// first submits and waits for what is recorded: those are a build's only waits.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "core/projection.h"
#include "core/settings.h"
#include "core/strands.h"
#include "shadow/method_plan.h"
#include "shadow/visibility_map.h"
#include "vulkan/gpu_passes.h"
#include "vulkan/vulkan_backend.h"

namespace hs::vk {

class VulkanBackend;

// The pipeline the device runs for a planned pass (the shaderFloat64 variant where it has one).
const char* pass_pipeline(const PassPlan& pass, bool float64);

// What raster_meshes fills.
enum class MeshTarget {
  LightOpaqueDepth,  // a light's opaque depth: nearest surface + mesh_bias, 3e38 where none
  CameraSurface,     // the camera's visibility buffer (surface) and its normalised depth
};

// Mesh triangles already on the device.
struct DeviceMeshes {
  const Buffer& vertices;  // GpuMeshVertex[]
  const Buffer& indices;   // 3 per triangle
  uint64_t triangles;
};

class GpuBuild {
 public:
  // `grid`: the raster the passes dispatch over; `memory_limit`: the tile lists' limit.
  GpuBuild(VulkanBackend& backend, TileGrid grid, uint64_t memory_limit, const std::atomic<bool>* cancel,
           BuildStats& stats);
  GpuBuild(const GpuBuild&) = delete;
  GpuBuild& operator=(const GpuBuild&) = delete;

  const Device& device() const { return dev_; }
  BuildBuffers& buffers() { return buf_; }
  const Buffer& add(int binding, const std::string& name, uint64_t bytes) { return buf_.add(dev_, binding, name, bytes); }
  const Buffer& add_filled(int binding, const std::string& name, const void* data, uint64_t bytes) {
    return buf_.add_filled(dev_, binding, name, data, bytes);
  }
  GpuPassRunner& run() { return run_; }
  // The passes recorded next see the build's buffers as bound now (the light layout, or with
  // `camera` the camera view's).
  void bind_buffers(bool camera = false);
  // Submits and waits for the recorded passes, then copies `bytes` of `src` to the host.
  void download(const Buffer& src, void* data, uint64_t bytes);
  void finish() { run_.finish(); }

  // The setup passes: `hair` packed and uploaded (once per frame), projected by `projection` into
  // a width x height raster and binned into tiles ("project", "bin count", "bin offsets", "bin
  // fill", "bin sort"), leaving bindings 0..4 as the passes read them. The SegmentRaster
  // constructor's checks and errors, and the memory limit on its lists.
  DeviceTiles bin_on_device(const std::vector<const Strands*>& hair, const gpu::GpuProjection& projection, int width,
                            int height, float kernel_width);
  // The CPU's rasterize_triangles on the device ("mesh setup", "mesh bin ...", "mesh raster") in
  // its own tile lists, into `opaque_depth` and, for the camera, `surface`.
  void raster_meshes(const DeviceMeshes& meshes, const RasterProjection& projection, float clip_z, float mesh_bias,
                     MeshTarget target, const Buffer& opaque_depth, const Buffer* surface);
  // Refuses (Unsupported) lists whose densest tile would run past the driver's loop limit;
  // `per_entry`: loop back-edges a pass adds per segment of a tile.
  void check_densest_tile(const DeviceTiles& tiles, uint64_t own_loops, uint64_t per_entry);
  // `method`'s plan: the CPU's budget check, its buffers, its passes over the raster bound now,
  // leaving the results on the device. Fills map's layout fields, bytes_per_texel and, for exact,
  // exact_offsets. After allow_tile_programs(), dc, dc-fused and dc-plus run as the backend's tile program
  // where it has one and the densest tile's walks fit the driver's loop limit.
  void run_method(Method method, const Settings& settings, const gpu::PassParams& params, uint64_t budget,
                  VisibilityMap& map);
  // Light maps only: the camera view's eye-space passes leave sums that its resolve reads.
  void allow_tile_programs() { tile_programs_ = true; }

 private:
  // "bin count", "bin offsets", "bin fill", "bin sort" (names after `prefix`) over `items`
  // segments (flags 0) or screen triangles (HS_FLAG_BIN_TRIANGLES) already in `buf`: the tile
  // lists into buf's bindings, their size into `tiles`.
  void bin_items(BuildBuffers& buf, DeviceTiles& tiles, uint64_t items, uint32_t flags, const std::string& prefix);
  void bind(const BuildBuffers& buf, bool camera);
  // `sweeps`: the program's passes after its first walk (its sweeps, or its walks where a block
  // re-walks).
  bool tile_program_fits_loops(const VulkanBackend::TileProgram& program, uint64_t sweeps) const;

  VulkanBackend& backend_;
  const Device& dev_;
  uint64_t limit_;
  DescriptorPool pool_;            // before the sets it frees
  std::deque<DescriptorSet> sets_;  // alive until the build's last submission
  Buffer placeholder_;             // bound where a build has no buffer
  BuildBuffers buf_;
  std::deque<BuildBuffers> scratch_;  // the meshes' own tile lists, alive as long as the build
  GpuPassRunner run_;
  uint32_t densest_ = 0;       // segments in the fullest tile of the hair's lists
  bool tile_programs_ = false;
};

}  // namespace hs::vk
