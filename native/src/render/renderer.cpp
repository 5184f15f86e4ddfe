#include "render/renderer.h"

#include <algorithm>
#include <cmath>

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

HairScene prepare_hair(const Scene& scene) {
  HairScene h;
  for (size_t o = 0; o < scene.hair.size(); ++o) {
    const HairObject& obj = scene.hair[o];
    Strands s = obj.strands;
    for (float& r : s.radius) r *= obj.material.radius_scale;
    for (float& a : s.opacity) a = std::min(1.0f, a * obj.material.opacity);
    h.shading.push_back(hair_shading(hair_color(obj.material), obj.material.roughness));
    h.effective.push_back(std::move(s));
  }
  for (size_t o = 0; o < scene.hair.size(); ++o) {  // pointers once `effective` no longer moves
    const Strands& s = h.effective[o];
    if (scene.hair[o].casts_shadow) h.casters.push_back(&s);
    if (!scene.hair[o].visible_camera) continue;
    h.camera.push_back(&s);
    h.point_object.insert(h.point_object.end(), s.points.size(), uint32_t(o));
  }
  return h;
}

}  // namespace

// The eye-space clustering sizes its arrays by the shadow layer's K; the table's range must fit.
static_assert(kMaxClusters == texel::kMaxK, "core/settings.h and shadow/texel_math.h agree on K");

void validate_render_settings(const RenderSettings& rs) { validate_render_ranges(rs, "render: "); }

RenderOutput render(const Scene& scene, const RenderSettings& rs, const Settings& settings, Backend& backend,
                    const std::atomic<bool>* cancel) {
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
    HairScene hair = prepare_hair(scene);
    const std::vector<const Strands*>& casters = hair.casters;
    const size_t hair_segments = drawable_segments(casters);
    const size_t camera_segments = drawable_segments(hair.camera);

    // ---- one visibility map per light -----------------------------------------------------------
    std::vector<VisibilityMap> maps;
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
        continue;
      }
      maps.push_back(backend.build_visibility(req));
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
    check_cancel();
    if (camera_segments > 0) {
      f.hair = hair.camera;
      f.point_object = std::move(hair.point_object);
      f.hair_shading = std::move(hair.shading);
    }
    backend.camera_view(f, cancel, out);
    out.camera_ms = ms_since(t_camera);
  });
  return out;
}

}  // namespace hs::render
