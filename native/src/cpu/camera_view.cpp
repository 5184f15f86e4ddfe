// The CPU's camera view: the meshes rasterized and shaded, the hair as filtered lines in the camera
// raster blended order-independently by running a shadow method's passes in eye space (the
// paper's own suggestion), then one resolve over the same fragments and the composite.
#include <algorithm>
#include <climits>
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
#include "cpu/camera_resolve_simd.h"
#include "cpu/cpu_backend.h"
#include "cpu/segment_raster.h"
#include "cpu/tile_program.h"
#include "cpu/triangle_raster.h"
#include "projection_shared.h"
#include "texel_layout_shared.h"
#include "shadow/method_plan.h"

namespace hs::cpu {
namespace {

// The camera-visible hair in the camera raster, with mesh_depth as its opaque depth.
std::unique_ptr<SegmentRaster> camera_hair_raster(const CameraFrame& f, size_t points,
                                                       const std::vector<float>& mesh_depth) {
  const Camera& camera = f.scene->camera;
  const RasterProjection& cam = f.camera;
  const float opacity_scale = f.settings->opacity_scale;
  LargeVector<ProjectedPoint> pts(points);  // reused storage, moved into the raster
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
// (LightTerms, MapLookup): bit for bit the reference's (Render.ScalarResolveMatchesTheReference).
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
  LargeVector<SurfaceSample> surface;
  std::vector<float> depth;  // the hair raster's opaque depth
  LargeVector<glm::vec3> rgb;
  LargeVector<float> visibility;
  bool at(size_t i) const { return depth[i] <= 1.0f; }
};

// A newer viewport request cancels the frame in flight: the stages before the eye-space tiles (which
// poll per tile) check too, so that a cancel returns within a stage, not after all of them.
bool cancel_requested(const std::atomic<bool>* cancel) { return cancel && cancel->load(std::memory_order_relaxed); }

void check_cancel(const std::atomic<bool>* cancel) {
  if (cancel_requested(cancel)) fail(Status::Cancelled, "render cancelled");
}

// `reuse`: m.surface and m.depth are this frame's already (the eye work is reused): only the shading runs.
// `simd`: the shading through shade_surfaces_simd with `math`, pixels batched in raster order.
void mesh_pixels(const CameraFrame& f, const std::vector<FrameLight>& lights, bool reference, bool simd,
                 ResolveMath math, bool reuse, const std::atomic<bool>* cancel, MeshPixels& m, CameraImages& out) {
  const size_t n_pixels = f.pixel_count();
  auto t0 = Clock::now();
  if (reuse) {
    out.timings.push_back({"meshes (reused)", 0.0});
  } else {
    LargeVector<SurfaceSample>().swap(m.surface);  // its block back first: the new raster reuses it
    m.surface = rasterize_triangles(f.mesh_positions, f.mesh_indices, f.camera, f.scene->camera.clip_start, true);
    m.depth.resize(n_pixels);
    tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
      const SurfaceSample& s = m.surface[i];
      m.depth[i] = s.triangle == ~0u || s.depth > 1.0f ? kNoOccluderDepth : s.depth;
    });
    out.timings.push_back({"meshes", ms_since(t0)});
  }
  check_cancel(cancel);
  t0 = Clock::now();
  // Every pixel written in the one parallel pass (no serial fill before it).
  m.rgb.resize(n_pixels);
  m.visibility.resize(n_pixels);
  const std::vector<glm::vec3>& P = f.mesh_positions;
  const std::vector<glm::vec3>& N = f.mesh_normals;
  // The pixel's surface point, shading normal and albedo.
  const auto surface_at = [&](size_t i) {
    const SurfaceSample& s = m.surface[i];
    const uint32_t* tri = &f.mesh_indices[size_t(s.triangle) * 3];
    const glm::vec3 p = shading::surface_point(P[tri[0]], P[tri[1]], P[tri[2]], s.b1, s.b2);
    const glm::vec3 n = shading::surface_normal(P[tri[0]], P[tri[1]], P[tri[2]], N[tri[0]], N[tri[1]], N[tri[2]],
                                                s.b1, s.b2, to_eye(f, p));
    return SurfacePoint{p, n, f.mesh_colors[tri[0]]};
  };
  const float ambient = f.render->ambient;
  if (simd) {
    std::vector<ResolveLight> simd_lights;
    for (const FrameLight& l : lights) simd_lights.push_back({l.terms, l.color, l.map ? &*l.map : nullptr});
    constexpr size_t kBatch = 256;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n_pixels, kBatch), [&](const tbb::blocked_range<size_t>& r) {
      if (cancel_requested(cancel)) return;
      SurfacePoint points[kBatch];
      uint32_t pixel[kBatch];
      glm::vec4 lit[kBatch];
      size_t n = 0;
      const auto flush = [&] {
        shade_surfaces_simd(simd_lights.data(), simd_lights.size(), points, n, lit, math);
        for (size_t j = 0; j < n; ++j) {
          m.rgb[pixel[j]] = glm::vec3(lit[j]) + ambient * points[j].albedo;
          m.visibility[pixel[j]] = lit[j].w;
        }
        n = 0;
      };
      for (size_t i = r.begin(); i != r.end(); ++i) {
        if (!m.at(i)) {
          m.rgb[i] = glm::vec3(0.0f);
          m.visibility[i] = 1.0f;
          continue;
        }
        points[n] = surface_at(i);
        pixel[n++] = uint32_t(i);
        if (n == kBatch) flush();
      }
      if (n) flush();
    });
  } else {
    tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
      if (!m.at(i)) {
        m.rgb[i] = glm::vec3(0.0f);
        m.visibility[i] = 1.0f;
        return;
      }
      if (cancel_requested(cancel)) return;
      const SurfacePoint sp = surface_at(i);
      const glm::vec3 p = sp.p, n = sp.n, albedo = sp.albedo;
      const auto brdf = [&](const glm::vec3& L) { return lambert(albedo, n, L); };
      const Lit lit = reference ? shade(f, p, false, brdf)
                                : shade(lights, p, false, brdf, [&](size_t l) { return lights[l].map->project(p); });
      m.rgb[i] = lit.radiance + ambient * albedo;
      m.visibility[i] = lit.visibility;
    });
  }
  out.timings.push_back({"mesh shading", ms_since(t0)});
  check_cancel(cancel);
}

