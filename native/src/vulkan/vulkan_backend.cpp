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
#include "shadow/texel_math.h"
#include "vulkan/embedded_shaders.h"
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

void VulkanBackend::bin_items(DeviceTiles& t, uint64_t items, uint32_t flags, const std::string& prefix,
                              uint64_t limit, BuildBuffers& buf, const Buffer& placeholder, GpuPassRunner& run,
                              std::deque<DescriptorSet>& sets) {
  const Device& dev = *device_;
  const uint32_t tiles = t.grid.tile_count();
  const std::vector<uint32_t> zeros(size_t(tiles) + 3, 0);
  const Buffer& counts =
      buf.add_filled(dev, HS_BINDING_TILE_COUNTS, "tile counts", zeros.data(), zeros.size() * sizeof(uint32_t));
  buf.add(dev, HS_BINDING_TILE_OFFSETS, "tile offsets", (uint64_t(tiles) + 1) * sizeof(uint32_t));
  gpu::PassParams params{};
  params.width = t.width;
  params.height = t.height;
  params.tiles_x = t.grid.tiles_x;
  params.flags = flags;
  sets.push_back(dev.create_descriptor_set(*layout_, buf.bindings(placeholder, HS_BINDING_COUNT)));
  run.use(sets.back());
  run.dispatch((prefix + "bin count").c_str(), pipeline("bin_count"), params, (items + 255) / 256);
  run.dispatch((prefix + "bin offsets").c_str(), pipeline("bin_offsets"), params, 1);
  std::vector<uint32_t> totals(zeros.size());
  dev.download(counts, totals.data(), totals.size() * sizeof(uint32_t));
  t.entries = totals[tiles];
  t.densest = totals[size_t(tiles) + 1];
  const uint64_t bytes = t.entries * sizeof(uint32_t) + t.points * sizeof(gpu::GpuPoint);
  if (totals[size_t(tiles) + 2] != 0 || bytes > limit)
    fail(Status::OutOfMemory, "the " + std::string(prefix.empty() ? "segment" : "triangle") + " tile lists need " +
                                  (totals[size_t(tiles) + 2] ? std::string("over 16 GiB")
                                                             : std::to_string(bytes >> 20) + " MiB") +
                                  ", over memory_limit_mb; lower the resolution or kernel_width");
  buf.add(dev, HS_BINDING_TILE_SEGMENTS, prefix.empty() ? "segment tile lists" : "triangle tile lists",
          std::max<uint64_t>(t.entries, 1) * sizeof(uint32_t));
  sets.push_back(dev.create_descriptor_set(*layout_, buf.bindings(placeholder, HS_BINDING_COUNT)));
  run.use(sets.back());
  run.dispatch((prefix + "bin fill").c_str(), pipeline("bin_fill"), params, (items + 255) / 256);
  check_loop_limit(bin_sort_back_edges(t.densest), loop_limit(), dev,
                   "sorting the densest tile (" + std::to_string(t.densest) + " entries)");
  run.per_texel((prefix + "bin sort").c_str(), pipeline("bin_sort"), params);
}

