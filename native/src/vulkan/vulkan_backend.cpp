#include "vulkan/vulkan_backend.h"

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdio>
#include <deque>
#include <mutex>
#include <numeric>
#include <optional>

#include <tbb/task_arena.h>

#include "core/error.h"
#include "cpu/pass_runner.h"
#include "cpu/triangle_raster.h"
#include "raster_shared.h"
#include "shadow/texel_math.h"
#include "vulkan/embedded_shaders.h"
#include "vulkan/light_tiles.h"
#include "vulkan/vulkan_check.h"
#include "vulkan/vulkan_device.h"

namespace hs::vk {

static_assert(HS_TILE_SIZE == cpu::kTileSize,
              "shaders/raster_shared.h and cpu/segment_raster.h agree on tiles");
static_assert(HS_MAX_K == texel::kMaxK, "shaders/raster_shared.h and shadow/texel_math.h agree on K");
static_assert(sizeof(gpu::GpuPoint) == sizeof(cpu::ProjectedPoint), "points upload unchanged");
static_assert(offsetof(cpu::ProjectedPoint, opacity) == offsetof(gpu::GpuPoint, opacity),
              "points upload unchanged");
static_assert(texel::kCdfTableSize == 1025, "shaders/texel_math.glsl hard-codes the table size");

namespace {

using cpu::Clock;
using cpu::ms_since;

constexpr float kNoDepth = 2.0f;  // as cpu_backend.cpp

// The buffers of one build, by binding. Missing ones are bound to a small placeholder. A deque:
// adding a buffer keeps the others where they are.
struct BuildBuffers {
  std::deque<Buffer> owned;
  const Buffer* at[HS_BINDING_COUNT] = {};

  const Buffer& add(const Device& device, int binding, const std::string& name, uint64_t bytes) {
    owned.push_back(device.create_buffer(name, bytes, MemoryKind::DeviceLocal));
    at[binding] = &owned.back();
    return owned.back();
  }
  std::vector<const Buffer*> bindings(const Buffer& placeholder) const {
    std::vector<const Buffer*> out(HS_BINDING_COUNT);
    for (int i = 0; i < HS_BINDING_COUNT; ++i) out[size_t(i)] = at[i] ? at[i] : &placeholder;
    return out;
  }
};

// Loop back-edges one invocation of a geometry pass runs over a tile of `entries` segments
// (tile_raster.glsl: the batch loop, and the segment loop unrolled by HS_SEGMENT_UNROLL), plus
// the pass's own loops.
uint64_t geometry_back_edges(uint64_t entries, uint64_t own_loops) {
  return entries / HS_SEGMENT_UNROLL + 2 * (entries / HS_SEGMENT_BATCH + 1) + own_loops + 16;
}

// exact_sort.comp over a texel of n fragments: heapify (n / 2), extract (n), prefix sum (n); the
// sift-down is unrolled.
uint64_t sort_back_edges(uint64_t n) { return n / 2 + 2 * n + 16; }

void check_loop_limit(uint64_t need, uint64_t limit, const Device& dev, const std::string& what) {
  if (limit == 0 || need <= limit) return;
  fail(Status::Unsupported, "Vulkan: " + dev.info().describe() + " ends every shader loop after " +
                                std::to_string(limit) + " iterations, and " + what + " needs about " +
                                std::to_string(need) +
                                "; raise shadow_resolution, or use the cpu backend or a driver "
                                "without this limit (it is llvmpipe's, in Mesa 22)");
}

// Runs passes one submission each (cancellation and device loss are noticed between passes),
// timed by GPU timestamps around the dispatch when the queue has them, else on the host.
class GpuPassRunner {
 public:
  GpuPassRunner(const Device& device, const LightTiles& tiles, const Buffer& tile_fragments,
                const std::atomic<bool>* cancel, BuildStats& stats)
      : device_(device),
        tiles_(tiles),
        tile_fragments_(tile_fragments),
        cancel_(cancel),
        stats_(stats),
        cmd_(device.create_command_buffer()),
        queries_(device.create_timestamp_queries(2)) {}

  void use(const DescriptorSet& set) { set_ = &set; }

