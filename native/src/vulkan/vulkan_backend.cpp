#include "vulkan/vulkan_backend.h"

#include <algorithm>
#include <cmath>
#include <atomic>
#include <cstddef>
#include <cstdio>
#include <deque>
#include <mutex>
#include <numeric>
#include <optional>

#include <glm/mat4x4.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/error.h"
#include "core/timing.h"
#include "raster_shared.h"
#include "segment_raster_shared.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"
#include "vulkan/embedded_shaders.h"
#include "vulkan/gpu_build.h"
#include "vulkan/gpu_passes.h"
#include "vulkan/vulkan_check.h"
#include "vulkan/vulkan_device.h"
#include "vulkan/vulkan_factory.h"

namespace hs::vk {


namespace {

// bin_project.comp's parameters for a light view (LightView::project's window and depth range).
gpu::GpuProjection light_projection(const LightView& view, float opacity_scale) {
  gpu::GpuProjection p{};
  const glm::mat4& m = view.view_matrix();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) p.view[c * 4 + r] = m[c][r];
  p.mode = HS_PROJECT_LIGHT;
  p.perspective = view.perspective() ? 1u : 0u;
  p.scale = view.scale();
  p.center_x = view.center_x();
  p.center_y = view.center_y();
  p.resolution = view.resolution();
  p.near_z = view.near_z();
  p.far_z = view.far_z();
  p.opacity_scale = opacity_scale;
  return p;
}

TileGrid grid_of(int res) {
  return {(res + HS_TILE_SIZE - 1) / HS_TILE_SIZE, (res + HS_TILE_SIZE - 1) / HS_TILE_SIZE};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
std::unique_ptr<VulkanBackend> VulkanBackend::create(DeviceChoice choice) {
  std::unique_ptr<VulkanBackend> b(new VulkanBackend());
  b->device_ = Device::create(choice);
  b->layout_ = std::make_unique<PipelineLayout>(
      b->device_->create_pipeline_layout(HS_BINDING_COUNT, sizeof(gpu::PassParams)));
  return b;
}

VulkanBackend::~VulkanBackend() {
  spill_.reset();
  resident_.clear();
  resident_strands_.clear();
  pipelines_.clear();
  camera_layout_.reset();
  layout_.reset();
}

std::string VulkanBackend::device_description() const { return device_->info().describe(); }

void VulkanBackend::begin_frame() {
  resident_.clear();
  resident_strands_.clear();
  in_frame_ = true;
}

void VulkanBackend::end_frame() {
  resident_.clear();
  resident_strands_.clear();
  in_frame_ = false;
}

const VulkanBackend::ResidentMap* VulkanBackend::resident(const VisibilityMap& map) const {
  const auto it = map.residency.owner == this ? resident_.find(map.residency.id) : resident_.end();
  return it == resident_.end() ? nullptr : &it->second;
}

uint64_t VulkanBackend::loop_limit() {
  if (loop_limit_ >= 0) return uint64_t(loop_limit_);
  constexpr int kProbe = 1 << 20;
  const ComputePipeline& probe = pipeline("loop_probe");
  const Buffer placeholder = device_->create_buffer("placeholder", 16, MemoryKind::DeviceLocal);
  const Buffer result = device_->create_buffer("loop probe result", 16, MemoryKind::DeviceLocal);
  std::vector<const Buffer*> bindings(HS_BINDING_COUNT, &placeholder);
  bindings[HS_BINDING_TEXELS] = &result;
  const DescriptorSet set = device_->create_descriptor_set(*layout_, bindings);
  gpu::PassParams params{};
  params.width = kProbe;
  CommandBuffer cmd = device_->create_command_buffer();
  cmd.begin();
  cmd.bind(probe, set);
  cmd.push_constants(*layout_, &params, sizeof(params));
  cmd.dispatch(1, 1, 1);
  cmd.compute_barrier();
  cmd.end();
  cmd.submit_and_wait("the loop-limit probe");
  uint32_t counted = 0;
  device_->download(result, &counted, sizeof(counted));
  loop_limit_ = counted >= uint32_t(kProbe) ? 0 : int64_t(counted);
  return uint64_t(loop_limit_);
}

const PipelineLayout& VulkanBackend::camera_layout() {
  if (!camera_layout_) {
    const uint32_t allowed = device_->info().limits.maxPerStageDescriptorStorageBuffers;
    if (allowed < HS_CAMERA_BINDING_COUNT || device_->info().limits.maxDescriptorSetStorageBuffers < HS_CAMERA_BINDING_COUNT)
      fail(Status::Unsupported, "Vulkan: " + device_->info().describe() + " allows " + std::to_string(allowed) +
                                    " storage buffers per shader stage; the camera view needs " +
                                    std::to_string(HS_CAMERA_BINDING_COUNT));
    camera_layout_ = std::make_unique<PipelineLayout>(
        device_->create_pipeline_layout(HS_CAMERA_BINDING_COUNT, sizeof(gpu::PassParams)));
  }
  return *camera_layout_;
}

const ComputePipeline& VulkanBackend::pipeline(const std::string& name) {
  auto it = pipelines_.find(name);
  if (it == pipelines_.end()) {
    const EmbeddedShader& s = embedded_shader(name);
    // The camera view's shaders see its extra bindings; every other pass the light layout.
    const PipelineLayout& layout = name.rfind("camera_", 0) == 0 ? camera_layout() : *layout_;
    it = pipelines_
             .emplace(name, std::make_unique<ComputePipeline>(
                                device_->create_pipeline(layout, name, s.words, s.word_count)))
             .first;
  }
  return *it->second;
}

VulkanBackend::BinnedLists VulkanBackend::bin_light_view(const std::vector<const Strands*>& hair,
                                                          const LightView& view, const Settings& st) {
  const int res = view.resolution();
  BuildStats stats;
  GpuBuild build(*this, grid_of(res), uint64_t(st.memory_limit_mb) << 20, nullptr, stats);
  const DeviceTiles t = build.bin_on_device(hair, light_projection(view, st.opacity_scale), res, res, st.kernel_width);
  const BuildBuffers& buf = build.buffers();
  BinnedLists out;
  out.points.resize(t.points);
  out.tile_offsets.resize(size_t(t.grid.tile_count()) + 1);
  out.tile_segments.resize(t.entries);
  build.download(*buf.at[HS_BINDING_POINTS], out.points.data(), out.points.size() * sizeof(gpu::GpuPoint));
  build.download(*buf.at[HS_BINDING_TILE_OFFSETS], out.tile_offsets.data(), out.tile_offsets.size() * 4);
  build.download(*buf.at[HS_BINDING_TILE_SEGMENTS], out.tile_segments.data(), out.tile_segments.size() * 4);
  return out;
}

std::optional<VulkanBackend::TileProgram> VulkanBackend::tile_program(Method method) const {
  struct Permutations {
    const char *k48, *k32;
  };
  const std::optional<Permutations> names =
      method == Method::Dc        ? std::optional<Permutations>({"dc_tiles_48k", "dc_tiles_32k"})
      : method == Method::DcFused ? std::optional<Permutations>({"dc_fused_tiles_48k", "dc_fused_tiles_32k"})
      : method == Method::DcPlus  ? std::optional<Permutations>({"dcplus_tiles_48k", "dcplus_tiles_32k"})
                                  : std::nullopt;
  if (!names) return std::nullopt;
  // dcplus_tiles.comp's loops beside dc_tiles.comp's: zeroing the quantile histogram, and
  // quantile_centres' walk over its slices and K quantiles (the Lloyd steps' and the histogram's
  // sweeps count as the plan's geometry passes).
  const uint32_t own_loops = method == Method::DcPlus ? 2 * texel::kDcPlusMaxSlices + HS_MAX_K + 16 : 0;
  const uint32_t shared = device_->info().limits.maxComputeSharedMemorySize;
  const uint32_t invocations = HS_BLOCK_SIDE * HS_BLOCK_SIDE;
  // The tile programs' shared memory: tile_raster.glsl's staged segments and fragment counter,
  // tile_program_lists.glsl's offsets, block kind, spill base and lists. dc-plus's quantile
  // histogram (up to 64 floats per texel) is each invocation's private array, not shared memory.
  const auto footprint = [&](uint32_t fragments) {
    return uint32_t(HS_BLOCK_BATCH * sizeof(raster::StagedSegment) + 4 + (invocations + 1) * 4 + 2 * 4 +
                    8 * fragments);
  };
  if (shared >= footprint(HS_BLOCK_FRAGMENTS_48K))
    return TileProgram{names->k48, HS_BLOCK_FRAGMENTS_48K, footprint(HS_BLOCK_FRAGMENTS_48K), own_loops};
  if (shared >= footprint(HS_BLOCK_FRAGMENTS_32K))
    return TileProgram{names->k32, HS_BLOCK_FRAGMENTS_32K, footprint(HS_BLOCK_FRAGMENTS_32K), own_loops};
  return std::nullopt;
}

const Buffer* VulkanBackend::spill_buffer(uint64_t bound) {
  const uint64_t addressable =
      std::min<uint64_t>(uint64_t(UINT32_MAX) * kSpillFragmentBytes, device_->info().limits.maxStorageBufferRange);
  const uint64_t most = std::min(bound, addressable) / kSpillFragmentBytes * kSpillFragmentBytes;
  const uint64_t recent = *std::max_element(spill_recent_.begin(), spill_recent_.end());
  const uint64_t target = spill_noted_ == 0 ? kInitialSpillBytes : std::max(kMinSpillBytes, recent);
  const uint64_t want = std::min({target, spill_refused_ / 2, most});
  if (spill_ && spill_->size() >= want && spill_->size() <= most && spill_->size() / 2 <= want) return spill_.get();
  spill_.reset();  // before the new one: never both at once
  if (want < kSpillFragmentBytes) return nullptr;
  try {
    spill_ = std::make_unique<Buffer>(device_->create_buffer("spill buffer", want, MemoryKind::DeviceLocal));
  } catch (const Error& e) {
    if (e.status() != Status::OutOfMemory) throw;
    spill_refused_ = std::min(spill_refused_, want);  // the next build asks for less; this one re-walks
    return nullptr;
  }
  return spill_.get();
}

void VulkanBackend::note_spill_wanted(uint64_t bytes) {
  spill_recent_[spill_noted_++ % kSpillWindow] = bytes > UINT64_MAX / 2 ? bytes : bytes + bytes / 8;
}

uint64_t VulkanBackend::spill_held_bytes() const { return spill_ ? spill_->size() : 0; }

void VulkanBackend::build_method_pipelines(Method method) {
  for (const PassPlan& p : method_plan(method, Settings{}).passes) pipeline(pass_pipeline(p, device_->info().float64));
  if (const std::optional<TileProgram> t = tile_program(method)) pipeline(t->pipeline);
}

// ---- build_visibility's stages -----------------------------------------------------------------
void VulkanBackend::build_setup_pipelines(Method method, bool meshes) {
  // First: building a pipeline (a shader compile) can take longer than a pass.
  for (const char* name : {"bin_project", "bin_count", "bin_offsets", "bin_fill", "bin_sort"}) pipeline(name);
  if (meshes)
    for (const char* name : {"mesh_setup", "mesh_raster"}) pipeline(name);
  build_method_pipelines(method);
}

void VulkanBackend::light_mesh_depth(GpuBuild& build, const BuildRequest& req, const Settings& st, uint64_t limit,
                                     VisibilityMap& map) {
  // The CPU's mesh_depth on the device: packed on the host ("mesh depth"), rasterized in passes.
  const auto t0 = Clock::now();
  const int res = map.resolution;
  const size_t n = size_t(res) * size_t(res);
  check_memory(uint64_t(res) * uint64_t(res) * 24, limit, "mesh depth");
  std::vector<gpu::GpuMeshVertex> vertices;
  std::vector<uint32_t> indices;
  for (const Mesh* m : req.meshes) {
    const uint32_t first = uint32_t(vertices.size());
    for (const glm::vec3& v : m->positions) vertices.push_back({v.x, v.y, v.z, 0, 0, 0, 0, 0, 0});
    for (uint32_t i : m->indices) indices.push_back(first + i);
  }
  const RasterProjection proj = map.view.raster_projection();
  const Buffer& opaque = build.add(HS_BINDING_OPAQUE_DEPTH, "mesh opaque depth", uint64_t(n) * sizeof(float));
  const DeviceMeshes meshes{build.add_filled(HS_BINDING_MESH_VERTICES, "mesh vertices", vertices.data(),
                                             vertices.size() * sizeof(gpu::GpuMeshVertex)),
                            build.add_filled(HS_BINDING_MESH_INDICES, "mesh triangles", indices.data(),
                                             indices.size() * sizeof(uint32_t)),
                            indices.size() / 3};
  map.stats.passes.push_back({"mesh depth", ms_since(t0), false});
  build.raster_meshes(meshes, proj, light_mesh_clip_z(proj.far_z), st.mesh_bias, MeshTarget::LightOpaqueDepth, opaque,
                      nullptr);
}

void VulkanBackend::read_back(GpuBuild& build, bool meshes, VisibilityMap& map) {
  build.finish();  // the passes' own time is in their timestamps, not in "readback"
  const auto t0 = Clock::now();
  const BuildBuffers& buf = build.buffers();
  const size_t n = size_t(map.resolution) * size_t(map.resolution);
  if (map.method == Method::Exact) {
    const uint64_t total = map.exact_offsets.back();
    map.exact_depth.resize(total);
    map.exact_optical_depth.resize(total);
    build.download(*buf.at[HS_BINDING_EXACT_DEPTH], map.exact_depth.data(), total * sizeof(float));
    build.download(*buf.at[HS_BINDING_EXACT_T], map.exact_optical_depth.data(), total * sizeof(float));
  } else {
    map.texels.resize(n * size_t(map.stride));
    build.download(*buf.at[HS_BINDING_TEXELS], map.texels.data(), map.texels.size() * sizeof(float));
  }
  if (meshes) {
    map.opaque_depth.resize(n);
    build.download(*buf.at[HS_BINDING_OPAQUE_DEPTH], map.opaque_depth.data(), n * sizeof(float));
  }
  map.stats.passes.push_back({"readback", ms_since(t0), false});
}

void VulkanBackend::keep_resident(GpuBuild& build, bool meshes, VisibilityMap& map) {
  BuildBuffers& buf = build.buffers();
  ResidentMap r;
  const auto keep = [&](int binding) { return std::make_unique<Buffer>(buf.take(binding)); };
  if (map.method == Method::Exact) {
    r.exact_offsets = keep(HS_BINDING_EXACT_OFFSETS);
    r.exact_depth = keep(HS_BINDING_EXACT_DEPTH);
    r.exact_t = keep(HS_BINDING_EXACT_T);
  } else {
    r.texels = keep(HS_BINDING_TEXELS);
  }
  if (meshes) r.opaque = keep(HS_BINDING_OPAQUE_DEPTH);
  map.residency = {this, next_map_id_++};
  resident_.emplace(map.residency.id, std::move(r));
}

bool VulkanBackend::supports(Method method) const { return has_device_passes(method); }

VisibilityMap VulkanBackend::build_visibility(const BuildRequest& req) {
  const PreparedRequest prepared = prepare_request(req);
  if (!supports(req.method))
    fail(Status::Unsupported, std::string("the Vulkan backend cannot build '") + method_name(req.method) +
                                  "': it is one of the literature's baselines that only the CPU builds "
                                  "(use backend cpu or auto)");
  const Settings& st = prepared.settings;
  const int res = prepared.resolution;
  const uint64_t limit = prepared.memory_limit;
  const Device& dev = *device_;
  dev.reset_peak();
  const uint64_t device_base = dev.allocated_bytes();
  const uint64_t spill_held = spill_held_bytes();
  const bool meshes = !req.meshes.empty();

  VisibilityMap map = start_map(req, prepared, "vulkan");

  tbb::task_arena arena(st.threads > 0 ? st.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    // Setup: fit (host), pipelines and buffers, then projection and binning on the device.
    const auto t0 = Clock::now();
    map.view = fit_light_view(req, res);
    build_setup_pipelines(req.method, meshes);
    GpuBuild build(*this, grid_of(res), limit, req.cancel, map.stats);
    build.allow_tile_programs();
    map.stats.passes.push_back({"setup", ms_since(t0), false});
    const DeviceTiles tiles =
        build.bin_on_device(req.hair, light_projection(map.view, st.opacity_scale), res, res, st.kernel_width);
    const uint64_t own_loops = req.method == Method::Uniform ? uint64_t(st.uniform_bins)
                               : req.method == Method::Osm   ? uint64_t(st.osm_slices)
                               : req.method == Method::Occ   ? uint64_t(method_plan(Method::Occ, st).layout.stride)
                                                             : 0;
    build.check_densest_tile(tiles, own_loops, 0);

    gpu::PassParams params{};
    params.width = res;
    params.height = res;
    params.tiles_x = tiles.grid.tiles_x;
    params.sigma = st.kernel_width;
    params.support = 3.0f * st.kernel_width;
    params.init_scale = st.init_scale;
    if (meshes) {
      light_mesh_depth(build, req, st, limit, map);
      params.flags |= HS_FLAG_OPAQUE_DEPTH;
    }
    const uint64_t budget = limit > tiles.memory_bytes() ? limit - tiles.memory_bytes() : 0;
    build.run_method(req.method, st, params, budget, map);
    read_back(build, meshes, map);
    note_spill_wanted(map.stats.block_stats.spill_wanted_bytes);  // the next build's blocks, alike
    if (in_frame_) keep_resident(build, meshes, map);  // for the camera view of this frame
    // Everything the device held at once, plus the map read back. A build that used the spill
    // buffer counts it as if allocated here (it is where it grew: the old one was freed first).
    const uint64_t spill_before = map.stats.block_stats.spill_capacity_bytes != 0 ? spill_held : 0;
    map.stats.peak_bytes = (dev.peak_bytes() - device_base) + spill_before + map.texels.size() * 4 +
                           map.exact_depth.size() * 8 + map.exact_offsets.size() * 4 + map.opaque_depth.size() * 4;
  });
  for (const PassTiming& p : map.stats.passes) map.stats.build_ms += p.ms;
  return map;
}

std::unique_ptr<Backend> create_vulkan_backend(bool gpu_only) {
  return VulkanBackend::create(gpu_only ? DeviceChoice::GpuOnly : DeviceChoice::Any);
}

}  // namespace hs::vk
