// The Vulkan backend: the CPU backend's passes (cpu/cpu_backend.cpp) as compute dispatches, one to
// one, with the same names (shadow/method_plan.h), the same kernels (shaders/*_shared.h, the text
// the CPU runs too) and the same VisibilityMap layout, read back to the host so that lookup
// and evaluation stay shared. What runs where:
//   host:  light-view fit, packing the strands and meshes, exact's prefix of offsets; timed into
//          "setup" / "mesh depth", uploads included
//   GPU:   projection and 16x16 tile binning, as SegmentRaster does them ("project", "bin count",
//          "bin offsets", "bin fill", "bin sort": passes the CPU has as part of its "setup"), then
//          every geometry pass (one workgroup per tile, one invocation per texel, segments in the
//          tile's order: no atomics, the CPU's summation order) and every per-texel step
//          ("means", "bins", exact's "sort"), each timed with GPU timestamps; a build is
//          recorded into one command buffer and waited on only where the host must read a
//          result (tile list sizes, exact's fragment counts, the map: gpu_build.h)
//   then:  "readback" of the map (host-timed), a pass the CPU does not have
// The camera view (camera_view.cpp) runs the CPU's camera view (cpu/camera_view.cpp) the same way: the eye-space
// passes of the OIT method over the camera raster, then one resolve pass that shades, blends and
// composites every pixel (shaders/camera_resolve.comp).
#pragma once

#include <atomic>
#include <deque>
#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "backend/backend.h"
#include "core/projection.h"
#include "raster_shared.h"
#include "shadow/visibility_map.h"

namespace hs::vk {

class Device;
class Buffer;
class PipelineLayout;
class ComputePipeline;
class DescriptorSet;
class GpuBuild;
enum class DeviceChoice;

class VulkanBackend final : public Backend {
 public:
  // Creates a device of the kind `choice` allows. Throws hs::Error(Unsupported) naming what is
  // missing: the loader, a driver, or a suitable device.
  static std::unique_ptr<VulkanBackend> create(DeviceChoice choice);
  VulkanBackend(const VulkanBackend&) = delete;
  VulkanBackend& operator=(const VulkanBackend&) = delete;
  ~VulkanBackend() override;

  const char* name() const override { return "vulkan"; }

  // Builds one light's visibility map like the CPU backend (same checks, same errors, same
  // layout); stats.backend is "vulkan". Also throws hs::Error(OutOfMemory) naming the buffer that
  // did not fit on the device, and DeviceLostError (backend/backend.h) when the device is lost: the
  // backend is then unusable and the caller should rebuild on the CPU.
  VisibilityMap build_visibility(const BuildRequest& request) override;
  bool supports(Method method) const override;

  // A frame: between begin_frame() and end_frame(), the maps build_visibility makes keep their
  // device buffers (VisibilityMap::residency), and camera_view copies them on the device
  // instead of uploading the host copies again; strands are packed and uploaded once for all the
  // builds over them. end_frame() frees it all; so do the next begin_frame() and the destructor.
  void begin_frame() override;
  void end_frame() override;
  struct ResidentMap {
    std::unique_ptr<Buffer> texels, opaque;                      // texels: null for exact
    std::unique_ptr<Buffer> exact_offsets, exact_depth, exact_t;  // exact only
  };
  // The device copy of a map built in this frame, or nullptr.
  const ResidentMap* resident(const VisibilityMap& map) const;

  // The CPU's camera view on the device: fills the same images, timings and camera_stats
  // (backend "vulkan"). Throws like build_visibility, and Unsupported where the device allows
  // fewer storage buffers per stage than the camera view binds (HS_CAMERA_BINDING_COUNT).
  void camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out) override;

  // The setup passes alone over a light view, read back: what the CPU's SegmentRaster holds for the
  // same inputs (tests compare the two).
  struct BinnedLists {
    std::vector<gpu::GpuPoint> points;
    std::vector<uint32_t> tile_offsets, tile_segments;
  };
  BinnedLists bin_light_view(const std::vector<const Strands*>& hair, const LightView& view, const Settings& settings);