// A pixel's records: the next `count` of its tile's.
struct PixelRun {
  uint32_t pixel, count;
};
// One camera tile's records, pixel by pixel in the tile's order, each pixel's in fragment order (the
// order of the sums, so that shading them again gives the same sums bit for bit).
struct TileRecords {
  std::vector<ShadeRecord> records;
  std::vector<PixelRun> runs;
  void clear() { records.clear(), runs.clear(); }
};

// One frame size's camera view kept from frame to frame: its full-size buffers (no fresh pages per
// frame) and the last eye-space work, which depends only on the camera, the camera-visible hair and
// meshes and the eye-space settings (CameraFrame::eye_key), not on the lights.
struct CameraSlot {
  uint64_t eye_key = 0;    // the frame the eye work below is of; 0: none complete
  bool reference = false;  // the resolve mode that weighed the records
  size_t pixels = 0;
  uint64_t last_used = 0;
  MeshPixels mesh;
  VisibilityMap eye;  // the eye-space map (its storage reused)
  LargeVector<shading::ResolveSums> sums;  // half_depth1 from the eye work; rgb, w, wv per resolve
  LargeVector<float> total_optical_depth;  // per pixel, T over all its hair
  LargeVector<shading::ResolvedHair> hair;
  std::vector<TileRecords> tiles;          // per camera tile
  BuildStats eye_stats;
};

}  // namespace

// Two slots: the viewport alternates a coarse and a full frame, and a light move reuses each's.
class CameraViewState {
 public:
  CameraSlot slots[2];
  uint64_t frame = 0;
  // The slot holding `key`'s eye work, else the least recently used one. Without a key (no reuse
  // possible: the CLI's frames) the last one, whose buffers are the warm ones.
  CameraSlot& pick(uint64_t key) {
    ++frame;
    CameraSlot* s = &slots[0];
    for (CameraSlot& c : slots) {
      if (key != 0 && c.eye_key == key) {
        s = &c;
        break;
      }
      if (key == 0 ? c.last_used > s->last_used : c.last_used < s->last_used) s = &c;
    }
    s->last_used = frame;
    return *s;
  }
};