  // A rasterization of every segment: one workgroup per tile. The first one counts fragments.
  void geometry(const char* name, const ComputePipeline& p, gpu::PassParams params) {
    const bool count = stats_.geometry_passes == 0;
    if (count) params.flags |= HS_FLAG_COUNT_FRAGMENTS;
    run(name, p, params, true);
    if (count) {
      std::vector<uint32_t> per_tile(tiles_.tile_count());
      device_.download(tile_fragments_, per_tile.data(), per_tile.size() * sizeof(uint32_t));
      stats_.fragments = std::accumulate(per_tile.begin(), per_tile.end(), uint64_t(0));
    }
    ++stats_.geometry_passes;
  }
  // A step per texel over the same grid.
  void per_texel(const char* name, const ComputePipeline& p, const gpu::PassParams& params) {
    run(name, p, params, false);
  }

 private:
  void run(const char* name, const ComputePipeline& p, const gpu::PassParams& params, bool geometry) {
    throw_if_cancelled();
    const bool timestamps = device_.info().timestamps;
    cmd_.begin();
    if (timestamps) {
      cmd_.reset_queries(queries_);
      cmd_.timestamp(queries_, 0);
    }
    cmd_.bind(p, *set_);
    cmd_.push_constants(p.layout(), &params, sizeof(params));
    cmd_.dispatch(uint32_t(tiles_.tiles_x), uint32_t(tiles_.tiles_y), 1);
    cmd_.compute_barrier();
    if (timestamps) cmd_.timestamp(queries_, 1);
    cmd_.end();
    const auto t0 = Clock::now();
    cmd_.submit_and_wait(std::string("the '") + name + "' pass");
    const double ms = timestamps ? queries_.elapsed_ms(0, 1) : ms_since(t0);
    stats_.passes.push_back({name, ms, geometry});
    throw_if_cancelled();
  }
  void throw_if_cancelled() const {
    if (cancel_ && cancel_->load(std::memory_order_relaxed))
      fail(Status::Cancelled, "visibility build cancelled");
  }