DeviceTiles VulkanBackend::bin_on_device(const std::vector<const Strands*>& hair, const gpu::GpuProjection& base,
                                         int width, int height, float kernel_width, uint64_t limit,
                                         BuildBuffers& buf, const Buffer& placeholder, GpuPassRunner& run,
                                         std::deque<DescriptorSet>& sets) {
  const Device& dev = *device_;
  // The SegmentRaster constructor's refusals, in its words.
  if (!(kernel_width > 0.0f && kernel_width <= 64.0f))
    fail(Status::InvalidArgument, "kernel_width must be in (0, 64] texels");
  if (width <= 0 || height <= 0) fail(Status::InvalidArgument, "raster size must be positive");
  DeviceTiles t;
  t.width = width, t.height = height;
  t.grid = {(width + HS_TILE_SIZE - 1) / HS_TILE_SIZE, (height + HS_TILE_SIZE - 1) / HS_TILE_SIZE};
  for (const Strands* s : hair) t.points += s->point_count();
  if (t.points >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "more than 2^32 hair points");
  // In a frame the same strands (every light's casters, often the camera's hair too) are packed
  // and uploaded once.
  std::vector<size_t> sizes;
  for (const Strands* s : hair) sizes.push_back(s->point_count());
  const ResidentStrands* cached = nullptr;
  for (const ResidentStrands& r : resident_strands_)
    if (r.strands == hair && r.sizes == sizes) cached = &r;
  if (cached) {
    t.segments = cached->segments_count;
    buf.at[HS_BINDING_STRAND_POINTS] = cached->points.get();
    buf.at[HS_BINDING_SEGMENTS] = cached->segments.get();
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
    buf.add_filled(dev, HS_BINDING_STRAND_POINTS, "hair points", packed.data(), packed.size() * sizeof(packed[0]));
    buf.add_filled(dev, HS_BINDING_SEGMENTS, "segment list", segments.data(), segments.size() * sizeof(uint32_t));
    if (in_frame_) {  // kept for the frame's next build over the same strands
      ResidentStrands r;
      r.strands = hair;
      r.sizes = sizes;
      r.segments_count = t.segments;
      r.points = std::make_unique<Buffer>(buf.take(HS_BINDING_STRAND_POINTS));
      r.segments = std::make_unique<Buffer>(buf.take(HS_BINDING_SEGMENTS));
      resident_strands_.push_back(std::move(r));
      buf.at[HS_BINDING_STRAND_POINTS] = resident_strands_.back().points.get();
      buf.at[HS_BINDING_SEGMENTS] = resident_strands_.back().segments.get();
    }
  }
  gpu::GpuProjection projection = base;
  projection.point_count = uint32_t(t.points);
  projection.segment_count = uint32_t(t.segments);
  projection.support = 3.0f * kernel_width;
  buf.add_filled(dev, HS_BINDING_PROJECTION, "projection", &projection, sizeof(projection));
  buf.add_filled(dev, HS_BINDING_CDF, "Gaussian CDF table", texel::gaussian_cdf_table().value,
                 sizeof(float) * texel::kCdfTableSize);
  buf.add(dev, HS_BINDING_POINTS, "projected hair points", t.points * sizeof(gpu::GpuPoint));

  gpu::PassParams params{};
  params.width = width;
  params.height = height;
  params.tiles_x = t.grid.tiles_x;
  sets.push_back(dev.create_descriptor_set(*layout_, buf.bindings(placeholder, HS_BINDING_COUNT)));
  run.use(sets.back());
  run.dispatch("project", pipeline("bin_project"), params, (t.points + 255) / 256);
  bin_items(t, t.segments, 0, "", limit, buf, placeholder, run, sets);
  return t;
}

void VulkanBackend::raster_meshes_on_device(const Buffer& vertices, const Buffer& indices, uint64_t triangles,
                                            const RasterProjection& proj, float clip_z, bool clip, float mesh_bias,
                                            bool light, uint64_t limit, const Buffer& opaque_depth,
                                            const Buffer* surface, GpuPassRunner& run) {
  const Device& dev = *device_;
  BuildBuffers buf;  // its own tile lists; the outputs are bound from the caller's buffers
  const Buffer& placeholder = buf.owned.emplace_back(dev.create_buffer("placeholder", 16, MemoryKind::DeviceLocal));
  std::deque<DescriptorSet> sets;
  DeviceTiles t;
  t.width = proj.width, t.height = proj.height;
  t.grid = {(proj.width + HS_TILE_SIZE - 1) / HS_TILE_SIZE, (proj.height + HS_TILE_SIZE - 1) / HS_TILE_SIZE};
  gpu::GpuProjection p = raster_projection_params(proj);
  p.clip_start = clip_z;
  p.clip_triangles = (proj.perspective || clip) ? 1u : 0u;
  p.mesh_bias = mesh_bias;
  p.segment_count = uint32_t(2 * triangles);
  if (2 * triangles >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "more than 2^31 mesh triangles");
  check_memory(2 * triangles * sizeof(gpu::GpuScreenTriangle), limit, "mesh screen triangles");
  buf.at[HS_BINDING_MESH_VERTICES] = &vertices;
  buf.at[HS_BINDING_MESH_INDICES] = &indices;
  buf.add_filled(dev, HS_BINDING_PROJECTION, "mesh projection", &p, sizeof(p));
  buf.add(dev, HS_BINDING_SCREEN_TRIANGLES, "mesh screen triangles",
          std::max<uint64_t>(2 * triangles, 1) * sizeof(gpu::GpuScreenTriangle));
  buf.at[HS_BINDING_OPAQUE_DEPTH] = &opaque_depth;
  if (surface) buf.at[HS_BINDING_SURFACE] = surface;
  buf.at[HS_BINDING_STATUS] = &run.status();
  gpu::PassParams params{};
  params.width = proj.width;
  params.height = proj.height;
  params.tiles_x = t.grid.tiles_x;
  params.flags = light ? HS_FLAG_MESH_LIGHT : 0u;
  sets.push_back(dev.create_descriptor_set(*layout_, buf.bindings(placeholder, HS_BINDING_COUNT)));
  run.use(sets.back());
  run.dispatch("mesh setup", pipeline("mesh_setup"), params, (triangles + 255) / 256);
  bin_items(t, 2 * triangles, HS_FLAG_BIN_TRIANGLES, "mesh ", limit, buf, placeholder, run, sets);
  check_loop_limit(uint64_t(t.densest) + t.densest / 64 + 16, loop_limit(), dev,
                   "the densest tile of mesh triangles (" + std::to_string(t.densest) + ")");
  run.per_texel("mesh raster", pipeline("mesh_raster"), params);
}

