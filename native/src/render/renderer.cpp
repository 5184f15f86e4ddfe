#include "render/renderer.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/error.h"
#include "cpu/cpu_backend.h"
#include "cpu/pass_runner.h"
#include "cpu/segment_raster.h"
#include "cpu/triangle_raster.h"
#include "render/camera.h"
#include "render/hair_color.h"
#include "shadow/texel_math.h"

namespace hs::render {
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kMaxShadedOpticalDepth = 14.0f;  // exp(-14) = 8e-7

// Irradiance (W/m^2, Blender's units) a light delivers at p, and the direction towards it.
float light_irradiance(const SceneLight& l, const glm::vec3& p, glm::vec3& to_light) {
  const LightShading& s = l.shading;
  if (l.view.type == LightType::Sun) {
    to_light = -glm::normalize(l.view.direction);
    return s.power;  // a sun's strength is irradiance
  }
  const glm::vec3 d = l.view.position - p;
  const float r2 = std::max(glm::dot(d, d), 1e-8f);
  to_light = d / std::sqrt(r2);
  switch (l.view.type) {
    case LightType::Point: return s.power / (4.0f * kPi * r2);
    case LightType::Spot: {
      // Cycles' spot attenuation: the cosine to the axis, cut at the cone, smoothstepped by blend.
      const float cos_axis = glm::dot(-to_light, glm::normalize(l.view.direction));
      const float cos_half = std::cos(0.5f * s.spot_size);
      if (cos_axis <= cos_half) return 0.0f;
      float att = cos_axis;
      const float smooth = (1.0f - cos_half) * s.spot_blend;
      const float t = cos_axis - cos_half;
      if (smooth > 0.0f && t < smooth) {
        const float x = t / smooth;
        att *= x * x * (3.0f - 2.0f * x);
      }
      return s.power / (4.0f * kPi * r2) * att;
    }
    case LightType::Area: {
      // Approximated as a point source with a Lambertian (cosine) lobe about its direction.
      const float cos_emit = std::max(0.0f, glm::dot(-to_light, glm::normalize(l.view.direction)));
      return s.power / (kPi * r2) * cos_emit;
    }
    case LightType::Sun: break;
  }
  return 0.0f;
}

struct HairShading {
  glm::vec3 color;
  float exponent1, exponent2;  // primary and secondary lobe exponents from the roughness
};

// Kajiya-Kay with two shifted lobes (Scheuermann's form), per unit irradiance, divided by pi like a
// diffuse BRDF so a white hair facing the light reads as a white diffuse surface would.
glm::vec3 kajiya_kay(const glm::vec3& T, const glm::vec3& L, const glm::vec3& E, const HairShading& h) {
  const float tl = glm::dot(T, L);
  const float sin_tl = std::sqrt(std::max(0.0f, 1.0f - tl * tl));
  const glm::vec3 H = glm::normalize(L + E);
  const float th = glm::dot(T, H);
  const auto lobe = [&](float shift, float exponent) {
    const float x = std::min(1.0f, std::max(-1.0f, th + shift));
    return std::pow(std::sqrt(std::max(0.0f, 1.0f - x * x)), exponent);
  };
  const float spec1 = 0.12f * lobe(-0.08f, h.exponent1);
  const float spec2 = 0.35f * lobe(0.12f, h.exponent2);
  return (h.color * sin_tl + glm::vec3(spec1) + h.color * spec2) * (1.0f / kPi);
}

struct HairScene {
  std::vector<Strands> effective;       // per object: radius and opacity with the material applied
  std::vector<HairShading> shading;     // per object
  std::vector<const Strands*> casters;  // objects that cast shadows
  std::vector<const Strands*> camera;   // objects the camera sees
  std::vector<glm::vec3> world;         // the camera objects' points, concatenated
  std::vector<uint32_t> point_object;   // object of each of those points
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
    const float r = std::max(0.02f, obj.material.roughness);
    h.shading.push_back({hair_color(obj.material), 2.0f / (r * r), 1.0f / (r * r)});
    h.effective.push_back(std::move(s));
  }
  for (size_t o = 0; o < scene.hair.size(); ++o) {  // pointers once `effective` no longer moves
    const Strands& s = h.effective[o];
    if (scene.hair[o].casts_shadow) h.casters.push_back(&s);
    if (!scene.hair[o].visible_camera) continue;
    h.camera.push_back(&s);
    h.world.insert(h.world.end(), s.points.begin(), s.points.end());
    h.point_object.insert(h.point_object.end(), s.points.size(), uint32_t(o));
  }
  return h;
}

