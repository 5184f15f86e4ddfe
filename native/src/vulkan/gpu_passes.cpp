#include "vulkan/gpu_passes.h"

#include <algorithm>
#include <numeric>

#include "core/error.h"
#include "core/fault_injection.h"
#include "core/timing.h"
#include "vulkan/vulkan_check.h"

namespace hs::vk {

const Buffer& BuildBuffers::add(const Device& device, int binding, const std::string& name, uint64_t bytes) {
  owned.push_back(device.create_buffer(name, bytes, MemoryKind::DeviceLocal));
  at[binding] = &owned.back();
  return owned.back();
}

const Buffer& BuildBuffers::add_filled(const Device& device, int binding, const std::string& name, const void* data,
                                       uint64_t bytes) {
  const Buffer& b = add(device, binding, name, bytes > 0 ? bytes : 16);
  if (bytes > 0) device.upload(b, data, bytes);
  return b;
}

std::vector<const Buffer*> BuildBuffers::bindings(const Buffer& placeholder, int count) const {
  std::vector<const Buffer*> out(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) out[size_t(i)] = at[i] ? at[i] : &placeholder;
  return out;
}

Buffer BuildBuffers::take(int binding) {
  for (Buffer& b : owned)
    if (&b == at[binding]) {
      at[binding] = nullptr;
      return std::move(b);
    }
  fail(Status::Internal, "Vulkan: no buffer of this build at binding " + std::to_string(binding));
}

GpuPassRunner::GpuPassRunner(const Device& device, TileGrid grid, const Buffer& tile_fragments,
                             const std::atomic<bool>* cancel, BuildStats& stats, bool check_loops)
    : device_(device),
      grid_(grid),
      tile_fragments_(tile_fragments),
      cancel_(cancel),
      stats_(stats),
      cmd_(device.create_command_buffer()),
      queries_(device.create_timestamp_queries(2 * kMaxPending)),
      status_(device.create_buffer("pass status", HS_STATUS_WORDS * sizeof(uint32_t), MemoryKind::DeviceLocal)),
      check_loops_(check_loops || fault_injected("loops-cut")),
      timestamps_(device.info().timestamps) {
  // "loops-cut" (tests): every pass reads as if the driver had ended its loops early.
  uint32_t initial[HS_STATUS_WORDS] = {};
  initial[HS_STATUS_LOOPS_CUT] = fault_injected("loops-cut") ? 1u : 0u;
  device_.upload(status_, initial, sizeof(initial));
}

void GpuPassRunner::geometry(const char* name, const ComputePipeline& p, gpu::PassParams params) {
  const bool count = stats_.geometry_passes == 0;
  if (count) params.flags |= HS_FLAG_COUNT_FRAGMENTS, count_pending_ = true, counted_groups_ = grid_.tile_count();
  ++stats_.geometry_passes;
  ++stats_.rasterizations;
  record(name, p, params, true, uint32_t(grid_.tiles_x), uint32_t(grid_.tiles_y));
}

void GpuPassRunner::tile_program(const ComputePipeline& p, gpu::PassParams params,
                                 const std::vector<PassPlan>& passes) {
  constexpr uint32_t kBlocks = HS_TILE_SIZE / HS_BLOCK_SIDE;  // per tile side
  if (passes.empty() || stats_.geometry_passes != 0)
    fail(Status::Internal, "Vulkan: a tile program runs a whole plan, first");
  params.flags |= HS_FLAG_COUNT_FRAGMENTS;
  count_pending_ = true;
  counted_groups_ = kBlocks * kBlocks * grid_.tile_count();
  std::vector<PassTiming> shared;
  for (size_t i = 1; i < passes.size(); ++i) {
    fault::point(passes[i].name);  // the passes it runs keep their fault points (record() has the first's)
    shared.push_back({passes[i].name, 0.0, passes[i].kind == PassKind::Geometry});
  }
  tile_program_walks_ = 0;
  for (const PassPlan& pass : passes) tile_program_walks_ += pass.kind == PassKind::Geometry;
  stats_.geometry_passes += tile_program_walks_;
  record(passes.front().name, p, params, passes.front().kind == PassKind::Geometry, kBlocks * uint32_t(grid_.tiles_x),
         kBlocks * uint32_t(grid_.tiles_y), std::move(shared));
}

void GpuPassRunner::per_texel(const char* name, const ComputePipeline& p, const gpu::PassParams& params) {
  record(name, p, params, false, uint32_t(grid_.tiles_x), uint32_t(grid_.tiles_y));
}

void GpuPassRunner::dispatch(const char* name, const ComputePipeline& p, const gpu::PassParams& params,
                             uint64_t groups) {
  constexpr uint64_t kMaxX = 65535;  // Vulkan's guaranteed maxComputeWorkGroupCount
  if (groups == 0) return;
  const uint64_t y = (groups + kMaxX - 1) / kMaxX;
  if (y > kMaxX) fail(Status::OutOfMemory, std::string("the '") + name + "' pass: too many workgroups");
  record(name, p, params, false, uint32_t(std::min(groups, kMaxX)), uint32_t(y));
}

void GpuPassRunner::record(const char* name, const ComputePipeline& p, const gpu::PassParams& params, bool geometry,
                           uint32_t groups_x, uint32_t groups_y, std::vector<PassTiming> shared) {
  fault::point(name);  // a test may fail this pass (core/fault_injection.h)
  if (pending_.size() == kMaxPending) finish();
  if (pending_.empty()) {
    cmd_.begin();
    if (timestamps_) cmd_.reset_queries(queries_);
  }
  const uint32_t q = 2 * uint32_t(pending_.size());
  if (timestamps_) cmd_.timestamp(queries_, q);
  cmd_.bind(p, *set_);
  cmd_.push_constants(p.layout(), &params, sizeof(params));
  cmd_.dispatch(groups_x, groups_y, 1);
  cmd_.compute_barrier();
  if (timestamps_) cmd_.timestamp(queries_, q + 1);
  pending_.push_back({name, geometry, std::move(shared)});
}

void GpuPassRunner::finish() {
  throw_if_cancelled();
  if (pending_.empty()) return;
  std::vector<Pending> done;
  done.swap(pending_);  // an exception below leaves nothing recorded behind
  cmd_.end();
  const auto t0 = Clock::now();
  std::string what = "the '" + done.front().name + "'" +
                     (done.size() > 1 ? " to '" + done.back().name + "' passes" : std::string(" pass"));
  cmd_.submit_and_wait(what);
  const double submission_ms = ms_since(t0);
  for (size_t i = 0; i < done.size(); ++i) {
    const double ms = timestamps_ ? queries_.elapsed_ms(2 * uint32_t(i), 2 * uint32_t(i) + 1)
                      : i == 0    ? submission_ms
                                  : 0.0;
    stats_.passes.push_back({done[i].name, ms, done[i].geometry});
    stats_.passes.insert(stats_.passes.end(), done[i].shared.begin(), done[i].shared.end());
  }
  if (count_pending_) {
    count_pending_ = false;
    std::vector<uint32_t> per_group(counted_groups_);
    device_.download(tile_fragments_, per_group.data(), per_group.size() * sizeof(uint32_t));
    stats_.fragments = std::accumulate(per_group.begin(), per_group.end(), uint64_t(0));
  }
  throw_if_cancelled();
  if (check_loops_ || tile_program_walks_ != 0) {
    uint32_t status[HS_STATUS_WORDS] = {};
    device_.download(status_, status, sizeof(status));
    const uint32_t cut = status[HS_STATUS_LOOPS_CUT];
    if (tile_program_walks_ != 0) {
      const uint32_t rewalked = status[HS_STATUS_BLOCKS_REWALKED];
      stats_.fallback_tiles = rewalked;
      stats_.rasterizations = rewalked != 0 ? tile_program_walks_ : 2;
      BlockStats& b = stats_.block_stats;
      b.peak_fragments = status[HS_STATUS_BLOCK_PEAK];
      b.shared_blocks = status[HS_STATUS_BLOCKS_SHARED];
      b.spilled_blocks = status[HS_STATUS_BLOCKS_SPILLED];
      b.rewalked_blocks = rewalked;
      b.spill_bytes = uint64_t(status[HS_STATUS_SPILL_CURSOR]) * kSpillFragmentBytes;
      b.spill_wanted_bytes = uint64_t(status[HS_STATUS_SPILL_WANTED]) * kSpillFragmentBytes;
    }
    if (check_loops_ && cut != 0)
      fail(Status::Unsupported, "Vulkan: " + device_.info().describe() + " ended the loops of " +
                                    std::to_string(cut) + " invocations of " + what +
                                    " early (llvmpipe in Mesa 22 stops every shader loop after 65535 "
                                    "iterations); the result was refused. Use the cpu backend, or a finer raster");
  }
}

void GpuPassRunner::throw_if_cancelled() const {
  if (cancel_ && cancel_->load(std::memory_order_relaxed)) fail(Status::Cancelled, "visibility build cancelled");
}

gpu::GpuProjection raster_projection_params(const RasterProjection& r) {
  gpu::GpuProjection p{};
  for (int c = 0; c < 4; ++c)
    for (int k = 0; k < 4; ++k) p.view[c * 4 + k] = r.world_to_view[c][k];
  p.mode = HS_PROJECT_CAMERA;
  p.perspective = r.perspective ? 1u : 0u;
  p.scale = r.scale_x;
  p.scale_y = r.scale_y;
  p.offset_x = r.offset_x;
  p.offset_y = r.offset_y;
  p.height = r.height;
  p.flip_y = r.flip_y ? 1u : 0u;
  p.near_z = r.near_z;
  p.far_z = r.far_z;
  return p;
}

uint64_t geometry_back_edges(uint64_t entries, uint64_t own_loops) {
  return entries / HS_SEGMENT_UNROLL + 2 * (entries / HS_SEGMENT_BATCH + 1) + own_loops + 16;
}

uint64_t tile_program_back_edges(uint64_t entries, uint64_t block_fragments, uint64_t sweeps, uint64_t own_loops) {
  const uint64_t staging = 2 * (entries / HS_BLOCK_BATCH + 1);
  const uint64_t unrolled = entries / HS_SEGMENT_UNROLL + staging, rolled = entries + staging;
  return 2 * unrolled + sweeps * std::max(rolled, block_fragments) + HS_BLOCK_SIDE * HS_BLOCK_SIDE + HS_SPILL_TRIES +
         own_loops + 16;
}

uint64_t tile_program_sweeps(const MethodPlan& plan) {
  return std::max<uint64_t>(plan.geometry_passes(), 4) - 1;
}

uint64_t sort_back_edges(uint64_t n) { return n / 2 + 2 * n + 16; }

uint64_t bin_sort_back_edges(uint64_t n) {
  if (n < 2) return 16;
  uint64_t levels = 0;
  while ((uint64_t(1) << levels) < n) ++levels;
  const uint64_t steps = levels * (levels + 1) / 2;
  return steps * (((uint64_t(1) << levels) / 2 + 255) / 256 + 1) + levels + 2 * (n / 256 + 1) + 16;
}

void check_loop_limit(uint64_t need, uint64_t limit, const Device& dev, const std::string& what) {
  if (limit == 0 || need <= limit) return;
  fail(Status::Unsupported, "Vulkan: " + dev.info().describe() + " ends every shader loop after " +
                                std::to_string(limit) + " iterations, and " + what + " needs about " +
                                std::to_string(need) +
                                "; raise shadow_resolution, or use the cpu backend or a driver "
                                "without this limit (it is llvmpipe's, in Mesa 22)");
}

}  // namespace hs::vk
