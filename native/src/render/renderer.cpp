#include "render/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "backend/shading.h"
#include "core/error.h"
#include "core/params.h"
#include "core/timing.h"
#include "render/camera.h"
#include "render/hair_color.h"
#include "shadow/texel_math.h"

namespace hs::render {
namespace {

struct HairScene {
  std::vector<Strands> effective;       // per object: radius and opacity with the material applied
  std::vector<Strands> thinned;         // per camera object, with a camera strand step > 1
  std::vector<HairShading> shading;     // per object
  std::vector<const Strands*> casters;  // objects that cast shadows
  std::vector<const Strands*> camera;   // objects the camera sees
  std::vector<uint32_t> point_object;   // object of each of the camera objects' points, concatenated
};

// Hair made only of empty, one-point or zero-length strands draws and shadows nothing.
size_t drawable_segments(const std::vector<const Strands*>& hair) {
  size_t n = 0;
  for (const Strands* s : hair)
    if (s->has_nonzero_segment()) n += s->segment_count();
  return n;
}

// Every `step`-th strand of `s` standing in for `step` (FrameOptions::camera_strand_step). A thin
// strand covers a pixel by about opacity x width, so that product is scaled by `step`: the opacity
// first, up to 1 (free: no more fragments), then the width (each texel more it covers is a
// fragment more per segment).
Strands thin_strands(const Strands& s, int step) {
  Strands t;
  t.offsets.assign(1, 0u);
  const bool colored = s.color.size() == s.points.size();
  for (size_t k = 0; k < s.strand_count(); k += size_t(step)) {
    const uint32_t b = s.offsets[k], e = s.offsets[k + 1];
    t.points.insert(t.points.end(), s.points.begin() + b, s.points.begin() + e);
    for (uint32_t i = b; i < e; ++i) {
      const float a = s.opacity[i];
      const float boost = a > 0.0f ? std::min(float(step), 1.0f / a) : 1.0f;
      t.opacity.push_back(std::min(1.0f, a * boost));
      t.radius.push_back(s.radius[i] * (float(step) / boost));
    }
    if (colored) t.color.insert(t.color.end(), s.color.begin() + b, s.color.begin() + e);
    t.offsets.push_back(uint32_t(t.points.size()));
  }
  return t;
}

HairScene prepare_hair(const Scene& scene, int camera_strand_step = 1) {
  HairScene h;
  for (size_t o = 0; o < scene.hair.size(); ++o) {
    const HairObject& obj = scene.hair[o];
    Strands s = obj.strands;
    for (float& r : s.radius) r *= obj.material.radius_scale;
    for (float& a : s.opacity) a = std::min(1.0f, a * obj.material.opacity);
    h.shading.push_back(hair_shading(hair_color(obj.material), obj.material.roughness));
    h.effective.push_back(std::move(s));
  }
  h.thinned.reserve(scene.hair.size());
  for (size_t o = 0; o < scene.hair.size(); ++o) {  // pointers once `effective` no longer moves
    const Strands& s = h.effective[o];
    if (scene.hair[o].casts_shadow) h.casters.push_back(&s);
    if (!scene.hair[o].visible_camera) continue;
    const Strands* seen = &s;
    if (camera_strand_step > 1) {
      h.thinned.push_back(thin_strands(s, camera_strand_step));
      seen = &h.thinned.back();
    }
    h.camera.push_back(seen);
    h.point_object.insert(h.point_object.end(), seen->points.size(), uint32_t(o));
  }
  return h;
}

// FNV-style 64-bit mixing over raw bytes, 8 at a time (a few ms for the Sintel groom).
struct Hasher {
  uint64_t h = 0x9E3779B97F4A7C15ull;
  void bytes(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      uint64_t v;
      std::memcpy(&v, p + i, 8);
      mix(v);
    }
    uint64_t tail = 0;
    std::memcpy(&tail, p + i, n - i);
    mix(tail ^ (uint64_t(n) << 56));
  }
  void mix(uint64_t v) {
    h ^= v + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    h *= 0xFF51AFD7ED558CCDull;
    h ^= h >> 33;
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    mix(v.size());
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
};

uint64_t hash_casters(const std::vector<const Strands*>& hair, const std::vector<const Mesh*>& meshes) {
  Hasher h;
  h.mix(hair.size());
  for (const Strands* s : hair) {
    h.vec(s->points);
    h.vec(s->offsets);
    h.vec(s->radius);
    h.vec(s->opacity);
  }
  h.mix(meshes.size());
  for (const Mesh* m : meshes) {
    h.vec(m->positions);
    h.vec(m->indices);
  }
  return h.h;
}

bool same_light(const Light& a, const Light& b) {
  return a.type == b.type && a.position == b.position && a.direction == b.direction &&
         a.shadow_resolution == b.shadow_resolution && a.kernel_width == b.kernel_width;
}

// Every field but `threads` (results never depend on it).
bool same_build_settings(const Settings& a, const Settings& b) {
  return a.shadow_resolution == b.shadow_resolution && a.clusters == b.clusters && a.uniform_bins == b.uniform_bins &&
         a.osm_slices == b.osm_slices && a.dom_layers == b.dom_layers && a.dom_exponent == b.dom_exponent &&
         a.kernel_width == b.kernel_width && a.receiver_bias == b.receiver_bias && a.mesh_bias == b.mesh_bias &&
         a.init_scale == b.init_scale && a.opacity_scale == b.opacity_scale && a.memory_limit_mb == b.memory_limit_mb;
}

// CameraFrame::eye_key: the hair and meshes as the camera sees them, the camera, the image size,
// the blending mode and K, the camera filter and every Settings parameter but `threads`; nothing
// of the lights. Nonzero. `epoch`: MapCache::epoch.
uint64_t eye_key(const CameraFrame& f, const RenderSettings& rs, const Settings& settings, uint64_t epoch) {
  Hasher h;
  h.mix(epoch);
  h.mix(f.hair.size());
  for (const Strands* s : f.hair) {
    h.vec(s->points);
    h.vec(s->offsets);
    h.vec(s->radius);
    h.vec(s->opacity);
  }
  h.vec(f.point_object);
  h.vec(f.mesh_positions);
  h.vec(f.mesh_indices);
  const Camera& c = f.scene->camera;
  h.mix(uint64_t(c.type));
  h.mix(uint64_t(c.sensor_fit));
  h.bytes(&c.camera_to_world, sizeof(c.camera_to_world));
  const float camera_floats[] = {c.lens_mm,   c.sensor_width_mm, c.sensor_height_mm, c.ortho_scale,     c.shift_x,
                                 c.shift_y,   c.clip_start,      c.clip_end,         rs.camera_filter};
  h.bytes(camera_floats, sizeof(camera_floats));
  h.mix(uint64_t(rs.width));
  h.mix(uint64_t(rs.height));
  h.mix(uint64_t(f.oit));
  h.mix(uint64_t(rs.oit_clusters));
  for (const ParamInfo& p : settings_params()) {
    if (std::strcmp(p.name, "threads") == 0) continue;
    const double v = get_param(settings, p.name, p.type == ParamType::Int);
    h.bytes(&v, sizeof(v));
  }
  return h.h | 1u;
}

}  // namespace

uint64_t caster_hash(const Scene& scene) {
  const HairScene hair = prepare_hair(scene);
  return hash_casters(hair.casters, scene.mesh_pointers());
}

// The eye-space clustering sizes its arrays by the shadow layer's K; the table's range must fit.
static_assert(kMaxClusters == texel::kMaxK, "core/settings.h and shadow/texel_math.h agree on K");

void validate_render_settings(const RenderSettings& rs) { validate_render_ranges(rs, "render: "); }

RenderOutput render(const Scene& scene, const RenderSettings& rs, const Settings& settings, Backend& backend,
                    const std::atomic<bool>* cancel) {
  return render(scene, rs, settings, backend, cancel, nullptr);
}

RenderOutput render(const Scene& scene, const RenderSettings& rs, const Settings& settings, Backend& backend,
                    const std::atomic<bool>* cancel, MapCache* cache, const FrameOptions& options) {
  if (options.camera_strand_step < 1 || options.camera_strand_step > kMaxCameraStrandStep)
    fail(Status::InvalidArgument, "render: camera_strand_step must be in [1, " +
                                      std::to_string(kMaxCameraStrandStep) + "] (got " +
                                      std::to_string(options.camera_strand_step) + ")");
  validate_settings(settings);
  if (scene.hair.empty() && scene.meshes.empty())
    fail(Status::InvalidArgument, "render: the scene is empty (no hair and no meshes)");
  if (!scene.has_camera) fail(Status::InvalidArgument, "render: the scene has no camera");
  validate_render_settings(rs);
  const Method shadow_method = parse_method(rs.method);
  const Method oit = parse_method(rs.oit == "clustered" ? "dc-fused" : rs.oit == "sorted" ? "exact" : rs.oit);
  const uint64_t limit = uint64_t(settings.memory_limit_mb) << 20;
  const auto check_cancel = [&] {
    if (cancel && cancel->load()) fail(Status::Cancelled, "render cancelled");
  };

  RenderOutput out;
  out.width = rs.width;
  out.height = rs.height;
  const size_t n_pixels = size_t(rs.width) * size_t(rs.height);
  if (n_pixels * 64 > limit) fail(Status::OutOfMemory, "render: the image buffers exceed memory_limit_mb");

  tbb::task_arena arena(settings.threads > 0 ? settings.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    const FrameScope frame(backend);
    auto t_prepare = Clock::now();
    HairScene hair = prepare_hair(scene, options.camera_strand_step);
    const std::vector<const Strands*>& casters = hair.casters;
    const size_t hair_segments = drawable_segments(casters);
    const size_t camera_segments = drawable_segments(hair.camera);

    // ---- one visibility map per light -----------------------------------------------------------
    std::vector<VisibilityMap> maps;
    // With a cache: reused maps are moved out of it for this frame and back when the frame ends
    // (also on an error or a cancel), so a reuse copies nothing.
    std::vector<MapCache::Entry*> borrowed(scene.lights.size(), nullptr);
    uint64_t casters_key = 0;
    if (cache) {
      ++cache->frame;
      if (hair_segments > 0) casters_key = hash_casters(casters, scene.mesh_pointers());
    }
    out.timings.push_back({"prepare hair", ms_since(t_prepare)});
    struct GiveBack {
      std::vector<MapCache::Entry*>& borrowed;
      std::vector<VisibilityMap>& maps;
      ~GiveBack() {
        for (size_t l = 0; l < borrowed.size() && l < maps.size(); ++l)
          if (borrowed[l]) borrowed[l]->map = std::move(maps[l]);
      }
    } give_back{borrowed, maps};
    for (size_t l = 0; l < scene.lights.size(); ++l) {
      check_cancel();
      if (hair_segments == 0 && scene.meshes.empty()) break;
      BuildRequest req;
      req.hair = casters;
      req.meshes = scene.mesh_pointers();
      req.light = scene.lights[l].view;
      req.settings = settings;
      req.method = shadow_method;
      req.cancel = cancel;
      if (hair_segments == 0) {
        maps.emplace_back();  // meshes only: no hair shadows (mesh self-shadowing is not modelled)
        out.map_reused.push_back(false);
        continue;
      }
      if (cache) {
        MapCache::Entry* hit = nullptr;
        for (MapCache::Entry& e : cache->entries)
          if (e.casters == casters_key && e.method == shadow_method && same_light(e.light, req.light) &&
              same_build_settings(e.settings, settings) && e.map.resolution > 0 &&
              std::find(borrowed.begin(), borrowed.end(), &e) == borrowed.end()) {
            hit = &e;
            break;
          }
        if (hit) {
          hit->last_used = cache->frame;
          hit->map.residency = {};  // the backend's copy of it went with the frame it was built in
          maps.push_back(std::move(hit->map));
          borrowed[l] = hit;
          out.map_reused.push_back(true);
          out.shadow_stats.push_back(maps.back().stats);
          out.timings.push_back({"shadow " + std::to_string(l) + " (reused)", 0.0});
          continue;
        }
      }
      maps.push_back(backend.build_visibility(req));
      if (cache) {
        // Room first (least recently used out; never one this frame borrowed), then the new map
        // goes into the cache and is borrowed back for this frame at once: no copy.
        const size_t capacity = std::max(cache->min_capacity, 2 * scene.lights.size() + 2);
        while (cache->entries.size() >= capacity) {
          auto victim = cache->entries.end();
          for (auto it = cache->entries.begin(); it != cache->entries.end(); ++it)
            if (std::find(borrowed.begin(), borrowed.end(), &*it) == borrowed.end() &&
                (victim == cache->entries.end() || it->last_used < victim->last_used))
              victim = it;
          if (victim == cache->entries.end()) break;
          cache->entries.erase(victim);
        }
        MapCache::Entry& e = cache->entries.emplace_back();
        e.light = req.light;
        e.settings = settings;
        e.method = shadow_method;
        e.casters = casters_key;
        e.last_used = cache->frame;
        borrowed[l] = &e;  // maps[l] goes back into e when the frame ends
      }
      out.map_reused.push_back(false);
      out.shadow_stats.push_back(maps.back().stats);
      out.timings.push_back({"shadow " + std::to_string(l) + " (" + std::string(method_name(shadow_method)) + ")",
                             maps.back().stats.build_ms});
      out.shadow_ms += maps.back().stats.build_ms;
    }
    const auto t_camera = Clock::now();
    CameraFrame f;
    f.scene = &scene;
    f.render = &rs;
    f.settings = &settings;
    f.memory_limit = limit;
    f.maps = &maps;
    f.camera = camera_projection(scene.camera, rs.width, rs.height);
    f.eye_position = camera_position(scene.camera);
    f.view_direction = -glm::normalize(glm::vec3(scene.camera.camera_to_world[2]));  // camera looks down -Z
    f.oit = oit;

    // The meshes the camera sees, concatenated.
    const auto t_gather = Clock::now();
    for (const Mesh& m : scene.meshes) {
      if (!m.visible_camera) continue;
      const uint32_t base = uint32_t(f.mesh_positions.size());
      f.mesh_positions.insert(f.mesh_positions.end(), m.positions.begin(), m.positions.end());
      if (m.normals.size() == m.positions.size())
        f.mesh_normals.insert(f.mesh_normals.end(), m.normals.begin(), m.normals.end());
      else
        f.mesh_normals.insert(f.mesh_normals.end(), m.positions.size(), glm::vec3(0.0f));  // flat
      f.mesh_colors.insert(f.mesh_colors.end(), m.positions.size(), m.color);
      for (uint32_t i : m.indices) f.mesh_indices.push_back(base + i);
    }
    out.timings.push_back({"mesh gather", ms_since(t_gather)});
    check_cancel();
    if (camera_segments > 0) {
      f.hair = hair.camera;
      f.point_object = std::move(hair.point_object);
      f.hair_shading = std::move(hair.shading);
    }
    // With a cache (a context's frames), the backend may keep the eye-space work for the next
    // frame whose camera, camera-visible hair and meshes and settings are the same.
    if (cache) {
      const auto t_key = Clock::now();
      f.eye_key = eye_key(f, rs, settings, cache->epoch);
      out.timings.push_back({"eye key", ms_since(t_key)});
    }
    backend.camera_view(f, cancel, out);
    out.camera_ms = ms_since(t_camera);
  });
  return out;
}

}  // namespace hs::render
