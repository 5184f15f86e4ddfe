// The CPU's camera view: the meshes rasterized and shaded, the hair as filtered lines in the camera
// raster blended order-independently by running a shadow method's passes in eye space (the
// paper's own suggestion), then one resolve over the same fragments and the composite.
#include <algorithm>
#include <cmath>
#include <memory>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include "backend/camera_frame.h"
#include "backend/shading.h"
#include "core/error.h"
#include "core/timing.h"
#include "cpu/cpu_backend.h"
#include "cpu/pass_runner.h"
#include "cpu/segment_raster.h"
#include "cpu/triangle_raster.h"
#include "shadow/method_plan.h"

namespace hs::cpu {
namespace {

// The camera-visible hair in the camera raster, with mesh_depth as its opaque depth.
std::unique_ptr<SegmentRaster> camera_hair_raster(const CameraFrame& f, size_t points,
                                                       const std::vector<float>& mesh_depth) {
  const Camera& camera = f.scene->camera;
  const RasterProjection& cam = f.camera;
  const float opacity_scale = f.settings->opacity_scale;
  std::vector<ProjectedPoint> pts(points);
  size_t base = 0;
  for (const Strands* sp : f.hair) {
    const Strands& s = *sp;
    tbb::parallel_for(size_t(0), s.point_count(), [&](size_t i) {
      const glm::vec4 v = cam.world_to_view * glm::vec4(s.points[i], 1.0f);
      const glm::vec3 vv(v.x, v.y, -v.z);
      ProjectedPoint& p = pts[base + i];
      if (vv.z < camera.clip_start || vv.z > camera.clip_end) {
        // Outside the clip range: off-raster, so its segments are not drawn (not clipped).
        p = {-1e30f, -1e30f, 0.0f, 1.0f, 0.0f, 0.0f};
        return;
      }
      cam.to_pixel(vv, vv.z, p.x, p.y);
      p.depth = cam.depth(vv.z);
      p.inv_z = cam.perspective ? 1.0f / vv.z : 1.0f;
      p.width = 2.0f * s.radius[i] * cam.scale_x * p.inv_z;
      p.opacity = std::min(1.0f, s.opacity[i] * opacity_scale);
    });
    base += s.point_count();
  }
  auto raster = std::make_unique<SegmentRaster>(std::move(pts), segment_first_points(f.hair), cam.width,
                                                     cam.height, f.render->camera_filter, f.memory_limit);
  raster->set_opaque_depth(&mesh_depth);
  return raster;
}

struct Lit {
  glm::vec3 radiance{0.0f};
  float visibility = 1.0f;  // irradiance-weighted V over the lights; 1 without lights
};

// Sums each light's irradiance x V x BRDF at p (hair receivers see meshes' shadows too).
template <class Surface>
Lit shade(const CameraFrame& f, const glm::vec3& p, bool hair_receiver, const Surface& surface) {
  Lit lit;
  float e_sum = 0.0f, ev_sum = 0.0f;
  const std::vector<SceneLight>& lights = f.scene->lights;
  const std::vector<VisibilityMap>& maps = *f.maps;
  for (size_t l = 0; l < lights.size(); ++l) {
    glm::vec3 L;
    const float e = light_irradiance(lights[l], p, L);
    if (e <= 0.0f) continue;
    const float v = l < maps.size() && maps[l].resolution > 0 ? maps[l].transmittance(p, hair_receiver) : 1.0f;
    lit.radiance += lights[l].shading.color * (e * v) * surface(L);
    e_sum += e;
    ev_sum += e * v;
  }
  lit.visibility = e_sum > 0.0f ? ev_sum / e_sum : 1.0f;
  return lit;
}

glm::vec3 to_eye(const CameraFrame& f, const glm::vec3& p) {
  return f.camera.perspective ? glm::normalize(f.eye_position - p) : -f.view_direction;
}

}  // namespace

void camera_view(const CameraFrame& f, const std::atomic<bool>* cancel, CameraImages& out) {
  const RenderSettings& rs = *f.render;
  const size_t n_pixels = f.pixel_count();
  const auto check_cancel = [&] {
    if (cancel && cancel->load()) fail(Status::Cancelled, "render cancelled");
  };

  // ---- meshes: the nearest surface per pixel, shaded ---------------------------------------------
  auto t0 = Clock::now();
  const std::vector<SurfaceSample> surface = rasterize_triangles(
      f.mesh_positions, f.mesh_indices, f.camera, f.scene->camera.clip_start, true);
  std::vector<float> mesh_depth(n_pixels);  // 3e38 where no mesh: hair is kept there
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
    const SurfaceSample& s = surface[i];
    mesh_depth[i] = s.triangle == ~0u || s.depth > 1.0f ? kNoOccluderDepth : s.depth;
  });
  out.timings.push_back({"meshes", ms_since(t0)});
  t0 = Clock::now();
  std::vector<glm::vec3> mesh_rgb(n_pixels, glm::vec3(0.0f));
  std::vector<float> mesh_vis(n_pixels, 1.0f);
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
    const SurfaceSample& s = surface[i];
    if (!(mesh_depth[i] <= 1.0f)) return;
    const uint32_t* tri = &f.mesh_indices[size_t(s.triangle) * 3];
    const std::vector<glm::vec3>& P = f.mesh_positions;
    const std::vector<glm::vec3>& N = f.mesh_normals;
    const float b0 = 1.0f - s.b1 - s.b2;
    const glm::vec3 p = b0 * P[tri[0]] + s.b1 * P[tri[1]] + s.b2 * P[tri[2]];
    glm::vec3 n = b0 * N[tri[0]] + s.b1 * N[tri[1]] + s.b2 * N[tri[2]];
    if (glm::dot(n, n) < 1e-12f) n = glm::cross(P[tri[1]] - P[tri[0]], P[tri[2]] - P[tri[0]]);
    n = glm::normalize(n);
    if (glm::dot(n, to_eye(f, p)) < 0.0f) n = -n;  // shade the side the camera sees
    const glm::vec3 albedo = f.mesh_colors[tri[0]];
    const Lit lit = shade(f, p, false, [&](const glm::vec3& L) { return lambert(albedo, n, L); });
    mesh_rgb[i] = lit.radiance + rs.ambient * albedo;
    mesh_vis[i] = lit.visibility;
  });
  out.timings.push_back({"mesh shading", ms_since(t0)});
  check_cancel();

  // ---- hair: eye-space passes, then resolve ---------------------------------------------------------
  std::vector<glm::vec3> hair_rgb(n_pixels, glm::vec3(0.0f));
  std::vector<float> hair_alpha(n_pixels, 0.0f), hair_vis(n_pixels, 1.0f), hair_depth(n_pixels, 3.0e38f);
  if (!f.hair.empty()) {
    t0 = Clock::now();
    std::vector<glm::vec3> world;  // the raster's points in world space, in its order
    for (const Strands* s : f.hair) world.insert(world.end(), s->points.begin(), s->points.end());
    const std::unique_ptr<SegmentRaster> hair_raster = camera_hair_raster(f, world.size(), mesh_depth);
    const SegmentRaster& raster = *hair_raster;
    out.timings.push_back({"hair setup", ms_since(t0)});
    // Eye-space visibility function per pixel, from the same passes as a light view.
    VisibilityMap eye;
    eye.method = f.oit;
    eye.resolution = rs.width;
    PassRunner run(raster, cancel, eye.stats);
    Settings eye_settings = *f.settings;
    eye_settings.clusters = rs.oit_clusters;
    run_method_passes(run, f.oit, eye_settings, f.memory_limit, eye);

    // Resolve: shade each fragment once and weight it by its transmittance from the camera,
    // w = a exp(-T(d)). Sums per pixel: colour, weight, visibility, and the 50%-opacity depth.
    std::vector<float> acc(n_pixels * 6, 0.0f);
    run.geometry("resolve", [&](const Fragment& frag) {
      float T_front;
      if (f.oit == Method::Exact) {
        // Strictly in front: the sorted reference composites over the fragments before this one.
        const uint32_t begin = eye.exact_offsets[frag.texel], end = eye.exact_offsets[frag.texel + 1];
        const auto it = std::lower_bound(eye.exact_depth.begin() + begin, eye.exact_depth.begin() + end, frag.depth);
        const size_t n = size_t(it - (eye.exact_depth.begin() + begin));
        T_front = n ? eye.exact_optical_depth[begin + n - 1] : 0.0f;
      } else {
        T_front = eye.texel_optical_depth(int(frag.texel % uint32_t(rs.width)), int(frag.texel / uint32_t(rs.width)),
                                          frag.depth);
      }
      float* a = &acc[size_t(frag.texel) * 6];
      if (T_front + frag.b >= 0.69314718f) a[5] = a[5] == 0.0f ? frag.depth + 1.0f : std::min(a[5], frag.depth + 1.0f);
      // In dense hair most fragments lie behind kMaxShadedOpticalDepth: not shaded, not weighed.
      if (T_front > kMaxShadedOpticalDepth) return;
      const float w = frag.a * std::exp(-T_front);
      const uint32_t p0 = raster.segment_first_point(frag.segment);
      const glm::vec3& A = world[p0];
      const glm::vec3& B = world[p0 + 1];
      const glm::vec3 P = A + frag.t * (B - A);
      const glm::vec3 T = glm::normalize(B - A);
      const HairShading& hs = f.hair_shading[f.point_object[p0]];
      const glm::vec3 E = to_eye(f, P);
      const Lit lit = shade(f, P, true, [&](const glm::vec3& L) { return kajiya_kay(T, L, E, hs); });
      a[0] += w * (lit.radiance.x + rs.ambient * hs.color.x);
      a[1] += w * (lit.radiance.y + rs.ambient * hs.color.y);
      a[2] += w * (lit.radiance.z + rs.ambient * hs.color.z);
      a[3] += w;
      a[4] += w * lit.visibility;
    });
    // Total hair opacity is exact in every mode (sum b is order-independent); the weights only
    // distribute it, so they are normalised to it.
    tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
      const float* a = &acc[i * 6];
      if (a[3] <= 0.0f) return;
      float T_total;
      const int x = int(i % size_t(rs.width)), y = int(i / size_t(rs.width));
      if (f.oit == Method::Exact) {
        const uint32_t end = eye.exact_offsets[i + 1];
        T_total = end > eye.exact_offsets[i] ? eye.exact_optical_depth[end - 1] : 0.0f;
      } else {
        T_total = eye.texel_optical_depth(x, y, 2.0f);
      }
      const float alpha = 1.0f - std::exp(-T_total);
      hair_alpha[i] = alpha;
      hair_rgb[i] = glm::vec3(a[0], a[1], a[2]) * (alpha / a[3]);
      hair_vis[i] = a[4] / a[3];
      if (a[5] > 0.0f) hair_depth[i] = a[5] - 1.0f;
    });
    out.camera_stats = eye.stats;
    for (const PassTiming& p : eye.stats.passes) out.timings.push_back({"eye " + p.name, p.ms});
  }

  // ---- composite: hair over the meshes over a transparent background --------------------------
  t0 = Clock::now();
  out.rgba.assign(n_pixels * 4, 0.0f);
  out.depth.assign(n_pixels, kEmptyZ);
  out.hair_alpha = hair_alpha;
  out.visibility.assign(n_pixels, 1.0f);
  const Camera& camera = f.scene->camera;
  const float range = camera.clip_end - camera.clip_start;
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
    const bool mesh = mesh_depth[i] <= 1.0f;
    const float ha = hair_alpha[i];
    const glm::vec3 c = hair_rgb[i] + (mesh ? (1.0f - ha) * mesh_rgb[i] : glm::vec3(0.0f));
    out.rgba[4 * i + 0] = c.x;
    out.rgba[4 * i + 1] = c.y;
    out.rgba[4 * i + 2] = c.z;
    out.rgba[4 * i + 3] = mesh ? 1.0f : ha;
    const float d = hair_depth[i] <= 1.0f ? hair_depth[i] : (mesh ? mesh_depth[i] : -1.0f);
    if (d >= 0.0f) out.depth[i] = camera.clip_start + d * range;
    out.visibility[i] = ha * hair_vis[i] + (1.0f - ha) * (mesh ? mesh_vis[i] : 1.0f);
  });
  out.timings.push_back({"composite", ms_since(t0)});
}

}  // namespace hs::cpu