VulkanBackend::BinnedLists VulkanBackend::bin_light_view(const std::vector<const Strands*>& hair,
                                                          const LightView& view, const Settings& st) {
  const Device& dev = *device_;
  const int res = view.resolution();
  const TileGrid grid{(res + HS_TILE_SIZE - 1) / HS_TILE_SIZE, (res + HS_TILE_SIZE - 1) / HS_TILE_SIZE};
  BuildBuffers buf;
  const Buffer& placeholder = buf.owned.emplace_back(dev.create_buffer("placeholder", 16, MemoryKind::DeviceLocal));
  const Buffer& tile_fragments = buf.add(dev, HS_BINDING_TILE_FRAGMENTS, "fragment counts per tile",
                                         uint64_t(grid.tile_count()) * sizeof(uint32_t));
  BuildStats stats;
  GpuPassRunner run(dev, grid, tile_fragments, nullptr, stats, loop_limit() != 0);
  buf.at[HS_BINDING_STATUS] = &run.status();
  std::deque<DescriptorSet> sets;
  const DeviceTiles t = bin_on_device(hair, light_projection(view, st.opacity_scale), res, res, st.kernel_width,
                                      uint64_t(st.memory_limit_mb) << 20, buf, placeholder, run, sets);
  BinnedLists out;
  out.points.resize(t.points);
  out.tile_offsets.resize(size_t(grid.tile_count()) + 1);
  out.tile_segments.resize(t.entries);
  dev.download(*buf.at[HS_BINDING_POINTS], out.points.data(), out.points.size() * sizeof(gpu::GpuPoint));
  dev.download(*buf.at[HS_BINDING_TILE_OFFSETS], out.tile_offsets.data(), out.tile_offsets.size() * 4);
  dev.download(*buf.at[HS_BINDING_TILE_SEGMENTS], out.tile_segments.data(), out.tile_segments.size() * 4);
  return out;
}

void VulkanBackend::check_densest_tile(const DeviceTiles& tiles, uint64_t own_loops, uint64_t per_entry) {
  check_loop_limit(geometry_back_edges(tiles.densest, own_loops) + uint64_t(tiles.densest) * per_entry, loop_limit(),
                   *device_, "the densest tile (" + std::to_string(tiles.densest) + " segments)");
}

