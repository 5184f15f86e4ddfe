// The CPU's camera view: the meshes rasterized and shaded, the hair as filtered lines in the camera
// raster blended order-independently by running a shadow method's passes in eye space (the
// paper's own suggestion), then one resolve over the same fragments and the composite.
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include "backend/camera_frame.h"
#include "backend/shading.h"
#include "camera_resolve_shared.h"
#include "core/error.h"
#include "core/timing.h"
#include "cpu/cpu_backend.h"
#include "cpu/segment_raster.h"
#include "cpu/tile_program.h"
#include "cpu/triangle_raster.h"
#include "projection_shared.h"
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
      pts[base + i] = raster::camera_point(cam.world_to_view, cam.perspective, cam.scale_x, cam.scale_y, cam.offset_x,
                                           cam.offset_y, cam.height, cam.flip_y, cam.near_z, cam.far_z,
                                           camera.clip_start, camera.clip_end, opacity_scale, s.points[i],
                                           s.radius[i], s.opacity[i]);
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

// Sums each light's irradiance x V x BRDF at p (hair receivers see meshes' shadows too). The
// reference: each light through SceneLight and VisibilityMap as they stand, per receiver.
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

// The same sums with each light's constants and its map's lookup resolved once per frame
// (LightTerms, MapLookup): bit for bit the reference's (Render.FastResolveMatchesTheReference).
struct FrameLight {
  LightTerms terms;
  glm::vec3 color;
  std::optional<MapLookup> map;  // none: V = 1
};

std::vector<FrameLight> frame_lights(const CameraFrame& f) {
  std::vector<FrameLight> out;
  const std::vector<VisibilityMap>& maps = *f.maps;
  for (size_t l = 0; l < f.scene->lights.size(); ++l) {
    const SceneLight& light = f.scene->lights[l];
    FrameLight fl{LightTerms(light), light.shading.color, std::nullopt};
    if (l < maps.size() && maps[l].resolution > 0) fl.map.emplace(maps[l]);
    out.push_back(std::move(fl));
  }
  return out;
}

// `sample(l)`: p projected into light l's map (asked only where the light has one).
template <class Surface, class Sample>
Lit shade(const std::vector<FrameLight>& lights, const glm::vec3& p, bool hair_receiver, const Surface& surface,
          const Sample& sample) {
  Lit lit;
  float e_sum = 0.0f, ev_sum = 0.0f;
  for (size_t l = 0; l < lights.size(); ++l) {
    const FrameLight& light = lights[l];
    glm::vec3 L;
    const float e = light.terms.irradiance(p, L);
    if (e <= 0.0f) continue;
    const float v = light.map ? light.map->transmittance(sample(l), hair_receiver) : 1.0f;
    lit.radiance += light.color * (e * v) * surface(L);
    e_sum += e;
    ev_sum += e * v;
  }
  lit.visibility = e_sum > 0.0f ? ev_sum / e_sum : 1.0f;
  return lit;
}

// A TileWork that runs a lambda (no std::function call per tile).
template <class F>
struct LambdaWork final : TileWork {
  explicit LambdaWork(F f) : body(std::move(f)) {}
  F body;
  void run(TileContext& t) override { body(t); }
};

glm::vec3 to_eye(const CameraFrame& f, const glm::vec3& p) {
  return shading::to_eye(f.camera.perspective, f.eye_position, f.view_direction, p);
}

// The meshes the camera sees: per pixel the nearest surface ("meshes"), its normalised depth
// (kNoOccluderDepth where none: hair is kept there), then its shading ("mesh shading").
struct MeshPixels {
  std::vector<float> depth;
  std::vector<glm::vec3> rgb;
  std::vector<float> visibility;
  bool at(size_t i) const { return depth[i] <= 1.0f; }
};

// A newer viewport request cancels the frame in flight: the stages before the eye-space tiles (which
// poll per tile) check too, so that a cancel returns within a stage, not after all of them.
bool cancel_requested(const std::atomic<bool>* cancel) { return cancel && cancel->load(std::memory_order_relaxed); }

void check_cancel(const std::atomic<bool>* cancel) {
  if (cancel_requested(cancel)) fail(Status::Cancelled, "render cancelled");
}