  // dc's, dc-fused's and dc-plus's light maps run as one tile program (shaders/dc_tiles.comp,
  // shaders/dcplus_tiles.comp) where the
  // device's shared memory holds one (32 or 48 KiB) and its loop limit allows the walks; else,
  // and with `enabled` false, as a dispatch per pass of the plan. `block_fragments` (tests): a
  // lower budget of fragments per 8x8 block, so that blocks spill (0: the shader's capacity).
  // `spill_fragments` (tests): at most this many fragments of the spill buffer, so that blocks
  // re-walk (0: none; the default: as much as spill_buffer() holds).
  struct TilePrograms {
    bool enabled = true;
    uint32_t block_fragments = 0;
    uint64_t spill_fragments = UINT64_MAX;
  };
  void set_tile_programs(TilePrograms t) { tile_programs_ = t; }
  // The tile program's pipeline for `method` on this device ("dc_tiles_32k" ...), with its
  // fragment capacity, shared-memory footprint and the loops it runs beside its walks and sweeps
  // (tile_program_back_edges); nullptr where it has none.
  struct TileProgram {
    const char* pipeline;
    uint32_t block_fragments;
    uint32_t shared_bytes;
    uint32_t own_loops;
  };
  std::optional<TileProgram> tile_program(Method method) const;

  // The tile programs' spill buffer, kept from build to build (as the CPU keeps its tile scratch):
  // kInitialSpillBytes at first, then as large as the blocks of a recent build asked for (and an
  // eighth more), never over `bound` (the build's memory_limit_mb less its tile lists and map),
  // nor over what a 32-bit fragment cursor or the device's largest storage buffer can address.
  // nullptr where that leaves no room or the device refuses the allocation: the blocks that do
  // not fit shared memory then re-walk, still correct.
  // It follows the last kSpillWindow builds: once none of them asked for half of what it holds,
  // the next build gets a smaller one, down to kMinSpillBytes (a 2048^2 build's buffer is not held
  // for 512^2 frames).
  static constexpr uint64_t kInitialSpillBytes = uint64_t(128) << 20;
  static constexpr uint64_t kMinSpillBytes = uint64_t(16) << 20;
  static constexpr size_t kSpillWindow = 8;
  const Buffer* spill_buffer(uint64_t bound);
  uint64_t spill_held_bytes() const;  // 0 when none is held
  // What a build's blocks asked of the spill buffer (BlockStats::spill_wanted_bytes); each build
  // notes its own, and tests note others.
  void note_spill_wanted(uint64_t bytes);

  std::string device_description() const;  // "llvmpipe (...) (cpu, Vulkan 1.3)"
  const Device& device() const { return *device_; }

 private:
  VulkanBackend() = default;
  const ComputePipeline& pipeline(const std::string& name);  // built on first use, then kept
  const PipelineLayout& camera_layout();                     // created on first use
  friend class GpuBuild;  // binds the backend's pipelines, layouts and resident strands
  // build_visibility's stages.
  void build_setup_pipelines(Method method, bool meshes);
  void light_mesh_depth(GpuBuild& build, const BuildRequest& req, const Settings& st, uint64_t limit,
                        VisibilityMap& map);
  void read_back(GpuBuild& build, bool meshes, VisibilityMap& map);
  void keep_resident(GpuBuild& build, bool meshes, VisibilityMap& map);
  void build_camera_pipelines(const CameraFrame& frame);
  // Loop back-edges one shader invocation may run before the driver ends its loops (llvmpipe in
  // Mesa 22: 65535, silently), measured once by shaders/loop_probe.comp; 0 = no limit found.
  uint64_t loop_limit();
  // Every pipeline `method`'s passes use (before anything is timed: a build is a shader compile).
  void build_method_pipelines(Method method);

  std::unique_ptr<Device> device_;  // first: destroyed last
  std::unique_ptr<PipelineLayout> layout_;         // the light views' bindings
  std::unique_ptr<PipelineLayout> camera_layout_;  // the camera view's: a superset
  std::map<std::string, std::unique_ptr<ComputePipeline>> pipelines_;
  bool in_frame_ = false;
  uint64_t next_map_id_ = 1;
  std::map<uint64_t, ResidentMap> resident_;
  struct ResidentStrands {  // packed strands uploaded in this frame, by the strands they came from
    std::vector<const Strands*> strands;
    std::vector<size_t> sizes;
    uint64_t segments_count = 0;
    std::unique_ptr<Buffer> points, segments;
  };
  std::vector<ResidentStrands> resident_strands_;
  int64_t loop_limit_ = -1;  // -1 = not measured yet
  TilePrograms tile_programs_;
  std::unique_ptr<Buffer> spill_;
  std::array<uint64_t, kSpillWindow> spill_recent_{};  // the last builds' wants, an eighth added
  size_t spill_noted_ = 0;
  uint64_t spill_refused_ = UINT64_MAX;  // the smallest size the device refused: ask for half
};

}  // namespace hs::vk