struct Lit {
  glm::vec3 radiance{0.0f};
  float visibility = 1.0f;  // irradiance-weighted V over the lights; 1 without lights
};

}  // namespace

RenderOutput render(const Scene& scene, const RenderSettings& rs, const Settings& settings,
                    const std::atomic<bool>* cancel, const ShadowBuilder& build_shadow) {
  cpu::validate_settings(settings);
  if (scene.hair.empty() && scene.meshes.empty())
    fail(Status::InvalidArgument, "render: the scene is empty (no hair and no meshes)");
  if (!scene.has_camera) fail(Status::InvalidArgument, "render: the scene has no camera");
  if (rs.width < 1 || rs.height < 1 || rs.width > 16384 || rs.height > 16384)
    fail(Status::InvalidArgument, "render: image size must be in [1, 16384]");
  if (!(rs.camera_filter > 0.0f && rs.camera_filter <= 8.0f))
    fail(Status::InvalidArgument, "render: camera_filter must be in (0, 8] pixels");
  if (rs.oit_clusters < 1 || rs.oit_clusters > texel::kMaxK)
    fail(Status::InvalidArgument, "render: oit_clusters must be in [1, 8]");
  if (!(rs.ambient >= 0.0f && rs.ambient <= 10.0f)) fail(Status::InvalidArgument, "render: ambient must be in [0, 10]");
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
    const HairScene hair = prepare_hair(scene);
    const std::vector<const Strands*>& casters = hair.casters;
    const size_t hair_segments = drawable_segments(casters);
    const size_t camera_segments = drawable_segments(hair.camera);

    // ---- one visibility map per light -----------------------------------------------------------
    std::vector<VisibilityMap> maps;
    for (size_t l = 0; l < scene.lights.size(); ++l) {
      check_cancel();
      if (hair_segments == 0 && scene.meshes.empty()) break;
      cpu::BuildRequest req;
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
      maps.push_back(build_shadow ? build_shadow(req) : cpu::build_visibility(req));
      out.shadow_stats.push_back(maps.back().stats);
      out.timings.push_back({"shadow " + std::to_string(l) + " (" + std::string(method_name(shadow_method)) + ")",
                             maps.back().stats.build_ms});
      out.shadow_ms += maps.back().stats.build_ms;
    }
    const auto t_camera = cpu::Clock::now();
    const RasterProjection cam = camera_projection(scene.camera, rs.width, rs.height);
    const glm::vec3 eye_pos = camera_position(scene.camera);
    const glm::vec3 view_dir = -glm::normalize(glm::vec3(scene.camera.camera_to_world[2]));  // camera looks down -Z
    const auto to_eye = [&](const glm::vec3& p) {
      return cam.perspective ? glm::normalize(eye_pos - p) : -view_dir;
    };
    const auto shade = [&](const glm::vec3& p, bool hair_receiver, const auto& surface) {
      Lit lit;
      float e_sum = 0.0f, ev_sum = 0.0f;
      for (size_t l = 0; l < scene.lights.size(); ++l) {
        glm::vec3 L;
        const float e = light_irradiance(scene.lights[l], p, L);
        if (e <= 0.0f) continue;
        const float v = l < maps.size() && maps[l].resolution > 0 ? maps[l].transmittance(p, hair_receiver) : 1.0f;
        lit.radiance += scene.lights[l].shading.color * (e * v) * surface(L);
        e_sum += e;
        ev_sum += e * v;
      }
      lit.visibility = e_sum > 0.0f ? ev_sum / e_sum : 1.0f;
      return lit;
    };

    // ---- meshes: depth-tested opaque surfaces ---------------------------------------------------
    auto t0 = cpu::Clock::now();
    std::vector<glm::vec3> mesh_pos, mesh_nrm, mesh_col;
    std::vector<uint32_t> mesh_idx;
    for (const Mesh& m : scene.meshes) {
      if (!m.visible_camera) continue;
      const uint32_t base = uint32_t(mesh_pos.size());
      mesh_pos.insert(mesh_pos.end(), m.positions.begin(), m.positions.end());
      if (m.normals.size() == m.positions.size()) mesh_nrm.insert(mesh_nrm.end(), m.normals.begin(), m.normals.end());
      else mesh_nrm.insert(mesh_nrm.end(), m.positions.size(), glm::vec3(0.0f));  // flat
      mesh_col.insert(mesh_col.end(), m.positions.size(), m.color);
      for (uint32_t i : m.indices) mesh_idx.push_back(base + i);
    }
    const std::vector<cpu::SurfaceSample> surf =
        cpu::rasterize_triangles(mesh_pos, mesh_idx, cam, scene.camera.clip_start, true);
    std::vector<float> mesh_depth(n_pixels);
    std::vector<glm::vec3> mesh_rgb(n_pixels, glm::vec3(0.0f));
    std::vector<float> mesh_vis(n_pixels, 1.0f);
    tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
      const cpu::SurfaceSample& s = surf[i];
      if (s.triangle == ~0u || s.depth > 1.0f) {
        mesh_depth[i] = 3.0e38f;
        return;
      }
      mesh_depth[i] = s.depth;
      const uint32_t* tri = &mesh_idx[size_t(s.triangle) * 3];
      const float b0 = 1.0f - s.b1 - s.b2;
      const glm::vec3 p = b0 * mesh_pos[tri[0]] + s.b1 * mesh_pos[tri[1]] + s.b2 * mesh_pos[tri[2]];
      glm::vec3 n = b0 * mesh_nrm[tri[0]] + s.b1 * mesh_nrm[tri[1]] + s.b2 * mesh_nrm[tri[2]];
      if (glm::dot(n, n) < 1e-12f) n = glm::cross(mesh_pos[tri[1]] - mesh_pos[tri[0]], mesh_pos[tri[2]] - mesh_pos[tri[0]]);
      n = glm::normalize(n);
      const glm::vec3 e = to_eye(p);
      if (glm::dot(n, e) < 0.0f) n = -n;  // shade the side the camera sees
      const glm::vec3 albedo = mesh_col[tri[0]];
      const Lit lit = shade(p, false, [&](const glm::vec3& L) { return albedo * (std::max(0.0f, glm::dot(n, L)) / kPi); });
      mesh_rgb[i] = lit.radiance + rs.ambient * albedo;
      mesh_vis[i] = lit.visibility;
    });
    out.timings.push_back({"meshes", cpu::ms_since(t0)});
    check_cancel();

    // ---- hair in the camera raster ----------------------------------------------------------------
    std::vector<glm::vec3> hair_rgb(n_pixels, glm::vec3(0.0f));
    std::vector<float> hair_alpha(n_pixels, 0.0f), hair_vis(n_pixels, 1.0f), hair_depth(n_pixels, 3.0e38f);
    if (camera_segments > 0) {
      t0 = cpu::Clock::now();
      std::vector<cpu::ProjectedPoint> pts(hair.world.size());
      {
        size_t base = 0;
        for (const Strands* sp : hair.camera) {
          const Strands& s = *sp;
          tbb::parallel_for(size_t(0), s.point_count(), [&](size_t i) {
            const glm::vec4 v = cam.world_to_view * glm::vec4(s.points[i], 1.0f);
            const glm::vec3 vv(v.x, v.y, -v.z);
            cpu::ProjectedPoint& p = pts[base + i];
            if (vv.z < scene.camera.clip_start || vv.z > scene.camera.clip_end) {
              // Outside the clip range: off-raster, so its segments are not drawn (not clipped).
              p = {-1e30f, -1e30f, 0.0f, 1.0f, 0.0f, 0.0f};
              return;
            }
            cam.to_pixel(vv, vv.z, p.x, p.y);
            p.depth = cam.depth(vv.z);
            p.inv_z = cam.perspective ? 1.0f / vv.z : 1.0f;
            p.width = 2.0f * s.radius[i] * cam.scale_x * p.inv_z;
            p.opacity = std::min(1.0f, s.opacity[i] * settings.opacity_scale);
          });
          base += s.point_count();
        }
      }
      cpu::SegmentRaster raster(std::move(pts), cpu::segment_first_points(hair.camera), rs.width, rs.height,
                                rs.camera_filter, limit);
      raster.set_opaque_depth(&mesh_depth);
      out.timings.push_back({"hair setup", cpu::ms_since(t0)});

      // Eye-space visibility function per pixel, from the same passes as a light view.
      VisibilityMap eye;
      eye.method = oit;
      eye.resolution = rs.width;
      cpu::PassRunner run(raster, cancel, eye.stats);
      Settings eye_settings = settings;
      eye_settings.clusters = rs.oit_clusters;
      cpu::run_method_passes(run, oit, eye_settings, limit, eye);

      // Resolve: shade each fragment once and weight it by its transmittance from the camera,
      // w = a exp(-T(d)). Sums per pixel: colour, weight, visibility, and the 50%-opacity depth.
      std::vector<float> acc(n_pixels * 6, 0.0f);
      run.geometry("resolve", [&](const cpu::Fragment& f) {
        float T_front;
        if (oit == Method::Exact) {
          // Strictly in front: the sorted reference composites over the fragments before this one.
          const uint32_t begin = eye.exact_offsets[f.texel], end = eye.exact_offsets[f.texel + 1];
          const auto it = std::lower_bound(eye.exact_depth.begin() + begin, eye.exact_depth.begin() + end, f.depth);
          const size_t n = size_t(it - (eye.exact_depth.begin() + begin));
          T_front = n ? eye.exact_optical_depth[begin + n - 1] : 0.0f;
        } else {
          T_front = eye.texel_optical_depth(int(f.texel % uint32_t(rs.width)), int(f.texel / uint32_t(rs.width)), f.depth);
        }
        float* a = &acc[size_t(f.texel) * 6];
        if (T_front + f.b >= 0.69314718f) a[5] = a[5] == 0.0f ? f.depth + 1.0f : std::min(a[5], f.depth + 1.0f);
        // Fragments behind an optical depth of 14 from the camera carry weight below 1e-6 each:
        // they are not shaded (in dense hair that is most of them) and left out of the weights.
        if (T_front > kMaxShadedOpticalDepth) return;
        const float w = f.a * std::exp(-T_front);
        const uint32_t p0 = raster.segment_first_point(f.segment);
        const glm::vec3& A = hair.world[p0];
        const glm::vec3& B = hair.world[p0 + 1];
        const glm::vec3 P = A + f.t * (B - A);
        const glm::vec3 T = glm::normalize(B - A);
        const HairShading& hs = hair.shading[hair.point_object[p0]];
        const glm::vec3 E = to_eye(P);
        const Lit lit = shade(P, true, [&](const glm::vec3& L) { return kajiya_kay(T, L, E, hs); });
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
        if (oit == Method::Exact) {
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
    t0 = cpu::Clock::now();
    out.rgba.assign(n_pixels * 4, 0.0f);
    out.depth.assign(n_pixels, kNoDepth);
    out.hair_alpha = hair_alpha;
    out.visibility.assign(n_pixels, 1.0f);
    const float range = scene.camera.clip_end - scene.camera.clip_start;
    tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
      const bool mesh = mesh_depth[i] <= 1.0f;
      const float ha = hair_alpha[i];
      const glm::vec3 c = hair_rgb[i] + (mesh ? (1.0f - ha) * mesh_rgb[i] : glm::vec3(0.0f));
      out.rgba[4 * i + 0] = c.x;
      out.rgba[4 * i + 1] = c.y;
      out.rgba[4 * i + 2] = c.z;
      out.rgba[4 * i + 3] = mesh ? 1.0f : ha;
      const float d = hair_depth[i] <= 1.0f ? hair_depth[i] : (mesh ? mesh_depth[i] : -1.0f);
      if (d >= 0.0f) out.depth[i] = scene.camera.clip_start + d * range;
      out.visibility[i] = ha * hair_vis[i] + (1.0f - ha) * (mesh ? mesh_vis[i] : 1.0f);
    });
    out.timings.push_back({"composite", cpu::ms_since(t0)});
    out.camera_ms = cpu::ms_since(t_camera);
  });
  return out;
}

}  // namespace hs::render
