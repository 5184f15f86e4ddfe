#include "vulkan/gpu_build.h"

#include <algorithm>
#include <numeric>
#include <optional>

#include <tbb/parallel_for.h>

#include "backend/build_request.h"
#include "core/error.h"
#include "raster_shared.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"
#include "vulkan/vulkan_backend.h"
#include "vulkan/vulkan_device.h"

namespace hs::vk {
namespace {

int work_buffer_binding(WorkBuffer b) {
  switch (b) {
    case WorkBuffer::DepthRange: return HS_BINDING_DEPTH_RANGE;
    case WorkBuffer::ClusterSums: return HS_BINDING_SUMS;
    case WorkBuffer::ClusterMeans: return HS_BINDING_MEANS;
    case WorkBuffer::ClusterCounts: return HS_BINDING_CLUSTER_COUNT;
    case WorkBuffer::Texels: return HS_BINDING_TEXELS;
    case WorkBuffer::ExactOffsets: return HS_BINDING_EXACT_OFFSETS;
  }
  fail(Status::Internal, "Vulkan: a work buffer without a binding");
}

TileGrid grid_of(int width, int height) {
  return {(width + HS_TILE_SIZE - 1) / HS_TILE_SIZE, (height + HS_TILE_SIZE - 1) / HS_TILE_SIZE};
}

}  // namespace

const char* pass_pipeline(const PassPlan& p, bool float64) {
  return float64 && p.pipeline_f64 ? p.pipeline_f64 : p.pipeline;
}

GpuBuild::GpuBuild(VulkanBackend& backend, TileGrid grid, uint64_t memory_limit, const std::atomic<bool>* cancel,
                   BuildStats& stats)
    : backend_(backend),
      dev_(*backend.device_),
      limit_(memory_limit),
      pool_(dev_),
      placeholder_(dev_.create_buffer("placeholder", 16, MemoryKind::DeviceLocal)),
      run_(dev_, grid,
           // per 8x8 block: a tile program counts by block
           buf_.add(dev_, HS_BINDING_TILE_FRAGMENTS, "fragment counts per tile",
                    uint64_t(grid.tile_count()) * (HS_TILE_SIZE / HS_BLOCK_SIDE) * (HS_TILE_SIZE / HS_BLOCK_SIDE) *
                        sizeof(uint32_t)),
           cancel, stats, backend.loop_limit() != 0) {
  buf_.at[HS_BINDING_STATUS] = &run_.status();
}

void GpuBuild::bind(const BuildBuffers& buf, bool camera) {
  const PipelineLayout& layout = camera ? backend_.camera_layout() : *backend_.layout_;
  sets_.push_back(pool_.allocate(layout, buf.bindings(placeholder_, int(layout.binding_count()))));
  run_.use(sets_.back());
}

void GpuBuild::bind_buffers(bool camera) { bind(buf_, camera); }

void GpuBuild::download(const Buffer& src, void* data, uint64_t bytes) {
  run_.finish();
  dev_.download(src, data, bytes);
}

void GpuBuild::bin_items(BuildBuffers& buf, DeviceTiles& t, uint64_t items, uint32_t flags, const std::string& prefix) {
  const uint32_t tiles = t.grid.tile_count();
  const std::vector<uint32_t> zeros(size_t(tiles) + 3, 0);
  const Buffer& counts =
      buf.add_filled(dev_, HS_BINDING_TILE_COUNTS, "tile counts", zeros.data(), zeros.size() * sizeof(uint32_t));
  buf.add(dev_, HS_BINDING_TILE_OFFSETS, "tile offsets", (uint64_t(tiles) + 1) * sizeof(uint32_t));
  gpu::PassParams params{};
  params.width = t.width;
  params.height = t.height;
  params.tiles_x = t.grid.tiles_x;
  params.flags = flags;
  bind(buf, false);
  run_.dispatch((prefix + "bin count").c_str(), backend_.pipeline("bin_count"), params, (items + 255) / 256);
  run_.dispatch((prefix + "bin offsets").c_str(), backend_.pipeline("bin_offsets"), params, 1);
  // The lists' size sizes their buffer: a wait.
  std::vector<uint32_t> totals(zeros.size());
  download(counts, totals.data(), totals.size() * sizeof(uint32_t));
  t.entries = totals[tiles];
  t.densest = totals[size_t(tiles) + 1];
  if (prefix.empty()) densest_ = t.densest;
  const uint64_t bytes = t.entries * sizeof(uint32_t) + t.points * sizeof(gpu::GpuPoint);
  if (totals[size_t(tiles) + 2] != 0 || bytes > limit_)
    fail(Status::OutOfMemory, "the " + std::string(prefix.empty() ? "segment" : "triangle") + " tile lists need " +
                                  (totals[size_t(tiles) + 2] ? std::string("over 16 GiB")
                                                             : std::to_string(bytes >> 20) + " MiB") +
                                  ", over memory_limit_mb; lower the resolution or kernel_width");
  buf.add(dev_, HS_BINDING_TILE_SEGMENTS, prefix.empty() ? "segment tile lists" : "triangle tile lists",
          std::max<uint64_t>(t.entries, 1) * sizeof(uint32_t));
  bind(buf, false);
  run_.dispatch((prefix + "bin fill").c_str(), backend_.pipeline("bin_fill"), params, (items + 255) / 256);
  check_loop_limit(bin_sort_back_edges(t.densest), backend_.loop_limit(), dev_,
                   "sorting the densest tile (" + std::to_string(t.densest) + " entries)");
  run_.per_texel((prefix + "bin sort").c_str(), backend_.pipeline("bin_sort"), params);
}

DeviceTiles GpuBuild::bin_on_device(const std::vector<const Strands*>& hair, const gpu::GpuProjection& base, int width,
                                    int height, float kernel_width) {
  // The SegmentRaster constructor's refusals, in its words.
  if (!(kernel_width > 0.0f && kernel_width <= 64.0f))
    fail(Status::InvalidArgument, "kernel_width must be in (0, 64] texels");
  if (width <= 0 || height <= 0) fail(Status::InvalidArgument, "raster size must be positive");
  DeviceTiles t;
  t.width = width, t.height = height;
  t.grid = grid_of(width, height);
  for (const Strands* s : hair) t.points += s->point_count();
  if (t.points >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "more than 2^32 hair points");
  // In a frame the same strands (every light's casters, often the camera's hair too) are packed
  // and uploaded once.
  std::vector<size_t> sizes;
  for (const Strands* s : hair) sizes.push_back(s->point_count());
  const VulkanBackend::ResidentStrands* cached = nullptr;
  for (const VulkanBackend::ResidentStrands& r : backend_.resident_strands_)
    if (r.strands == hair && r.sizes == sizes) cached = &r;
  if (cached) {
    t.segments = cached->segments_count;
    buf_.at[HS_BINDING_STRAND_POINTS] = cached->points.get();
    buf_.at[HS_BINDING_SEGMENTS] = cached->segments.get();
  } else {
    const std::vector<uint32_t> segments = segment_first_points(hair);
    if (segments.empty())
      fail(Status::InvalidArgument, "the scene has no hair segments to cast shadows (every strand is empty or has "
                                    "one point)");
    t.segments = segments.size();
    // Host: pack the strands as the device reads them.
    std::vector<gpu::GpuStrandPoint> packed(t.points);
    size_t base_point = 0;
    for (const Strands* s : hair) {
      tbb::parallel_for(size_t(0), s->point_count(), [&](size_t i) {
        const glm::vec3& p = s->points[i];
        packed[base_point + i] = {p.x, p.y, p.z, s->radius[i], s->opacity[i]};
      });
      base_point += s->point_count();
    }
    add_filled(HS_BINDING_STRAND_POINTS, "hair points", packed.data(), packed.size() * sizeof(packed[0]));
    add_filled(HS_BINDING_SEGMENTS, "segment list", segments.data(), segments.size() * sizeof(uint32_t));
    if (backend_.in_frame_) {  // kept for the frame's next build over the same strands
      VulkanBackend::ResidentStrands r;
      r.strands = hair;
      r.sizes = sizes;
      r.segments_count = t.segments;
      r.points = std::make_unique<Buffer>(buf_.take(HS_BINDING_STRAND_POINTS));
      r.segments = std::make_unique<Buffer>(buf_.take(HS_BINDING_SEGMENTS));
      backend_.resident_strands_.push_back(std::move(r));
      buf_.at[HS_BINDING_STRAND_POINTS] = backend_.resident_strands_.back().points.get();
      buf_.at[HS_BINDING_SEGMENTS] = backend_.resident_strands_.back().segments.get();
    }
  }
  gpu::GpuProjection projection = base;
  projection.point_count = uint32_t(t.points);
  projection.segment_count = uint32_t(t.segments);
  projection.support = 3.0f * kernel_width;
  add_filled(HS_BINDING_PROJECTION, "projection", &projection, sizeof(projection));
  add_filled(HS_BINDING_CDF, "Gaussian CDF table", texel::gaussian_cdf_table().value,
             sizeof(float) * texel::kCdfTableSize);
  add(HS_BINDING_POINTS, "projected hair points", t.points * sizeof(gpu::GpuPoint));

  gpu::PassParams params{};
  params.width = width;
  params.height = height;
  params.tiles_x = t.grid.tiles_x;
  bind_buffers();
  run_.dispatch("project", backend_.pipeline("bin_project"), params, (t.points + 255) / 256);
  bin_items(buf_, t, t.segments, 0, "");
  return t;
}

void GpuBuild::raster_meshes(const DeviceMeshes& meshes, const RasterProjection& proj, float clip_z, float mesh_bias,
                             MeshTarget target, const Buffer& opaque_depth, const Buffer* surface) {
  BuildBuffers& buf = scratch_.emplace_back();  // its own tile lists; the outputs are the caller's buffers
  const bool light = target == MeshTarget::LightOpaqueDepth;
  DeviceTiles t;
  t.width = proj.width, t.height = proj.height;
  t.grid = grid_of(proj.width, proj.height);
  const uint64_t triangles = meshes.triangles;
  gpu::GpuProjection p = raster_projection_params(proj);
  p.clip_start = clip_z;
  // The camera clips at clip_start in both projections; a light only in perspective.
  p.clip_triangles = (proj.perspective || !light) ? 1u : 0u;
  p.mesh_bias = mesh_bias;
  p.segment_count = uint32_t(2 * triangles);
  if (2 * triangles >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "more than 2^31 mesh triangles");
  check_memory(2 * triangles * sizeof(gpu::GpuScreenTriangle), limit_, "mesh screen triangles");
  buf.at[HS_BINDING_MESH_VERTICES] = &meshes.vertices;
  buf.at[HS_BINDING_MESH_INDICES] = &meshes.indices;
  buf.add_filled(dev_, HS_BINDING_PROJECTION, "mesh projection", &p, sizeof(p));
  buf.add(dev_, HS_BINDING_SCREEN_TRIANGLES, "mesh screen triangles",
          std::max<uint64_t>(2 * triangles, 1) * sizeof(gpu::GpuScreenTriangle));
  buf.at[HS_BINDING_OPAQUE_DEPTH] = &opaque_depth;
  if (surface) buf.at[HS_BINDING_SURFACE] = surface;
  buf.at[HS_BINDING_STATUS] = &run_.status();
  gpu::PassParams params{};
  params.width = proj.width;
  params.height = proj.height;
  params.tiles_x = t.grid.tiles_x;
  params.flags = light ? HS_FLAG_MESH_LIGHT : 0u;
  bind(buf, false);
  run_.dispatch("mesh setup", backend_.pipeline("mesh_setup"), params, (triangles + 255) / 256);
  bin_items(buf, t, 2 * triangles, HS_FLAG_BIN_TRIANGLES, "mesh ");
  check_loop_limit(uint64_t(t.densest) + t.densest / 64 + 16, backend_.loop_limit(), dev_,
                   "the densest tile of mesh triangles (" + std::to_string(t.densest) + ")");
  run_.per_texel("mesh raster", backend_.pipeline("mesh_raster"), params);
}

bool GpuBuild::tile_program_fits_loops(const VulkanBackend::TileProgram& tp, uint64_t sweeps) const {
  if (!backend_.tile_programs_.enabled) return false;
  const uint64_t limit = backend_.loop_limit();
  return limit == 0 || tile_program_back_edges(densest_, tp.block_fragments, sweeps, tp.own_loops) <= limit;
}

void GpuBuild::check_densest_tile(const DeviceTiles& tiles, uint64_t own_loops, uint64_t per_entry) {
  check_loop_limit(geometry_back_edges(tiles.densest, own_loops) + uint64_t(tiles.densest) * per_entry,
                   backend_.loop_limit(), dev_, "the densest tile (" + std::to_string(tiles.densest) + " segments)");
}

void GpuBuild::run_method(Method method, const Settings& st, const gpu::PassParams& base_params, uint64_t budget,
                          VisibilityMap& map) {
  const MethodPlan plan = method_plan(method, st);
  gpu::PassParams params = base_params;
  const size_t n = size_t(params.width) * size_t(params.height);
  // The CPU's budget check, then the plan's device buffers.
  map.layers = plan.layout.layers, map.stride = plan.layout.stride;
  map.format = plan.layout.format, map.occ_bits = plan.layout.occ_bits;
  if (method == Method::Dom) map.set_dom_exponent(st.dom_exponent);
  check_memory(plan.working_bytes(n), budget, plan.budget_name);
  map.stats.bytes_per_texel = plan.bytes_per_texel;
  params.layers = plan.layout.layers;
  params.occ_bits = plan.layout.occ_bits;
  params.occ_threshold = st.occ_threshold;
  params.format = plan.layout.format;
  params.init_slices = method == Method::DcPlus && st.dcplus_init == 1 ? st.dcplus_init_slices : 0;
  int lloyd_left = method == Method::DcPlus ? st.dcplus_lloyd_steps : 0;
  if (method == Method::Dom)
    for (int k = 0; k < st.dom_layers; ++k)
      params.dom_layer_end[k] = map.dom_layer_end[k];

  // The tile program, where this build may use one: the plan's passes in one dispatch, its work
  // buffers in registers (only the map is allocated). Its sweeps: the geometry passes after the
  // first, at least 3 (tile_program_sweeps says why).
  const uint64_t sweeps = tile_program_sweeps(plan);
  if (const std::optional<VulkanBackend::TileProgram> tp = tile_programs_ ? backend_.tile_program(method) : std::nullopt;
      tp && tile_program_fits_loops(*tp, sweeps)) {
    for (const WorkBufferPlan& b : plan.buffers)
      if (b.id == WorkBuffer::Texels) add(HS_BINDING_TEXELS, b.name, uint64_t(n) * b.bytes_per_texel);
    const VulkanBackend::TilePrograms& knobs = backend_.tile_programs_;
    params.block_fragments = knobs.block_fragments;
    params.lloyd_steps = lloyd_left;  // dc-plus: its Lloyd passes, in one dispatch
    // Blocks that do not fit shared memory keep their lists in the spill buffer, within what the
    // memory budget leaves beside the map (checked above); the rest re-walk.
    const Buffer* spill = knobs.spill_fragments != 0 ? backend_.spill_buffer(budget - plan.working_bytes(n)) : nullptr;
    const uint64_t capacity = spill ? std::min(spill->size() / kSpillFragmentBytes, knobs.spill_fragments) : 0;
    params.spill_capacity = uint32_t(std::min<uint64_t>(capacity, UINT32_MAX));
    map.stats.block_stats.spill_capacity_bytes = uint64_t(params.spill_capacity) * kSpillFragmentBytes;
    buf_.at[HS_BINDING_SPILL] = spill;
    bind_buffers();
    run_.tile_program(backend_.pipeline(tp->pipeline), params, plan.passes);
    return;
  }
  for (const WorkBufferPlan& b : plan.buffers)
    add(work_buffer_binding(b.id), b.name, uint64_t(n + (b.id == WorkBuffer::ExactOffsets ? 1 : 0)) * b.bytes_per_texel);
  bind_buffers();

  for (const PassPlan& p : plan.passes) {
    const ComputePipeline& pipe = backend_.pipeline(pass_pipeline(p, dev_.info().float64));
    gpu::PassParams pass_params = params;  // dc-plus: the last Lloyd step sets the occupancy bits
    if (p.id == PassId::DcPlusLloyd && --lloyd_left == 0) {
      pass_params.flags |= HS_FLAG_DCPLUS_BITS;
      if (plan.layout.format & HS_DCPLUS_FRONT_CELLS) pass_params.flags |= HS_FLAG_DCPLUS_FRONT_CELLS;
    }
    if (p.kind == PassKind::Geometry) run_.geometry(p.name, pipe, pass_params);
    else run_.per_texel(p.name, pipe, params);
    if (p.id != PassId::ExactCount) continue;
    // Offsets on the host: it needs the total to size (and budget) the fragment buffers (a wait).
    std::vector<uint32_t> count(n);
    download(*buf_.at[HS_BINDING_EXACT_OFFSETS], count.data(), n * sizeof(uint32_t));
    const uint64_t total = std::accumulate(count.begin(), count.end(), uint64_t(0));
    const uint32_t deepest = n ? *std::max_element(count.begin(), count.end()) : 0;
    check_loop_limit(sort_back_edges(deepest), backend_.loop_limit(), dev_,
                     "sorting the deepest texel (" + std::to_string(deepest) + " fragments)");
    check_memory(exact_fragment_bytes(n, total), budget, kExactFragmentsBudgetName);
    if (total >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "exact reference: more than 2^32 fragments");
    map.exact_offsets.assign(n + 1, 0);
    for (size_t i = 0; i < n; ++i) map.exact_offsets[i + 1] = map.exact_offsets[i] + count[i];
    dev_.upload(*buf_.at[HS_BINDING_EXACT_OFFSETS], map.exact_offsets.data(), (n + 1) * sizeof(uint32_t));
    add(HS_BINDING_EXACT_DEPTH, "exact fragment depths", std::max<uint64_t>(total, 1) * sizeof(float));
    add(HS_BINDING_EXACT_T, "exact fragment optical depths", std::max<uint64_t>(total, 1) * sizeof(float));
    bind_buffers();
    map.stats.bytes_per_texel = exact_bytes_per_texel(n, total);
  }
}

}  // namespace hs::vk