MeshPixels mesh_pixels(const CameraFrame& f, const std::vector<FrameLight>& lights, bool reference,
                       const std::atomic<bool>* cancel, CameraImages& out) {
  const size_t n_pixels = f.pixel_count();
  auto t0 = Clock::now();
  const std::vector<SurfaceSample> surface =
      rasterize_triangles(f.mesh_positions, f.mesh_indices, f.camera, f.scene->camera.clip_start, true);
  MeshPixels m;
  m.depth.resize(n_pixels);
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
    const SurfaceSample& s = surface[i];
    m.depth[i] = s.triangle == ~0u || s.depth > 1.0f ? kNoOccluderDepth : s.depth;
  });
  out.timings.push_back({"meshes", ms_since(t0)});
  check_cancel(cancel);
  t0 = Clock::now();
  m.rgb.assign(n_pixels, glm::vec3(0.0f));
  m.visibility.assign(n_pixels, 1.0f);
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
    if (!m.at(i) || cancel_requested(cancel)) return;
    const SurfaceSample& s = surface[i];
    const uint32_t* tri = &f.mesh_indices[size_t(s.triangle) * 3];
    const std::vector<glm::vec3>& P = f.mesh_positions;
    const std::vector<glm::vec3>& N = f.mesh_normals;
    const glm::vec3 p = shading::surface_point(P[tri[0]], P[tri[1]], P[tri[2]], s.b1, s.b2);
    const glm::vec3 n = shading::surface_normal(P[tri[0]], P[tri[1]], P[tri[2]], N[tri[0]], N[tri[1]], N[tri[2]],
                                                s.b1, s.b2, to_eye(f, p));
    const glm::vec3 albedo = f.mesh_colors[tri[0]];
    const auto brdf = [&](const glm::vec3& L) { return lambert(albedo, n, L); };
    const Lit lit = reference ? shade(f, p, false, brdf)
                              : shade(lights, p, false, brdf, [&](size_t l) { return lights[l].map->project(p); });
    m.rgb[i] = lit.radiance + f.render->ambient * albedo;
    m.visibility[i] = lit.visibility;
  });
  out.timings.push_back({"mesh shading", ms_since(t0)});
  check_cancel(cancel);
  return m;
}

// The hair: the eye-space passes of the blending method over the camera raster (the same passes
// as a light view), then "resolve", one more geometry pass that shades each fragment once and
// weighs it by its transmittance from the camera.
std::vector<shading::ResolvedHair> hair_pixels(const CameraFrame& f, const MeshPixels& mesh,
                                               const std::vector<FrameLight>& lights, bool reference,
                                               const std::atomic<bool>* cancel, TileScratch* scratch,
                                               CameraImages& out) {
  const size_t n_pixels = f.pixel_count();
  const int width = f.camera.width;
  std::vector<shading::ResolvedHair> hair(n_pixels, shading::resolve_hair(shading::resolve_sums(), 0.0f));
  if (f.hair.empty()) return hair;
  auto t0 = Clock::now();
  // The raster's points in world space, in its order: the one object's own array (the usual
  // case; no copy per frame), else the objects' concatenation.
  std::vector<glm::vec3> joined;
  if (f.hair.size() > 1)
    for (const Strands* s : f.hair) joined.insert(joined.end(), s->points.begin(), s->points.end());
  const glm::vec3* world = f.hair.size() > 1 ? joined.data() : f.hair[0]->points.data();
  const size_t n_points = f.hair.size() > 1 ? joined.size() : f.hair[0]->points.size();
  const std::unique_ptr<SegmentRaster> hair_raster = camera_hair_raster(f, n_points, mesh.depth);
  const SegmentRaster& raster = *hair_raster;
  out.timings.push_back({"hair setup", ms_since(t0)});
  check_cancel(cancel);
  VisibilityMap eye;  // the eye-space visibility function per pixel
  eye.method = f.oit;
  eye.resolution = width;
  Settings eye_settings = *f.settings;
  eye_settings.clusters = f.render->oit_clusters;

  // T in front of `depth` at pixel i; for exact strictly in front, so the sorted reference
  // composites over the fragments before this one.
  const auto exact_front = [&](size_t i, float depth) {
    const uint32_t begin = eye.exact_offsets[i], end = eye.exact_offsets[i + 1];
    const auto it = std::lower_bound(eye.exact_depth.begin() + begin, eye.exact_depth.begin() + end, depth);
    const size_t n = size_t(it - (eye.exact_depth.begin() + begin));
    return n ? eye.exact_optical_depth[begin + n - 1] : 0.0f;
  };
  // "resolve": in each tile, once the eye-space passes have finished its pixels, a sweep over the
  // same fragments that shades each once (every light in one go) and weighs it by its
  // transmittance from the camera. `reference` evaluates every fragment through the maps' own
  // lookups; the fast path resolves the eye map's and the lights' constants once per tile and
  // frame, with the same arithmetic (bit for bit, tested).
  std::vector<shading::ResolveSums> sums(n_pixels, shading::resolve_sums());
  const auto resolve_fragments = [&](TileContext& t, const auto& front_optical_depth, const auto& shade_at) {
    t.by_texel([&](uint32_t, size_t i, const TexelFragments& frag) {
      shading::ResolveSums& s = sums[i];
      const int x = int(i % size_t(width)), y = int(i / size_t(width));
      for (uint32_t j = 0; j < frag.n; ++j) {
        const float depth = frag.depth[j], b = frag.b[j];
        const float T_front = front_optical_depth(i, x, y, depth);
        if (!shading::resolve_reaches(s, T_front, b, depth)) continue;
        const float w = shading::resolve_weight(frag.a[j], T_front);
        const uint32_t p0 = raster.segment_first_point(frag.segment[j]);
        const glm::vec3& A = world[p0];
        const glm::vec3& B = world[p0 + 1];
        const glm::vec3 P = A + frag.t[j] * (B - A);
        const glm::vec3 T = glm::normalize(B - A);
        const HairShading& hs = f.hair_shading[f.point_object[p0]];
        const glm::vec3 E = to_eye(f, P);
        const Lit lit = shade_at(P, [&](const glm::vec3& L) { return kajiya_kay(T, L, E, hs); });
        shading::resolve_add(s, w, lit.radiance, f.render->ambient, hs.color, lit.visibility);
      }
    });
  };
  auto resolve_body = [&](TileContext& t) {
    if (reference) {
      resolve_fragments(
          t,
          [&](size_t i, int x, int y, float depth) {
            return f.oit == Method::Exact ? exact_front(i, depth) : eye.texel_optical_depth(x, y, depth);
          },
          [&](const glm::vec3& P, const auto& surface) { return shade(f, P, true, surface); });
      return;
    }
    const auto shade_fast = [&](const glm::vec3& P, const auto& surface) {
      return shade(lights, P, true, surface, [&](size_t l) { return lights[l].map->project(P); });
    };
    if (f.oit == Method::Exact) {
      resolve_fragments(t, [&](size_t i, int, int, float depth) { return exact_front(i, depth); }, shade_fast);
      return;
    }
    const MapLookup eye_lookup(eye);  // per tile: the eye map's storage is in place once its passes run
    resolve_fragments(
        t, [&](size_t, int x, int y, float depth) { return eye_lookup.optical_depth(x, y, depth); }, shade_fast);
  };
  LambdaWork<decltype(resolve_body)> resolve(resolve_body);
  TileScratch own_scratch;
  run_method_tiles(raster, f.oit, eye_settings, f.memory_limit, cancel, scratch ? *scratch : own_scratch, eye,
                   TileAfter{&resolve, "resolve", true});
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
    if (!(sums[i].w > 0.0f)) return;
    float T_total;
    if (f.oit == Method::Exact) {
      const uint32_t end = eye.exact_offsets[i + 1];
      T_total = end > eye.exact_offsets[i] ? eye.exact_optical_depth[end - 1] : 0.0f;
    } else {
      T_total = eye.texel_optical_depth(int(i % size_t(width)), int(i / size_t(width)), 2.0f);
    }
    hair[i] = shading::resolve_hair(sums[i], T_total);
  });
  out.camera_stats = eye.stats;
  for (const PassTiming& p : eye.stats.passes) out.timings.push_back({"eye " + p.name, p.ms});
  return hair;
}

}  // namespace

