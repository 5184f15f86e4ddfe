// What the light-view builds (vulkan_backend.cpp) and the camera view (camera_view.cpp) share,
// under GpuBuild (gpu_build.h): the buffers of one build by binding, the pass runner (a build's
// passes recorded into one command buffer, GPU timestamps per pass), and the loop-limit guard.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "camera_shared.h"
#include "core/projection.h"
#include "core/settings.h"
#include "raster_shared.h"
#include "shadow/method_plan.h"
#include "shadow/visibility_map.h"
#include "vulkan/vulkan_device.h"

namespace hs::vk {

// The buffers of one build, by binding. Missing ones are bound to a small placeholder. A deque:
// adding a buffer keeps the others where they are.
struct BuildBuffers {
  std::deque<Buffer> owned;
  const Buffer* at[HS_CAMERA_BINDING_COUNT] = {};

  const Buffer& add(const Device& device, int binding, const std::string& name, uint64_t bytes);
  // add(), then upload `bytes` of `data` (an empty array still gets a 16-byte buffer).
  const Buffer& add_filled(const Device& device, int binding, const std::string& name, const void* data,
                           uint64_t bytes);
  std::vector<const Buffer*> bindings(const Buffer& placeholder, int count) const;
  // Moves the buffer at `binding` (owned here) out, unbinding it.
  Buffer take(int binding);
};

// The tile grid a pass dispatches over: one workgroup per 16x16 tile (a tile program: per 8x8
// block, four per tile).
struct TileGrid {
  int tiles_x = 0, tiles_y = 0;
  uint32_t tile_count() const { return uint32_t(tiles_x) * uint32_t(tiles_y); }
};

// Records a build's passes into one command buffer, a GPU timestamp pair around each, and submits
// them at finish(): the only waits of a build are where the host must read a result (tile list
// sizes, exact's fragment counts, the map). finish() then times the passes into the stats, reads
// the fragment count of the first geometry pass and the pass status, and checks cancellation.
// Without timestamps (lavapipe) the passes still go in one submission, timed on the host as a
// whole: its time is the first pass's entry, the others read 0 ms (per-pass times need
// timestamps).
class GpuPassRunner {
 public:
  // `check_loops`: at each finish(), read HS_BINDING_STATUS and refuse (Unsupported) passes
  // whose loops the driver ended early (llvmpipe's limit); bind status() there.
  GpuPassRunner(const Device& device, TileGrid grid, const Buffer& tile_fragments, const std::atomic<bool>* cancel,
                BuildStats& stats, bool check_loops);
  const Buffer& status() const { return status_; }

  void use(const DescriptorSet& set) { set_ = &set; }
  // A rasterization of every segment: one workgroup per tile. The first one counts fragments.
  void geometry(const char* name, const ComputePipeline& p, gpu::PassParams params);
  // A tile program: one dispatch, one 8x8 workgroup per block of each tile, that runs `passes`
  // (a method's whole plan) at once. The stats list the plan's passes as the pass-per-dispatch
  // path does: the dispatch's time under the first, 0 ms under the others; its geometry passes
  // count in geometry_passes; it counts the fragments (per block) and, at finish(), where the
  // blocks kept their lists (block_stats, but its spill capacity: the caller's), the blocks that
  // re-walked (fallback_tiles) and the walks (rasterizations: 2, or every geometry pass's where a
  // block re-walked).
  void tile_program(const ComputePipeline& p, gpu::PassParams params, const std::vector<PassPlan>& passes);
  // A step per texel over the same grid.
  void per_texel(const char* name, const ComputePipeline& p, const gpu::PassParams& params);
  // Any other dispatch (the setup passes): `groups` workgroups of a 1D shader, spread over x and
  // y when there are more than a dispatch's x may hold.
  void dispatch(const char* name, const ComputePipeline& p, const gpu::PassParams& params, uint64_t groups);
  // Submits the passes recorded since the last finish() and waits for them (nothing if none).
  void finish();