void VulkanBackend::run_method(Method method, const Settings& st, const gpu::PassParams& base_params, uint64_t budget,
                               BuildBuffers& buf, const Buffer& placeholder, GpuPassRunner& run,
                               std::deque<DescriptorSet>& sets, VisibilityMap& map) {
  const Device& dev = *device_;
  gpu::PassParams params = base_params;
  const size_t n = size_t(params.width) * size_t(params.height);
  const int K = st.clusters;
  const bool fused = method == Method::DcFused;
  const auto texel_buffer = [&](int binding, const char* name, uint64_t per_texel_bytes) -> const Buffer& {
    return buf.add(dev, binding, name, uint64_t(n) * per_texel_bytes);
  };
  // ---- per-method buffers (the CPU's budget checks, then device allocations) --------------
  switch (method) {
    case Method::Dc:
    case Method::DcFused:
      map.layers = K, map.stride = 3 * K;
      check_memory(n * sizeof(float) * uint64_t(2 + (fused ? 3 : 2) * K + K + 3 * K) + n, budget,
                        "density clustering");
      texel_buffer(HS_BINDING_DEPTH_RANGE, "depth range per texel", 8);
      texel_buffer(HS_BINDING_SUMS, "cluster sums per texel", 4 * uint64_t((fused ? 3 : 2) * K));
      texel_buffer(HS_BINDING_MEANS, "cluster means per texel", 4 * uint64_t(K));
      texel_buffer(HS_BINDING_CLUSTER_COUNT, "cluster counts per texel", 4);
      texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4 * uint64_t(map.stride));
      params.layers = K;
      map.stats.bytes_per_texel = 12.0 * K;
      break;
    case Method::Uniform:
      map.layers = st.uniform_bins, map.stride = 2 + st.uniform_bins;
      check_memory(n * sizeof(float) * uint64_t(2 + st.uniform_bins), budget, "uniform histogram");
      texel_buffer(HS_BINDING_DEPTH_RANGE, "depth range per texel", 8);
      texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4 * uint64_t(map.stride));
      params.layers = st.uniform_bins;
      map.stats.bytes_per_texel = 4.0 * (st.uniform_bins + 2);
      break;
    case Method::Osm:
      map.layers = st.osm_slices, map.stride = st.osm_slices;
      check_memory(n * sizeof(float) * uint64_t(st.osm_slices), budget, "opacity shadow map");
      texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4 * uint64_t(map.stride));
      params.layers = st.osm_slices;
      map.stats.bytes_per_texel = 4.0 * st.osm_slices;
      break;
    case Method::Dom:
      map.layers = st.dom_layers, map.stride = 1 + st.dom_layers;
      map.dom_exponent = st.dom_exponent;
      check_memory(n * sizeof(float) * uint64_t(1 + st.dom_layers), budget, "deep opacity map");
      texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4 * uint64_t(map.stride));
      params.layers = st.dom_layers;
      for (int k = 0; k < st.dom_layers; ++k)
        params.dom_layer_end[k] = texel::dom_layer_end(k, st.dom_layers, st.dom_exponent, 1.0f);
      map.stats.bytes_per_texel = 4.0 * (1 + st.dom_layers);
      break;
    case Method::Depth:
      map.layers = 1, map.stride = 1;
      check_memory(n * sizeof(float), budget, "depth map");
      texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4);
      map.stats.bytes_per_texel = 4.0;
      break;
    case Method::Exact:
      map.layers = 0, map.stride = 0;
      check_memory(n * sizeof(uint32_t) * 2, budget, "exact reference (offsets)");
      buf.add(dev, HS_BINDING_EXACT_OFFSETS, "exact fragment offsets", (uint64_t(n) + 1) * sizeof(uint32_t));
      break;
  }
  sets.push_back(dev.create_descriptor_set(*layout_, buf.bindings(placeholder, HS_BINDING_COUNT)));
  run.use(sets.back());

  // ---- passes: cpu_backend.cpp's, in its order, under its names ----------------------------
  switch (method) {
    case Method::Dc:
      run.geometry("depth range", pipeline("depth_range"), params);
      run.geometry("cluster means", pipeline("cluster_means"), params);
      run.per_texel("means", pipeline("means"), params);
      run.geometry("cluster spread", pipeline("cluster_spread"), params);
      run.per_texel("bins", pipeline("bins"), params);
      run.geometry("histogram", pipeline("histogram"), params);
      break;
    case Method::DcFused:
      run.geometry("depth range", pipeline("depth_range"), params);
      run.geometry("cluster means+spread", pipeline("cluster_means_fused"), params);
      run.per_texel("bins", pipeline("bins_fused"), params);
      run.geometry("histogram", pipeline("histogram"), params);
      break;
    case Method::Uniform:
      run.geometry("depth range", pipeline("depth_range"), params);
      run.geometry("histogram", pipeline("uniform_histogram"), params);
      break;
    case Method::Osm: run.geometry("slices", pipeline("osm_slices"), params); break;
    case Method::Dom:
      run.geometry("front depth", pipeline("dom_front"), params);
      run.geometry("layers", pipeline("dom_layers"), params);
      break;
    case Method::Depth: run.geometry("depth", pipeline("depth_map"), params); break;
    case Method::Exact: {
      run.geometry("count", pipeline("exact_count"), params);
      // Offsets on the host: it needs the total to size (and budget) the fragment buffers.
      std::vector<uint32_t> count(n);
      dev.download(*buf.at[HS_BINDING_EXACT_OFFSETS], count.data(), n * sizeof(uint32_t));
      const uint64_t total = std::accumulate(count.begin(), count.end(), uint64_t(0));
      const uint32_t deepest = n ? *std::max_element(count.begin(), count.end()) : 0;
      check_loop_limit(sort_back_edges(deepest), loop_limit(), dev,
                       "sorting the deepest texel (" + std::to_string(deepest) + " fragments)");
      check_memory(total * 8 + n * 8, budget, "exact reference (every fragment)");
      if (total >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "exact reference: more than 2^32 fragments");
      map.exact_offsets.assign(n + 1, 0);
      for (size_t i = 0; i < n; ++i) map.exact_offsets[i + 1] = map.exact_offsets[i] + count[i];
      dev.upload(*buf.at[HS_BINDING_EXACT_OFFSETS], map.exact_offsets.data(), (n + 1) * sizeof(uint32_t));
      buf.add(dev, HS_BINDING_EXACT_DEPTH, "exact fragment depths", std::max<uint64_t>(total, 1) * sizeof(float));
      buf.add(dev, HS_BINDING_EXACT_T, "exact fragment optical depths", std::max<uint64_t>(total, 1) * sizeof(float));
      sets.push_back(dev.create_descriptor_set(*layout_, buf.bindings(placeholder, HS_BINDING_COUNT)));
      run.use(sets.back());
      run.geometry("fill", pipeline("exact_fill"), params);
      run.per_texel("sort", pipeline(dev.info().float64 ? "exact_sort_f64" : "exact_sort"), params);
      map.stats.bytes_per_texel = (4.0 * double(n + 1) + 8.0 * double(total)) / double(n);
      break;
    }
  }
}