void CameraViewStateDeleter::operator()(CameraViewState* s) const { delete s; }
CameraViewStatePtr make_camera_view_state() { return CameraViewStatePtr(new CameraViewState); }

uint64_t camera_view_state_bytes(const CameraViewState& state) {
  const auto held = [](const auto& v) { return uint64_t(v.capacity()) * sizeof(v[0]); };
  uint64_t n = 0;
  for (const CameraSlot& s : state.slots) {
    n += held(s.mesh.surface) + held(s.mesh.depth) + held(s.mesh.rgb) + held(s.mesh.visibility);
    n += held(s.eye.texels) + held(s.eye.exact_depth) + held(s.eye.exact_optical_depth) + held(s.eye.exact_offsets);
    n += held(s.sums) + held(s.total_optical_depth) + held(s.hair);
    for (const TileRecords& t : s.tiles) n += held(t.records) + held(t.runs);
  }
  return n;
}

namespace {

// The records' shading: each pixel's records in order, shaded (every light in one go) and added to
// its sums. The same for a frame that weighed them and one that reuses them.
template <class ShadeAt>
void shade_records(const CameraFrame& f, const glm::vec3* world, const TileRecords& rec, size_t first_run,
                   size_t first_record, const ShadeAt& shade_at, LargeVector<shading::ResolveSums>& sums) {
  size_t r = first_record;
  for (size_t k = first_run; k < rec.runs.size(); ++k) {
    shading::ResolveSums& s = sums[rec.runs[k].pixel];
    for (uint32_t j = 0; j < rec.runs[k].count; ++j, ++r) {
      const ShadeRecord& q = rec.records[r];
      const glm::vec3& A = world[q.p0];
      const glm::vec3& B = world[q.p0 + 1];
      const glm::vec3 P = A + q.t * (B - A);
      const glm::vec3 T = glm::normalize(B - A);
      const HairShading& hs = f.hair_shading[f.point_object[q.p0]];
      const glm::vec3 E = to_eye(f, P);
      const Lit lit = shade_at(P, [&](const glm::vec3& L) { return kajiya_kay(T, L, E, hs); });
      shading::resolve_add(s, q.w, lit.radiance, f.render->ambient, hs.color, lit.visibility);
    }
  }
}

// shade_records with the records shaded a vector at a time (cpu/camera_resolve_simd.h), then added
// to the sums in the same order.
void shade_records_vector(const CameraFrame& f, const ResolveShading& shading, const TileRecords& rec, size_t first_run,
                          size_t first_record, ResolveMath math, LargeVector<shading::ResolveSums>& sums) {
  constexpr size_t kBatch = 256;
  glm::vec4 lit[kBatch];
  const float ambient = f.render->ambient;
  const bool one_object = f.hair_shading.size() == 1;  // then no per-record lookup of its colour
  size_t k = first_run, in_run = 0;
  for (size_t r0 = first_record; r0 < rec.records.size(); r0 += kBatch) {
    const size_t n = std::min(kBatch, rec.records.size() - r0);
    shade_records_simd(shading, rec.records.data() + r0, n, lit, math);
    const ShadeRecord* q = rec.records.data() + r0;
    for (size_t j = 0; j < n;) {
      while (in_run == rec.runs[k].count) ++k, in_run = 0;
      // This pixel's records within the batch.
      const size_t m = std::min(n - j, size_t(rec.runs[k].count - in_run));
      // The sums in registers over the run (the same adds in the same order), stored once.
      shading::ResolveSums acc = sums[rec.runs[k].pixel];
      for (size_t e = j + m; j < e; ++j) {
        const glm::vec3& color = f.hair_shading[one_object ? 0 : f.point_object[q[j].p0]].color;
        shading::resolve_add(acc, q[j].w, glm::vec3(lit[j]), ambient, color, lit[j].w);
      }
      sums[rec.runs[k].pixel] = acc;
      in_run += m;
    }
  }
}

// The hair: the eye-space passes of the blending method over the camera raster (the same passes
// as a light view), then "resolve", one more geometry pass that weighs each fragment by its
// transmittance from the camera and shades it once. With `reuse`, the state holds this frame's
// eye work already (CameraFrame::eye_key): only the shading of its records runs.
void hair_pixels(const CameraFrame& f, const MeshPixels& mesh, const std::vector<FrameLight>& lights,
                 CameraResolve mode, bool reuse, const std::atomic<bool>* cancel, TileScratch* scratch, CameraSlot& st,
                 CameraImages& out) {
  const bool reference = mode == CameraResolve::Reference;
  const size_t n_pixels = f.pixel_count();
  const int width = f.camera.width;
  const shading::ResolvedHair no_hair = shading::resolve_hair(shading::resolve_sums(), 0.0f);
  if (f.hair.empty()) {
    st.hair.assign(n_pixels, no_hair);
    return;
  }
  st.hair.resize(n_pixels);  // finish writes every pixel
  auto t0 = Clock::now();
  // The raster's points in world space, in its order: the one object's own array (the usual
  // case; no copy per frame), else the objects' concatenation.
  std::vector<glm::vec3> joined;
  if (f.hair.size() > 1)
    for (const Strands* s : f.hair) joined.insert(joined.end(), s->points.begin(), s->points.end());
  const glm::vec3* world = f.hair.size() > 1 ? joined.data() : f.hair[0]->points.data();
  const size_t n_points = f.hair.size() > 1 ? joined.size() : f.hair[0]->points.size();
  // `reference` evaluates every fragment through the maps' own lookups; the fast path resolves the
  // eye map's and the lights' constants once per tile and frame, with the same arithmetic (bit for
  // bit, tested).
  const auto shade_reference = [&](const glm::vec3& P, const auto& surface) { return shade(f, P, true, surface); };
  const auto shade_fast = [&](const glm::vec3& P, const auto& surface) {
    return shade(lights, P, true, surface, [&](size_t l) { return lights[l].map->project(P); });
  };
  std::vector<ResolveLight> simd_lights;
  for (const FrameLight& l : lights) simd_lights.push_back({l.terms, l.color, l.map ? &*l.map : nullptr});
  const ResolveShading simd_shading{world,
                                    f.point_object.data(),
                                    f.hair_shading.data(),
                                    f.hair_shading.size(),
                                    f.camera.perspective,
                                    f.eye_position,
                                    f.view_direction,
                                    simd_lights.data(),
                                    simd_lights.size()};
  // The vector kernel gathers the points by int32 index (3 floats a point).
  const bool gathers_reach = n_points < (size_t(INT32_MAX) - 6) / 3;
  const bool simd =
      gathers_reach && (mode == CameraResolve::FastLibm || (mode == CameraResolve::Fast && resolve_simd_pays()));
  const ResolveMath math = mode == CameraResolve::FastLibm ? ResolveMath::Libm : ResolveMath::Vector;
  const auto shade_tile = [&](const TileRecords& rec, size_t first_run, size_t first_record) {
    if (reference)
      shade_records(f, world, rec, first_run, first_record, shade_reference, st.sums);
    else if (simd)
      shade_records_vector(f, simd_shading, rec, first_run, first_record, math, st.sums);
    else
      shade_records(f, world, rec, first_run, first_record, shade_fast, st.sums);
  };
  const auto finish = [&] {
    tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
      st.hair[i] = st.sums[i].w > 0.0f ? shading::resolve_hair(st.sums[i], st.total_optical_depth[i]) : no_hair;
    });
  };

  if (reuse) {
    out.timings.push_back({"hair setup (reused)", 0.0});
    tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
      shading::ResolveSums& s = st.sums[i];
      s.rgb = glm::vec3(0.0f);
      s.w = 0.0f;
      s.wv = 0.0f;
    });
    tbb::parallel_for(tbb::blocked_range<size_t>(0, st.tiles.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        if (cancel_requested(cancel)) return;
        shade_tile(st.tiles[k], 0, 0);
      }
    });
    check_cancel(cancel);
    finish();
    out.camera_stats = st.eye_stats;
    // The eye stages as the frame that ran them listed them, each marked reused, but the resolve.
    const double resolve_ms = ms_since(t0);
    for (const PassTiming& p : st.eye_stats.passes)
      out.timings.push_back(p.name == "resolve" ? RenderTiming{"eye resolve", resolve_ms}
                                                : RenderTiming{"eye " + p.name + " (reused)", 0.0});
    out.eye_reused = true;
    return;
  }

  const std::unique_ptr<SegmentRaster> hair_raster = camera_hair_raster(f, n_points, mesh.depth);
  const SegmentRaster& raster = *hair_raster;
  out.timings.push_back({"hair setup", ms_since(t0)});
  check_cancel(cancel);
  VisibilityMap& eye = st.eye;  // the eye-space visibility function per pixel
  eye.method = f.oit;
  eye.resolution = width;
  eye.stats = BuildStats{};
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
  // The records are kept for the next frame while they fit an eighth of memory_limit_mb; past
  // that, the tiles' records go to a per-thread buffer and are shaded at once, kept for nothing.
  const uint64_t keep_budget = f.memory_limit / 8;
  const float cutoff = resolve_cutoff(*f.settings);
  std::atomic<uint64_t> kept_bytes{0};
  std::atomic<bool> all_kept{true};
  tbb::enumerable_thread_specific<TileRecords> spill;
  st.tiles.resize(raster.tile_count());
  for (TileRecords& rec : st.tiles) rec.clear();
  st.sums.resize(n_pixels);
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) { st.sums[i] = shading::resolve_sums(); });

  // "resolve": in each tile, once the eye-space passes have finished its pixels, a sweep over the
  // same fragments that weighs each by its transmittance from the camera (a record per fragment
  // that reaches), then the records' shading.
  // Fast and FastLibm weigh a dc or dc-fused eye map's fragments a pixel at a time in vector form
  // (eye_weights_simd: the same T_front and, with FastLibm, the same weights bit for bit).
  const bool eye_simd = mode == CameraResolve::FastLibm || (mode == CameraResolve::Fast && resolve_simd_pays());
  tbb::enumerable_thread_specific<std::vector<float>> eye_weights;  // a pixel's T_front, then its w
  const auto resolve_fragments = [&](TileContext& t, const auto& front_optical_depth,
                                     const MapLookup* vector_eye = nullptr) {
    const size_t bound = t.fragment_count();
    TileRecords* rec = &st.tiles[t.tile()];
    const uint64_t bytes = uint64_t(bound) * sizeof(ShadeRecord) + kTileTexels * sizeof(PixelRun);
    if (!all_kept.load(std::memory_order_relaxed) || kept_bytes.fetch_add(bytes) + bytes > keep_budget) {
      all_kept = false;
      rec = &spill.local();
      rec->clear();
    }
    const size_t first_run = rec->runs.size(), first_record = rec->records.size();
    rec->records.reserve(first_record + bound);
    t.by_texel([&](uint32_t, size_t i, const TexelFragments& frag) {
      shading::ResolveSums& s = st.sums[i];
      const int x = int(i % size_t(width)), y = int(i / size_t(width));
      const size_t before = rec->records.size();
      if (vector_eye) {
        std::vector<float>& buf = eye_weights.local();
        if (buf.size() < 2 * size_t(frag.n)) buf.resize(2 * size_t(frag.n));
        float* const T_front = buf.data();
        float* const w = T_front + frag.n;
        const int K = vector_eye->bins_k();
        eye_weights_simd(vector_eye->texels() + i * size_t(HS_BINS_STRIDE(K)), K, frag.depth, frag.a, frag.n, T_front,
                         w, math);
        for (uint32_t j = 0; j < frag.n; ++j) {
          if (!shading::resolve_reaches(s, T_front[j], frag.b[j], frag.depth[j], cutoff)) continue;
          rec->records.push_back({w[j], frag.t[j], raster.segment_first_point(frag.segment[j])});
        }
        if (rec->records.size() > before) rec->runs.push_back({uint32_t(i), uint32_t(rec->records.size() - before)});
        return;
      }
      for (uint32_t j = 0; j < frag.n; ++j) {
        const float depth = frag.depth[j], b = frag.b[j];
        const float T_front = front_optical_depth(i, x, y, depth);
        // resolve_reaches first: the pixel's hair depth counts every fragment, skipped or not.
        if (!shading::resolve_reaches(s, T_front, b, depth, cutoff)) continue;
        rec->records.push_back(
            {shading::resolve_weight(frag.a[j], T_front), frag.t[j], raster.segment_first_point(frag.segment[j])});
      }
      if (rec->records.size() > before) rec->runs.push_back({uint32_t(i), uint32_t(rec->records.size() - before)});
    });
    shade_tile(*rec, first_run, first_record);
  };
  auto resolve_body = [&](TileContext& t) {
    if (reference) {
      resolve_fragments(t, [&](size_t i, int x, int y, float depth) {
        return f.oit == Method::Exact ? exact_front(i, depth) : eye.texel_optical_depth(x, y, depth);
      });
      return;
    }
    if (f.oit == Method::Exact) {
      resolve_fragments(t, [&](size_t i, int, int, float depth) { return exact_front(i, depth); });
      return;
    }
    const MapLookup eye_lookup(eye);  // per tile: the eye map's storage is in place once its passes run
    resolve_fragments(
        t, [&](size_t, int x, int y, float depth) { return eye_lookup.optical_depth(x, y, depth); },
        eye_simd && eye_lookup.bins_k() > 0 ? &eye_lookup : nullptr);
  };
  LambdaWork<decltype(resolve_body)> resolve(resolve_body);
  TileScratch own_scratch;
  run_method_tiles(raster, f.oit, eye_settings, f.memory_limit, cancel, scratch ? *scratch : own_scratch, eye,
                   TileAfter{&resolve, "resolve", true});
  st.total_optical_depth.resize(n_pixels);
  tbb::parallel_for(size_t(0), n_pixels, [&](size_t i) {
    if (!(st.sums[i].w > 0.0f)) return;
    float T_total;
    if (f.oit == Method::Exact) {
      const uint32_t end = eye.exact_offsets[i + 1];
      T_total = end > eye.exact_offsets[i] ? eye.exact_optical_depth[end - 1] : 0.0f;
    } else {
      T_total = eye.texel_optical_depth(int(i % size_t(width)), int(i / size_t(width)), 2.0f);
    }
    st.total_optical_depth[i] = T_total;
  });
  finish();
  out.camera_stats = eye.stats;
  for (const PassTiming& p : eye.stats.passes) out.timings.push_back({"eye " + p.name, p.ms});
  if (all_kept) {
    st.eye_stats = eye.stats;
  } else {
    for (TileRecords& rec : st.tiles) rec = TileRecords{};  // a partial set is of no use: its memory back
    st.tiles.clear();
  }
  st.eye_key = all_kept ? f.eye_key : 0;
}

}  // namespace