void camera_view(const CameraFrame& f, const std::atomic<bool>* cancel, CameraImages& out, TileScratch* scratch,
                 CameraResolve resolve) {
  const size_t n_pixels = f.pixel_count();
  const bool reference = resolve == CameraResolve::Reference;
  const std::vector<FrameLight> lights = frame_lights(f);
  check_cancel(cancel);
  const MeshPixels mesh = mesh_pixels(f, lights, reference, cancel, out);
  const std::vector<shading::ResolvedHair> hair = hair_pixels(f, mesh, lights, reference, cancel, scratch, out);

  // ---- composite: hair over the meshes over a transparent background --------------------------
  const auto t0 = Clock::now();
  out.rgba.assign(n_pixels * 4, 0.0f);
  out.depth.assign(n_pixels, kEmptyZ);
  out.hair_alpha.assign(n_pixels, 0.0f);
  out.visibility.assign(n_pixels, 1.0f);
  const Camera& camera = f.scene->camera;
  const float range = camera.clip_end - camera.clip_start;
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
    const shading::CompositedPixel c = shading::composite(hair[i], mesh.at(i), mesh.rgb[i], mesh.visibility[i],
                                                          mesh.depth[i], camera.clip_start, range);
    out.rgba[4 * i + 0] = c.rgb.x;
    out.rgba[4 * i + 1] = c.rgb.y;
    out.rgba[4 * i + 2] = c.rgb.z;
    out.rgba[4 * i + 3] = c.a;
    out.depth[i] = c.z;
    out.hair_alpha[i] = hair[i].alpha;
    out.visibility[i] = c.visibility;
  });
  out.timings.push_back({"composite", ms_since(t0)});
}

}  // namespace hs::cpu