  const Device& device_;
  const LightTiles& tiles_;
  const Buffer& tile_fragments_;
  const std::atomic<bool>* cancel_;
  BuildStats& stats_;
  CommandBuffer cmd_;
  TimestampQueries queries_;
  const DescriptorSet* set_ = nullptr;
};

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
  pipelines_.clear();
  layout_.reset();
}

std::string VulkanBackend::device_description() const { return device_->info().describe(); }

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

const ComputePipeline& VulkanBackend::pipeline(const std::string& name) {
  auto it = pipelines_.find(name);
  if (it == pipelines_.end()) {
    const EmbeddedShader& s = embedded_shader(name);
    it = pipelines_
             .emplace(name, std::make_unique<ComputePipeline>(
                                device_->create_pipeline(*layout_, name, s.words, s.word_count)))
             .first;
  }
  return *it->second;
}

VisibilityMap VulkanBackend::build_visibility(const cpu::BuildRequest& req) {
  const cpu::PreparedRequest prepared = cpu::prepare_request(req);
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
    // ---- setup: fit, project, bin (host), pipelines, uploads --------------------------------
    const auto t0 = Clock::now();
    map.view = cpu::fit_light_view(req, res);
    const LightTiles tiles = bin_light_tiles(req.hair, map.view, st, limit);
    const size_t n = size_t(res) * size_t(res);
    const Method method = req.method;
    const int K = st.clusters;

    // Pipelines first: building one (a shader compile) can take longer than a pass.
    const bool fused = method == Method::DcFused;
    std::vector<std::string> names;
    switch (method) {
      case Method::Dc:
        names = {"depth_range", "cluster_means", "means", "cluster_spread", "bins", "histogram"};
        break;
      case Method::DcFused: names = {"depth_range", "cluster_means_fused", "bins_fused", "histogram"}; break;
      case Method::Uniform: names = {"depth_range", "uniform_histogram"}; break;
      case Method::Osm: names = {"osm_slices"}; break;
      case Method::Dom: names = {"dom_front", "dom_layers"}; break;
      case Method::Depth: names = {"depth_map"}; break;
      case Method::Exact:
        names = {"exact_count", "exact_fill", dev.info().float64 ? "exact_sort_f64" : "exact_sort"};
        break;
    }
    for (const std::string& name : names) pipeline(name);
    const uint64_t max_loops = loop_limit();
    uint32_t densest_tile = 0;
    for (uint32_t t = 0; t < tiles.tile_count(); ++t)
      densest_tile = std::max(densest_tile, tiles.tile_offsets[t + 1] - tiles.tile_offsets[t]);
    const uint64_t own_loops = method == Method::Uniform ? uint64_t(st.uniform_bins)
                               : method == Method::Osm   ? uint64_t(st.osm_slices)
                                                         : 0;
    check_loop_limit(geometry_back_edges(densest_tile, own_loops), max_loops, dev,
                     "the densest tile (" + std::to_string(densest_tile) + " segments)");

    BuildBuffers buf;
    const Buffer& placeholder =
        buf.owned.emplace_back(dev.create_buffer("placeholder", 16, MemoryKind::DeviceLocal));
    const auto upload = [&](int binding, const char* name, const void* data, uint64_t bytes) {
      dev.upload(buf.add(dev, binding, name, bytes), data, bytes);
    };
    upload(HS_BINDING_POINTS, "projected hair points", tiles.points.data(),
           tiles.points.size() * sizeof(gpu::GpuPoint));
    upload(HS_BINDING_SEGMENTS, "segment list", tiles.segment_first_point.data(),
           tiles.segment_first_point.size() * sizeof(uint32_t));
    upload(HS_BINDING_TILE_OFFSETS, "tile offsets", tiles.tile_offsets.data(),
           tiles.tile_offsets.size() * sizeof(uint32_t));
    upload(HS_BINDING_TILE_SEGMENTS, "segment tile lists", tiles.tile_segments.data(),
           tiles.tile_segments.size() * sizeof(uint32_t));
    upload(HS_BINDING_CDF, "Gaussian CDF table", texel::gaussian_cdf_table().value,
           sizeof(float) * texel::kCdfTableSize);
    const Buffer& tile_fragments = buf.add(dev, HS_BINDING_TILE_FRAGMENTS, "fragment counts per tile",
                                           uint64_t(tiles.tile_count()) * sizeof(uint32_t));
    stats.passes.push_back({"setup", ms_since(t0), false});

    gpu::PassParams params{};
    params.width = tiles.width;
    params.height = tiles.height;
    params.tiles_x = tiles.tiles_x;
    params.sigma = st.kernel_width;
    params.support = 3.0f * st.kernel_width;
    params.init_scale = st.init_scale;
    if (!req.meshes.empty()) {
      const auto t1 = Clock::now();
      cpu::check_memory(uint64_t(res) * uint64_t(res) * 24, limit, "mesh depth");
      map.opaque_depth = cpu::mesh_depth(req.meshes, map.view, st.mesh_bias);
      upload(HS_BINDING_OPAQUE_DEPTH, "mesh opaque depth", map.opaque_depth.data(),
             map.opaque_depth.size() * sizeof(float));
      params.flags |= HS_FLAG_OPAQUE_DEPTH;
      stats.passes.push_back({"mesh depth", ms_since(t1), false});
    }
    const uint64_t budget = limit > tiles.memory_bytes() ? limit - tiles.memory_bytes() : 0;

    // ---- per-method buffers (the CPU's budget checks, then device allocations) --------------
    const auto texel_buffer = [&](int binding, const char* name, uint64_t per_texel_bytes) -> const Buffer& {
      return buf.add(dev, binding, name, uint64_t(n) * per_texel_bytes);
    };
    switch (method) {
      case Method::Dc:
      case Method::DcFused:
        map.layers = K, map.stride = 3 * K;
        cpu::check_memory(n * sizeof(float) * uint64_t(2 + (fused ? 3 : 2) * K + K + 3 * K) + n, budget,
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
        cpu::check_memory(n * sizeof(float) * uint64_t(2 + st.uniform_bins), budget, "uniform histogram");
        texel_buffer(HS_BINDING_DEPTH_RANGE, "depth range per texel", 8);
        texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4 * uint64_t(map.stride));
        params.layers = st.uniform_bins;
        map.stats.bytes_per_texel = 4.0 * (st.uniform_bins + 2);
        break;
      case Method::Osm:
        map.layers = st.osm_slices, map.stride = st.osm_slices;
        cpu::check_memory(n * sizeof(float) * uint64_t(st.osm_slices), budget, "opacity shadow map");
        texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4 * uint64_t(map.stride));
        params.layers = st.osm_slices;
        map.stats.bytes_per_texel = 4.0 * st.osm_slices;
        break;
      case Method::Dom:
        map.layers = st.dom_layers, map.stride = 1 + st.dom_layers;
        map.dom_exponent = st.dom_exponent;
        cpu::check_memory(n * sizeof(float) * uint64_t(1 + st.dom_layers), budget, "deep opacity map");
        texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4 * uint64_t(map.stride));
        params.layers = st.dom_layers;
        for (int k = 0; k < st.dom_layers; ++k)
          params.dom_layer_end[k] = texel::dom_layer_end(k, st.dom_layers, st.dom_exponent, 1.0f);
        map.stats.bytes_per_texel = 4.0 * (1 + st.dom_layers);
        break;
      case Method::Depth:
        map.layers = 1, map.stride = 1;
        cpu::check_memory(n * sizeof(float), budget, "depth map");
        texel_buffer(HS_BINDING_TEXELS, "visibility map texels", 4);
        map.stats.bytes_per_texel = 4.0;
        break;
      case Method::Exact:
        map.layers = 0, map.stride = 0;
        cpu::check_memory(n * sizeof(uint32_t) * 2, budget, "exact reference (offsets)");
        buf.add(dev, HS_BINDING_EXACT_OFFSETS, "exact fragment offsets",
                (uint64_t(n) + 1) * sizeof(uint32_t));
        break;
    }

    DescriptorSet set = dev.create_descriptor_set(*layout_, buf.bindings(placeholder));
    GpuPassRunner run(dev, tiles, tile_fragments, req.cancel, stats);
    run.use(set);

    // ---- passes: cpu_backend.cpp's, in its order, under its names ----------------------------
    std::optional<DescriptorSet> exact_set;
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
        check_loop_limit(sort_back_edges(deepest), max_loops, dev,
                         "sorting the deepest texel (" + std::to_string(deepest) + " fragments)");
        cpu::check_memory(total * 8 + n * 8, budget, "exact reference (every fragment)");
        if (total >= (uint64_t(1) << 32))
          fail(Status::OutOfMemory, "exact reference: more than 2^32 fragments");
        map.exact_offsets.assign(n + 1, 0);
        for (size_t i = 0; i < n; ++i) map.exact_offsets[i + 1] = map.exact_offsets[i] + count[i];
        dev.upload(*buf.at[HS_BINDING_EXACT_OFFSETS], map.exact_offsets.data(), (n + 1) * sizeof(uint32_t));
        buf.add(dev, HS_BINDING_EXACT_DEPTH, "exact fragment depths", total * sizeof(float));
        buf.add(dev, HS_BINDING_EXACT_T, "exact fragment optical depths", total * sizeof(float));
        exact_set.emplace(dev.create_descriptor_set(*layout_, buf.bindings(placeholder)));
        run.use(*exact_set);
        run.geometry("fill", pipeline("exact_fill"), params);
        run.per_texel("sort", pipeline(dev.info().float64 ? "exact_sort_f64" : "exact_sort"), params);
        map.stats.bytes_per_texel = (4.0 * double(n + 1) + 8.0 * double(total)) / double(n);
        break;
      }
    }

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
    stats.passes.push_back({"readback", ms_since(t2), false});
    // Host tile lists plus everything the device held at once, plus the map read back.
    map.stats.peak_bytes = tiles.memory_bytes() + (dev.peak_bytes() - device_base) + map.texels.size() * 4 +
                           map.exact_depth.size() * 8 + map.exact_offsets.size() * 4 +
                           map.opaque_depth.size() * 4;
  });
  for (const PassTiming& p : map.stats.passes) map.stats.build_ms += p.ms;
  return map;
}

// ---------------------------------------------------------------------------------------------
std::unique_ptr<VulkanBackend> create_backend_for(const std::string& selection) {
  if (selection == "vulkan") return VulkanBackend::create(DeviceChoice::Any);
  try {
    return VulkanBackend::create(DeviceChoice::GpuOnly);
  } catch (const Error& e) {
    // Said once per process: contexts are created often (every Blender render).
    static std::once_flag once;
    std::call_once(
        once, [&] { std::fprintf(stderr, "hairshadow: backend \"auto\" uses the CPU: %s\n", e.what()); });
    return nullptr;
  }
}

}  // namespace hs::vk