VisibilityMap VulkanBackend::build_visibility(const BuildRequest& req) {
  const PreparedRequest prepared = prepare_request(req);
  const Settings& st = prepared.settings;
  const int res = prepared.resolution;
  const uint64_t limit = prepared.memory_limit;
  const Device& dev = *device_;
  dev.reset_peak();
  const uint64_t device_base = dev.allocated_bytes();

  VisibilityMap map;
  map.method = req.method;
  map.resolution = res;
  map.receiver_bias = st.receiver_bias;
  map.stats.method = req.method;
  map.stats.backend = "vulkan";
  BuildStats& stats = map.stats;

  tbb::task_arena arena(st.threads > 0 ? st.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    // ---- setup: fit (host), pipelines, then projection and binning on the device -------------
    const auto t0 = Clock::now();
    map.view = fit_light_view(req, res);
    const size_t n = size_t(res) * size_t(res);
    const Method method = req.method;
    // Pipelines first: building one (a shader compile) can take longer than a pass.
    for (const char* name : {"bin_project", "bin_count", "bin_offsets", "bin_fill", "bin_sort"}) pipeline(name);
    if (!req.meshes.empty())
      for (const char* name : {"mesh_setup", "mesh_raster"}) pipeline(name);
    for (const std::string& name : method_pipelines(method, dev.info().float64)) pipeline(name);
    const TileGrid grid{(res + HS_TILE_SIZE - 1) / HS_TILE_SIZE, (res + HS_TILE_SIZE - 1) / HS_TILE_SIZE};
    BuildBuffers buf;
    const Buffer& placeholder =
        buf.owned.emplace_back(dev.create_buffer("placeholder", 16, MemoryKind::DeviceLocal));
    const Buffer& tile_fragments = buf.add(dev, HS_BINDING_TILE_FRAGMENTS, "fragment counts per tile",
                                           uint64_t(grid.tile_count()) * sizeof(uint32_t));
    GpuPassRunner run(dev, grid, tile_fragments, req.cancel, stats, loop_limit() != 0);
    buf.at[HS_BINDING_STATUS] = &run.status();
    std::deque<DescriptorSet> sets;
    stats.passes.push_back({"setup", ms_since(t0), false});
    const DeviceTiles tiles = bin_on_device(req.hair, light_projection(map.view, st.opacity_scale), res, res,
                                            st.kernel_width, limit, buf, placeholder, run, sets);
    const uint64_t own_loops = method == Method::Uniform ? uint64_t(st.uniform_bins)
                               : method == Method::Osm   ? uint64_t(st.osm_slices)
                                                         : 0;
    check_densest_tile(tiles, own_loops, 0);

    gpu::PassParams params{};
    params.width = res;
    params.height = res;
    params.tiles_x = grid.tiles_x;
    params.sigma = st.kernel_width;
    params.support = 3.0f * st.kernel_width;
    params.init_scale = st.init_scale;
    if (!req.meshes.empty()) {
      // The CPU's mesh_depth on the device: packed on the host ("mesh depth"), rasterized in passes.
      const auto t1 = Clock::now();
      check_memory(uint64_t(res) * uint64_t(res) * 24, limit, "mesh depth");
      std::vector<gpu::GpuMeshVertex> vertices;
      std::vector<uint32_t> indices;
      for (const Mesh* m : req.meshes) {
        const uint32_t first = uint32_t(vertices.size());
        for (const glm::vec3& v : m->positions) vertices.push_back({v.x, v.y, v.z, 0, 0, 0, 0, 0, 0});
        for (uint32_t i : m->indices) indices.push_back(first + i);
      }
      const RasterProjection proj = map.view.raster_projection();
      const float clip_z = light_mesh_clip_z(proj.far_z);
      const Buffer& opaque = buf.add(dev, HS_BINDING_OPAQUE_DEPTH, "mesh opaque depth", uint64_t(n) * sizeof(float));
      const Buffer& vertex_buffer = buf.add_filled(dev, HS_BINDING_MESH_VERTICES, "mesh vertices", vertices.data(),
                                                   vertices.size() * sizeof(gpu::GpuMeshVertex));
      const Buffer& index_buffer = buf.add_filled(dev, HS_BINDING_MESH_INDICES, "mesh triangles", indices.data(),
                                                  indices.size() * sizeof(uint32_t));
      stats.passes.push_back({"mesh depth", ms_since(t1), false});
      raster_meshes_on_device(vertex_buffer, index_buffer, indices.size() / 3, proj, clip_z, false, st.mesh_bias, true,
                              limit, opaque, nullptr, run);
      params.flags |= HS_FLAG_OPAQUE_DEPTH;
    }
    const uint64_t budget = limit > tiles.memory_bytes() ? limit - tiles.memory_bytes() : 0;
    run_method(method, st, params, budget, buf, placeholder, run, sets, map);

    // ---- readback: the map's own layout ------------------------------------------------------
    const auto t2 = Clock::now();
    if (method == Method::Exact) {
      const uint64_t total = map.exact_offsets.back();
      map.exact_depth.resize(total);
      map.exact_optical_depth.resize(total);
      dev.download(*buf.at[HS_BINDING_EXACT_DEPTH], map.exact_depth.data(), total * sizeof(float));
      dev.download(*buf.at[HS_BINDING_EXACT_T], map.exact_optical_depth.data(), total * sizeof(float));
    } else {
      map.texels.resize(n * size_t(map.stride));
      dev.download(*buf.at[HS_BINDING_TEXELS], map.texels.data(), map.texels.size() * sizeof(float));
    }
    if (!req.meshes.empty()) {
      map.opaque_depth.resize(n);
      dev.download(*buf.at[HS_BINDING_OPAQUE_DEPTH], map.opaque_depth.data(), n * sizeof(float));
    }
    stats.passes.push_back({"readback", ms_since(t2), false});
    if (in_frame_) {  // keep the device copy for the camera view of this frame
      ResidentMap r;
      const auto keep = [&](int binding) { return std::make_unique<Buffer>(buf.take(binding)); };
      if (method == Method::Exact) {
        r.exact_offsets = keep(HS_BINDING_EXACT_OFFSETS);
        r.exact_depth = keep(HS_BINDING_EXACT_DEPTH);
        r.exact_t = keep(HS_BINDING_EXACT_T);
      } else {
        r.texels = keep(HS_BINDING_TEXELS);
      }
      if (!req.meshes.empty()) r.opaque = keep(HS_BINDING_OPAQUE_DEPTH);
      map.residency = {this, next_map_id_++};
      resident_.emplace(map.residency.id, std::move(r));
    }
    // Everything the device held at once, plus the map read back.
    map.stats.peak_bytes = (dev.peak_bytes() - device_base) + map.texels.size() * 4 +
                           map.exact_depth.size() * 8 + map.exact_offsets.size() * 4 +
                           map.opaque_depth.size() * 4;
  });
  for (const PassTiming& p : map.stats.passes) map.stats.build_ms += p.ms;
  return map;
}

std::unique_ptr<Backend> create_vulkan_backend(bool gpu_only) {
  return VulkanBackend::create(gpu_only ? DeviceChoice::GpuOnly : DeviceChoice::Any);
}

}  // namespace hs::vk
