// VulkanBackend::camera_view: the CPU's camera view (cpu/camera_view.cpp) on the device.
//   host:  pipelines (built once per backend), then everything render() prepared for both
//          backends (lights' maps, meshes, hair), packed and uploaded: "camera setup"
//   GPU:   the meshes rasterized into a visibility buffer ("mesh setup", "mesh bin ...", "mesh
//          raster"), the hair projected and binned ("project", "bin ..."), then the OIT method's
//          eye-space passes over the camera raster (the light views' shaders,
//          under the CPU's "eye ..." names), then "eye resolve" (shaders/camera_resolve.comp):
//          per pixel, every hair fragment shaded with each light's V looked up in its map,
//          blended by its eye-space transmittance, then the mesh surface shaded and composited
//   then:  "readback" of the image
#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <optional>

#include <glm/geometric.hpp>

#include "camera_shared.h"
#include "core/error.h"
#include "backend/build_request.h"
#include "backend/camera_frame.h"
#include "backend/shading.h"
#include "core/timing.h"
#include "shadow/texel_math.h"
#include "vulkan/gpu_build.h"
#include "vulkan/gpu_passes.h"
#include "vulkan/vulkan_backend.h"

namespace hs::vk {


namespace {

// Every light's map and shading, concatenated into the buffers camera_shading.glsl reads: from the
// maps' host copies, or, when every map of the frame is still on the device, by device copies.
struct DeviceCopy {
  const Buffer* src;
  uint64_t bytes, dst_offset;
};
struct PackedLights {
  std::vector<gpu::GpuLight> lights;
  uint64_t texel_count = 0, exact_count = 0;  // floats (texels and opaque depths), uints (exact)
  bool on_device = false;                     // copies below, else the host arrays
  std::vector<float> texels;                  // every map's texels and opaque depth
  std::vector<uint32_t> exact;                // exact maps: CSR offsets, depths, optical depths (float bits)
  std::vector<DeviceCopy> texel_copies, exact_copies;
};

PackedLights pack_lights(const CameraFrame& f, const VulkanBackend& backend) {
  PackedLights p;
  const std::vector<SceneLight>& lights = f.scene->lights;
  const std::vector<VisibilityMap>& maps = *f.maps;
  p.on_device = true;
  for (const VisibilityMap& m : maps)
    if (m.resolution > 0 && !backend.resident(m)) p.on_device = false;
  const auto offset = [](uint64_t n) {
    if (n >= HS_NO_OFFSET) fail(Status::OutOfMemory, "Vulkan camera view: the lights' maps exceed 2^32 entries");
    return uint32_t(n);
  };
  const auto add_texels = [&](const auto& host, const Buffer* device) {  // texels or opaque depth
    const uint32_t at = offset(p.texel_count);
    if (p.on_device) p.texel_copies.push_back({device, host.size() * 4, uint64_t(at) * 4});
    else p.texels.insert(p.texels.end(), host.begin(), host.end());
    p.texel_count += host.size();
    return at;
  };
  const auto add_exact = [&](const void* host, uint64_t count, const Buffer* device) {
    const uint32_t at = offset(p.exact_count);
    if (p.on_device) {
      p.exact_copies.push_back({device, count * 4, uint64_t(at) * 4});
    } else {
      p.exact.resize(at + count);
      if (count) std::memcpy(&p.exact[at], host, count * 4);
    }
    p.exact_count += count;
    return at;
  };
  for (size_t l = 0; l < lights.size(); ++l) {
    gpu::GpuLight g{};
    const SceneLight& sl = lights[l];
    g.type = int(sl.view.type);
    g.position_x = sl.view.position.x, g.position_y = sl.view.position.y, g.position_z = sl.view.position.z;
    const glm::vec3 dir = glm::normalize(sl.view.direction);  // shading.h normalises it each time
    g.direction_x = dir.x, g.direction_y = dir.y, g.direction_z = dir.z;
    g.power = sl.shading.power;
    g.color_r = sl.shading.color.x, g.color_g = sl.shading.color.y, g.color_b = sl.shading.color.z;
    g.cos_half = std::cos(0.5f * sl.shading.spot_size);
    g.spot_blend = sl.shading.spot_blend;
    g.opaque_offset = HS_NO_OFFSET;
    const VisibilityMap* m = l < maps.size() && maps[l].resolution > 0 ? &maps[l] : nullptr;
    if (m) {
      const VulkanBackend::ResidentMap* r = p.on_device ? backend.resident(*m) : nullptr;
      g.has_map = 1;
      const glm::mat4& v = m->view.view_matrix();
      for (int c = 0; c < 4; ++c)
        for (int rr = 0; rr < 4; ++rr) g.view[c * 4 + rr] = v[c][rr];
      g.perspective = m->view.perspective() ? 1u : 0u;
      g.method = int(m->method);
      g.resolution = m->resolution;
      g.layers = m->layers;
      g.stride = m->stride;
      g.format = m->format;
      g.scale = m->view.scale();
      g.center_x = m->view.center_x();
      g.center_y = m->view.center_y();
      g.near_z = m->view.near_z();
      g.far_z = m->view.far_z();
      g.receiver_bias = m->receiver_bias;
      if (m->method == Method::Dom)
        for (int k = 0; k < m->layers && k < HS_MAX_K; ++k)
          g.dom_layer_end[k] = m->dom_layer_end[k];
      g.texel_offset = add_texels(m->texels, r ? r->texels.get() : nullptr);
      if (!m->opaque_depth.empty()) g.opaque_offset = add_texels(m->opaque_depth, r ? r->opaque.get() : nullptr);
      if (m->method == Method::Exact) {
        g.exact_offset = add_exact(m->exact_offsets.data(), m->exact_offsets.size(), r ? r->exact_offsets.get() : nullptr);
        g.exact_depth_at = add_exact(m->exact_depth.data(), m->exact_depth.size(), r ? r->exact_depth.get() : nullptr);
        g.exact_t_at =
            add_exact(m->exact_optical_depth.data(), m->exact_optical_depth.size(), r ? r->exact_t.get() : nullptr);
        offset(p.exact_count);
      }
    }
    p.lights.push_back(g);
  }
  return p;
}

// Loop back-edges camera_shading.glsl runs per hair fragment: the light loop (and its exit) and,
// for uniform and osm, the loop over their bins (by 8) in the lookups of a light's 4 texels. The
// bisections of exact are unrolled. dc-plus's loop over a texel's runs of occupancy bits is not
// counted: bounding it by the map's most runs refused frames llvmpipe ran (the shaders' count
// catches a loop it cut). llvmpipe runs every branch
// under a mask, so each segment of a tile costs this whether or not it draws; counted twice per
// iteration, which matched what its limit cut on Sintel (the shaders' own count is the backstop).
uint64_t back_edges_per_fragment(const CameraFrame& f) {
  const uint64_t lights = f.scene->lights.size();
  uint64_t n = 2 * (lights + 1);
  for (size_t l = 0; l < lights && l < f.maps->size(); ++l) {
    const VisibilityMap& m = (*f.maps)[l];
    if (m.method == Method::Uniform || m.method == Method::Osm) n += 4 * (uint64_t(m.layers) / 8 + 2);
  }
  return n;
}

// The resolve pipeline for the lights' maps: one per method family (camera_shading.glsl). Every
// map of a frame has the frame's shadow method; anything else is refused (the CPU takes over).
std::string resolve_pipeline(const CameraFrame& f) {
  std::optional<Method> method;
  for (const VisibilityMap& m : *f.maps) {
    if (m.resolution == 0) continue;
    if (method && *method != m.method)
      fail(Status::Unsupported, "Vulkan camera view: the lights' maps use different methods");
    method = m.method;
  }
  switch (method.value_or(Method::Dc)) {
    case Method::Dc:
    case Method::DcFused: return "camera_resolve_bins";
    case Method::Uniform:
    case Method::Osm: return "camera_resolve_uniform";
    case Method::Dom: return "camera_resolve_dom";
    case Method::Depth: return "camera_resolve_depth";
    case Method::Exact: return "camera_resolve_exact";
    case Method::Occ:
    case Method::Avsm:
    case Method::Moments:
    case Method::Fom:
      fail(Status::Unsupported, std::string("Vulkan camera view: no lookup for the baseline '") +
                                    method_name(*method) + "' (CPU only)");
    case Method::DcPlus: return "camera_resolve_dcplus";
  }
  return "camera_resolve_bins";
}

}  // namespace

// The camera view's inputs on the device, as the passes bind them.
struct CameraInputs {
  const Buffer* mesh_depth = nullptr;
  const Buffer* surface = nullptr;
  const Buffer* image = nullptr;
  const Buffer* vertices = nullptr;
  const Buffer* indices = nullptr;
};

void VulkanBackend::build_camera_pipelines(const CameraFrame& f) {
  for (const char* name : {"bin_project", "bin_count", "bin_offsets", "bin_fill", "bin_sort"}) pipeline(name);
  for (const char* name : {"mesh_setup", "mesh_raster"}) pipeline(name);
  build_method_pipelines(f.oit);
  pipeline(resolve_pipeline(f));
}

// Every input render() prepared, packed and uploaded (or, for maps still on the device, copied).
static CameraInputs upload_camera_inputs(GpuBuild& build, const CameraFrame& f, const VulkanBackend& backend,
                                         CameraImages& out) {
  const Device& dev = build.device();
  const size_t n = f.pixel_count();
  const uint64_t limit = f.memory_limit;
  CameraInputs in;
  in.mesh_depth = &build.add(HS_BINDING_OPAQUE_DEPTH, "camera mesh depth", uint64_t(n) * sizeof(float));
  build.add_filled(HS_BINDING_POINT_OBJECT, "hair point objects", f.point_object.data(),
                   f.point_object.size() * sizeof(uint32_t));
  std::vector<gpu::GpuHairObject> objects;
  for (const HairShading& h : f.hair_shading)
    objects.push_back({h.color.x, h.color.y, h.color.z, h.exponent1, h.exponent2, 0.0f, 0.0f, 0.0f});
  build.add_filled(HS_BINDING_HAIR_OBJECTS, "hair materials", objects.data(),
                   objects.size() * sizeof(gpu::GpuHairObject));

  // Lights and their maps.
  const PackedLights lights = pack_lights(f, backend);
  check_memory((lights.texel_count + lights.exact_count) * 4, limit, "the lights' maps on the device");
  build.add_filled(HS_BINDING_LIGHTS, "lights", lights.lights.data(), lights.lights.size() * sizeof(gpu::GpuLight));
  if (lights.on_device) {  // every map is still on the device: copy there, no upload
    const auto t_copy = Clock::now();
    const Buffer& texels = build.add(HS_BINDING_LIGHT_TEXELS, "light visibility maps",
                                     std::max<uint64_t>(lights.texel_count * 4, 16));
    const Buffer& exact = build.add(HS_BINDING_LIGHT_EXACT, "light exact lists",
                                    std::max<uint64_t>(lights.exact_count * 4, 16));
    CommandBuffer copy = dev.create_command_buffer();
    copy.begin();
    for (const DeviceCopy& c : lights.texel_copies)
      if (c.bytes) copy.copy(*c.src, texels, c.bytes, 0, c.dst_offset);
    for (const DeviceCopy& c : lights.exact_copies)
      if (c.bytes) copy.copy(*c.src, exact, c.bytes, 0, c.dst_offset);
    copy.compute_barrier();
    copy.end();
    copy.submit_and_wait("the copy of the lights' maps");
    out.timings.push_back({"light maps (device copy)", ms_since(t_copy)});
  } else {
    build.add_filled(HS_BINDING_LIGHT_TEXELS, "light visibility maps", lights.texels.data(),
                     lights.texels.size() * sizeof(float));
    build.add_filled(HS_BINDING_LIGHT_EXACT, "light exact lists", lights.exact.data(),
                     lights.exact.size() * sizeof(uint32_t));
  }

  // Meshes: their vertices, and the visibility buffer the mesh passes fill.
  std::vector<gpu::GpuMeshVertex> vertices(f.mesh_positions.size());
  for (size_t v = 0; v < vertices.size(); ++v) {
    const glm::vec3 &p = f.mesh_positions[v], &nm = f.mesh_normals[v], &c = f.mesh_colors[v];
    vertices[v] = {p.x, p.y, p.z, nm.x, nm.y, nm.z, c.x, c.y, c.z};
  }
  in.vertices = &build.add_filled(HS_BINDING_MESH_VERTICES, "mesh vertices", vertices.data(),
                                  vertices.size() * sizeof(gpu::GpuMeshVertex));
  in.indices = &build.add_filled(HS_BINDING_MESH_INDICES, "mesh triangles", f.mesh_indices.data(),
                                 f.mesh_indices.size() * sizeof(uint32_t));
  in.surface = &build.add(HS_BINDING_SURFACE, "camera mesh surfaces", uint64_t(n) * sizeof(gpu::GpuSurface));

  gpu::GpuFrame frame{};
  frame.eye_x = f.eye_position.x, frame.eye_y = f.eye_position.y, frame.eye_z = f.eye_position.z;
  frame.view_x = f.view_direction.x, frame.view_y = f.view_direction.y, frame.view_z = f.view_direction.z;
  frame.perspective = f.camera.perspective ? 1u : 0u;
  frame.light_count = uint32_t(f.scene->lights.size());
  frame.ambient = f.render->ambient;
  frame.clip_start = f.scene->camera.clip_start;
  frame.clip_range = f.scene->camera.clip_end - f.scene->camera.clip_start;
  frame.has_hair = f.hair.empty() ? 0u : 1u;
  frame.resolve_cutoff = resolve_cutoff(*f.settings);
  build.add_filled(HS_BINDING_FRAME, "frame constants", &frame, sizeof(frame));
  check_memory(uint64_t(n) * HS_IMAGE_STRIDE * sizeof(float), limit, "the camera image on the device");
  in.image = &build.add(HS_BINDING_IMAGE, "camera image", uint64_t(n) * HS_IMAGE_STRIDE * sizeof(float));
  return in;
}

// The image the resolve pass wrote, into the host images.
static void read_camera_image(GpuBuild& build, const Buffer& image, size_t n, CameraImages& out) {
  std::vector<float> pixels(n * HS_IMAGE_STRIDE);
  build.download(image, pixels.data(), pixels.size() * sizeof(float));
  out.rgba.resize(n * 4);
  out.depth.resize(n);
  out.hair_alpha.resize(n);
  out.visibility.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const float* p = &pixels[i * HS_IMAGE_STRIDE];
    std::copy(p + HS_IMAGE_R, p + HS_IMAGE_R + 4, &out.rgba[4 * i]);
    out.depth[i] = p[HS_IMAGE_DEPTH];
    out.hair_alpha[i] = p[HS_IMAGE_HAIR_ALPHA];
    out.visibility[i] = p[HS_IMAGE_VISIBILITY];
  }
}