void camera_view(const CameraFrame& f, const std::atomic<bool>* cancel, CameraImages& out, TileScratch* scratch,
                 CameraResolve resolve, CameraViewState* state) {
  const size_t n_pixels = f.pixel_count();
  const bool reference = resolve == CameraResolve::Reference;
  CameraViewStatePtr own_state;
  if (!state) own_state = make_camera_view_state(), state = own_state.get();
  CameraSlot& st = state->pick(f.eye_key);
  // The eye work of the frame before is this frame's where its inputs are the same (eye_key) and
  // the same resolve weighed it. Anything else redoes it, and until it completes there is none.
  const bool reuse = f.eye_key != 0 && st.eye_key == f.eye_key && st.reference == reference && st.pixels == n_pixels;
  if (!reuse) {
    st.eye_key = 0;
    st.reference = reference;
    st.pixels = n_pixels;
  }
  const std::vector<FrameLight> lights = frame_lights(f);
  check_cancel(cancel);
  // The meshes' shading vectorized where the records' is (hair_pixels), with the same math.
  const bool mesh_simd = resolve == CameraResolve::FastLibm || (resolve == CameraResolve::Fast && resolve_simd_pays());
  const ResolveMath math = resolve == CameraResolve::FastLibm ? ResolveMath::Libm : ResolveMath::Vector;
  mesh_pixels(f, lights, reference, mesh_simd, math, reuse, cancel, st.mesh, out);
  hair_pixels(f, st.mesh, lights, resolve, reuse, cancel, scratch, st, out);
  const MeshPixels& mesh = st.mesh;
  const LargeVector<shading::ResolvedHair>& hair = st.hair;

  // ---- composite: hair over the meshes over a transparent background --------------------------
  const auto t0 = Clock::now();
  // The loop below writes every element: no fill first.
  out.rgba.resize(n_pixels * 4);
  out.depth.resize(n_pixels);
  out.hair_alpha.resize(n_pixels);
  out.visibility.resize(n_pixels);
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