 private:
  static constexpr uint32_t kMaxPending = 64;  // passes per submission: the query pool's pairs
  struct Pending {
    std::string name;
    bool geometry;
    std::vector<PassTiming> shared;  // a tile program's other passes: entries of 0 ms after this one
  };
  void record(const char* name, const ComputePipeline& p, const gpu::PassParams& params, bool geometry,
              uint32_t groups_x, uint32_t groups_y, std::vector<PassTiming> shared = {});
  void throw_if_cancelled() const;

  const Device& device_;
  TileGrid grid_;
  const Buffer& tile_fragments_;
  const std::atomic<bool>* cancel_;
  BuildStats& stats_;
  CommandBuffer cmd_;
  TimestampQueries queries_;
  const DescriptorSet* set_ = nullptr;
  Buffer status_;
  bool check_loops_;
  bool timestamps_;
  std::vector<Pending> pending_;  // recorded, not yet submitted
  bool count_pending_ = false;    // the fragment-counting pass is among them
  uint32_t counted_groups_ = 0;   // its workgroups: entries of tile_fragments_
  int tile_program_walks_ = 0;    // a tile program's geometry passes (walks when blocks fall back)
};

// A raster's tile lists as the setup passes left them on the device (bindings 0..3), with what
// the host needs to know of them.
struct DeviceTiles {
  int width = 0, height = 0;
  TileGrid grid;
  uint64_t points = 0, segments = 0, entries = 0;
  uint32_t densest = 0;  // segments in the fullest tile
  // What SegmentRaster::memory_bytes() counts for the same lists.
  uint64_t memory_bytes() const {
    return points * sizeof(gpu::GpuPoint) + segments * 4 + (uint64_t(grid.tile_count()) + 1) * 4 + entries * 4;
  }
};

// bin_project.comp's and mesh_setup.comp's parameters for a camera-form raster projection
// (RasterProjection: the camera, or a light view's raster_projection() for its meshes).
gpu::GpuProjection raster_projection_params(const RasterProjection& projection);

// bin_sort.comp over a list of n entries: the bitonic network's steps, each a loop over the
// pairs by 256, plus the loads and stores.
uint64_t bin_sort_back_edges(uint64_t n);

// Loop back-edges one invocation of a geometry pass runs over a tile of `entries` segments
// (tile_raster.glsl: the batch loop, and the segment loop unrolled by HS_SEGMENT_UNROLL), plus
// the pass's own loops.
uint64_t geometry_back_edges(uint64_t entries, uint64_t own_loops);
// A tile program (dc_tiles.comp, dcplus_tiles.comp, over tile_program_lists.glsl) over a tile of
// `entries` segments with lists of `block_fragments`: two walks unrolled by 8 (batches of
// HS_BLOCK_BATCH), then `sweeps` rolled walks where a block re-walks or `sweeps` sweeps over a
// list (at most block_fragments in shared memory; a spilled texel's list is at most `entries`, one
// fragment per segment), plus the offsets' prefix sum, the spill cursor's compare-and-swap tries
// and the program's `own_loops`.
uint64_t tile_program_back_edges(uint64_t entries, uint64_t block_fragments, uint64_t sweeps = 3,
                                 uint64_t own_loops = 0);
// The sweeps tile_program_back_edges counts for `plan` (its geometry passes): the
// passes after the first, but at least 3, dc's (means, spread, histogram; its default), which
// dc-fused's two sweeps and dc-plus's plans of one or two keep too: counting more sweeps than a
// program runs only over-states its loops, never lets one pass the driver's loop limit.
uint64_t tile_program_sweeps(const MethodPlan& plan);
// A spilled fragment in HS_BINDING_SPILL: (depth, b), two floats.
constexpr uint64_t kSpillFragmentBytes = 8;
// exact_sort.comp over a texel of n fragments: heapify (n / 2), extract (n), prefix sum (n); the
// sift-down is unrolled.
uint64_t sort_back_edges(uint64_t n);
// Throws Unsupported when `need` back-edges exceed the driver's limit (0 = none).
void check_loop_limit(uint64_t need, uint64_t limit, const Device& dev, const std::string& what);

}  // namespace hs::vk