void VulkanBackend::camera_view(const CameraFrame& f, const std::atomic<bool>* cancel, CameraImages& out) {
  const RenderSettings& rs = *f.render;
  const size_t n = f.pixel_count();
  const int width = f.camera.width, height = f.camera.height;
  const TileGrid grid{(width + HS_TILE_SIZE - 1) / HS_TILE_SIZE, (height + HS_TILE_SIZE - 1) / HS_TILE_SIZE};
  const uint64_t limit = f.memory_limit;

  // ---- setup: pipelines, then every input uploaded -------------------------------------------
  auto t0 = Clock::now();
  camera_layout();  // Unsupported here, before any work, on a device that cannot bind it
  // The resolve reads the eye-space map as dc-fused's clusters or exact's lists; the C API also
  // lets any method blend, which the CPU handles.
  if (f.oit != Method::DcFused && f.oit != Method::Dc && f.oit != Method::Exact)
    fail(Status::Unsupported, std::string("Vulkan camera view: order-independent blending by '") +
                                  method_name(f.oit) + "' is done on the CPU (the device blends by dc, dc-fused or exact)");
  const bool has_hair = !f.hair.empty();
  build_camera_pipelines(f);
  const ComputePipeline& resolve = pipeline(resolve_pipeline(f));
  VisibilityMap eye;
  eye.method = f.oit;
  eye.resolution = width;
  eye.stats.method = f.oit;
  eye.stats.backend = "vulkan";
  GpuBuild build(*this, grid, limit, cancel, eye.stats);
  const CameraInputs in = upload_camera_inputs(build, f, *this, out);
  out.timings.push_back({"camera setup", ms_since(t0)});

  // ---- meshes, hair setup, eye-space passes, then resolve -----------------------------------------
  gpu::PassParams params{};
  params.width = width;
  params.height = height;
  params.tiles_x = grid.tiles_x;
  params.sigma = rs.camera_filter;
  params.support = 3.0f * rs.camera_filter;
  params.init_scale = f.settings->init_scale;
  params.flags = HS_FLAG_OPAQUE_DEPTH;
  // Meshes first: their depth hides the hair behind them in every pass.
  build.raster_meshes({*in.vertices, *in.indices, f.mesh_indices.size() / 3}, f.camera, f.scene->camera.clip_start,
                      0.0f, MeshTarget::CameraSurface, *in.mesh_depth, in.surface);
  if (has_hair) {
    gpu::GpuProjection projection = raster_projection_params(f.camera);
    projection.clip_start = f.scene->camera.clip_start;
    projection.clip_end = f.scene->camera.clip_end;
    projection.opacity_scale = f.settings->opacity_scale;
    const DeviceTiles tiles = build.bin_on_device(f.hair, projection, width, height, rs.camera_filter);
    build.check_densest_tile(tiles, 0, back_edges_per_fragment(f));
    Settings eye_settings = *f.settings;  // the eye-space map of the OIT method
    eye_settings.clusters = rs.oit_clusters;
    build.run_method(f.oit, eye_settings, params, limit, eye);  // the CPU's budget
  } else {  // meshes only: an empty tile grid, so the resolve pass still visits every pixel
    const std::vector<uint32_t> empty(grid.tile_count() + 1, 0);
    build.add_filled(HS_BINDING_TILE_OFFSETS, "tile offsets", empty.data(), empty.size() * sizeof(uint32_t));
  }
  params.layers = rs.oit_clusters;
  if (f.oit == Method::Exact) params.flags |= HS_FLAG_EXACT;
  build.bind_buffers(true);
  if (has_hair) build.run().geometry("resolve", resolve, params);
  else build.run().per_texel("resolve", resolve, params);
  build.finish();

  // ---- readback ------------------------------------------------------------------------------------
  t0 = Clock::now();
  read_camera_image(build, *in.image, n, out);
  eye.stats.passes.push_back({"readback", ms_since(t0), false});
  for (const PassTiming& p : eye.stats.passes) eye.stats.build_ms += p.ms;
  out.camera_stats = eye.stats;
  for (const PassTiming& p : eye.stats.passes) out.timings.push_back({"eye " + p.name, p.ms});
  out.camera_backend = "vulkan";
}

}  // namespace hs::vk
