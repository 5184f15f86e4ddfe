// Small synthetic scenes and helpers shared by the shadow-method and rasterizer tests: sheets of
// parallel strands (whose optical depth has a closed form), clouds of curly strands, and a
// deterministic random generator whose sequence does not depend on the standard library. At the
// end (hs_test::api), what the tests that go through the public C API share: descriptors of a
// ball of strands, lights and a camera, a context holding them, and the status assertion.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/vec3.hpp>

#include "core/light_view.h"
#include "core/scene.h"
#include "core/settings.h"
#include "core/strands.h"
#include "cpu/cpu_backend.h"
#include "hairshadow.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"

namespace hs_test {

// SplitMix64: a fully specified generator, so every platform draws the same scenes (unlike
// std::uniform_real_distribution, whose algorithm is implementation-defined).
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  double normal() {  // Box-Muller
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t state_;
};

inline void add_strand(hs::Strands& s, const std::vector<glm::vec3>& points, float radius, float opacity) {
  for (const glm::vec3& p : points) {
    s.points.push_back(p);
    s.radius.push_back(radius);
    s.opacity.push_back(opacity);
  }
  s.offsets.push_back(uint32_t(s.points.size()));
}

inline void append(hs::Strands& dst, const hs::Strands& src) {
  const uint32_t base = uint32_t(dst.points.size());
  dst.points.insert(dst.points.end(), src.points.begin(), src.points.end());
  dst.radius.insert(dst.radius.end(), src.radius.begin(), src.radius.end());
  dst.opacity.insert(dst.opacity.end(), src.opacity.begin(), src.opacity.end());
  for (size_t i = 1; i < src.offsets.size(); ++i) dst.offsets.push_back(base + src.offsets[i]);
}

// A sheet of straight strands parallel to X in the plane z = `z`: strand i runs from
// (-half, y_i, z) to (half, y_i, z) with y_i = -half + (i + phase) * spacing, for every y_i <= half.
// Under a sun travelling along -Z (or a point light on the Z axis) the sheet is perpendicular to
// the light, so all its fragments share one depth.
inline hs::Strands make_sheet(float z, float half, float spacing, float radius, float opacity,
                              float phase = 0.5f, int points_per_strand = 2) {
  hs::Strands s;
  for (int i = 0;; ++i) {
    const float y = -half + (float(i) + phase) * spacing;
    if (y > half) break;
    std::vector<glm::vec3> pts;
    for (int k = 0; k < points_per_strand; ++k)
      pts.emplace_back(-half + 2.0f * half * float(k) / float(points_per_strand - 1), y, z);
    add_strand(s, pts, radius, opacity);
  }
  return s;
}

// `n` curly strands of `points` points rooted inside the unit ball: a random walk of step `step`
// that keeps turning. Depths along any light ray are spread out, as in real hair.
inline hs::Strands make_cloud(int n, int points, uint64_t seed, float radius, float opacity,
                              float step = 0.06f) {
  Rng rng(seed);
  hs::Strands s;
  for (int i = 0; i < n; ++i) {
    glm::vec3 p;
    do p = glm::vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    while (glm::length(p) > 1.0f);
    glm::vec3 dir = glm::normalize(glm::vec3(rng.normal(), rng.normal(), rng.normal()));
    std::vector<glm::vec3> pts;
    for (int k = 0; k < points; ++k) {
      pts.push_back(p);
      dir = glm::normalize(dir + 0.5f * glm::vec3(rng.normal(), rng.normal(), rng.normal()));
      p += step * dir;
    }
    add_strand(s, pts, radius, opacity);
  }
  return s;
}

inline hs::Light sun(const glm::vec3& direction) {
  hs::Light l;
  l.type = hs::LightType::Sun;
  l.direction = direction;
  return l;
}

inline hs::Light point_light(const glm::vec3& position) {
  hs::Light l;
  l.type = hs::LightType::Point;
  l.position = position;
  return l;
}

// A frame's scene: `hair`, one sun of `power` from above front, and a camera 3.4 m away looking at
// the origin from the front-right.
inline hs::Scene camera_scene(hs::Strands hair, float power = 1.0f) {
  hs::Scene scene;
  hs::HairObject object;
  object.strands = std::move(hair);
  scene.hair.push_back(std::move(object));
  hs::SceneLight light;
  light.view = sun(glm::normalize(glm::vec3(0.3f, 0.2f, -1.0f)));
  light.shading.power = power;
  scene.lights.push_back(light);
  scene.camera.camera_to_world =
      glm::inverse(glm::lookAt(glm::vec3(0.8f, -3.2f, 1.2f), glm::vec3(0.0f), glm::vec3(0.0f, 0.0f, 1.0f)));
  scene.camera.clip_start = 0.1f;
  scene.camera.clip_end = 20.0f;
  scene.has_camera = true;
  return scene;
}

// A spot light at `position` aimed at the origin.
inline hs::SceneLight spot_at(const glm::vec3& position, float power, float size, float blend) {
  hs::SceneLight spot;
  spot.view.type = hs::LightType::Spot;
  spot.view.position = position;
  spot.view.direction = -position;
  spot.shading.power = power;
  spot.shading.spot_size = size;
  spot.shading.spot_blend = blend;
  return spot;
}

// Uniform floats in [0, 1) from a 32-bit LCG (Numerical Recipes' constants): hand-made inputs, the
// same on every platform.
struct Lcg {
  uint32_t seed;
  float next() {
    seed = seed * 1664525u + 1013904223u;
    return float(seed >> 8) * (1.0f / 16777216.0f);
  }
};

// Test settings: explicit kernel width (the library default may change) and resolution.
inline hs::Settings settings(int resolution, float kernel_width = 1.0f) {
  hs::Settings st;
  st.shadow_resolution = resolution;
  st.kernel_width = kernel_width;
  return st;
}

// One light's build of `method` over `hair`, for any backend.
inline hs::BuildRequest request(const std::vector<const hs::Strands*>& hair, const hs::Light& light,
                                const hs::Settings& st, hs::Method method) {
  hs::BuildRequest req;
  req.hair = hair;
  req.light = light;
  req.settings = st;
  req.method = method;
  return req;
}

inline hs::VisibilityMap build(const std::vector<const hs::Strands*>& hair, const hs::Light& light,
                               const hs::Settings& st, hs::Method method) {
  return hs::cpu::build_visibility(request(hair, light, st, method));
}

inline hs::VisibilityMap build(const hs::Strands& hair, const hs::Light& light, const hs::Settings& st,
                               hs::Method method) {
  return build(std::vector<const hs::Strands*>{&hair}, light, st, method);
}

// Segment midpoints: receivers spread through the hair volume.
inline std::vector<glm::vec3> segment_midpoints(const hs::Strands& s) {
  std::vector<glm::vec3> out;
  for (size_t k = 0; k + 1 < s.offsets.size(); ++k)
    for (uint32_t i = s.offsets[k]; i + 1 < s.offsets[k + 1]; ++i)
      out.push_back(0.5f * (s.points[i] + s.points[i + 1]));
  return out;
}

inline std::vector<float> transmittance(const hs::VisibilityMap& map, const std::vector<glm::vec3>& points) {
  std::vector<float> v(points.size());
  map.transmittance(points.data(), points.size(), v.data());
  return v;
}

// Optical depth of a sheet of thin strands in the model the rasterizer implements, from first
// principles: a texel at distance x (texels) across a strand of projected width w sees opacity
// a(x) = alpha * (Phi((x + w/2)/sigma) - Phi((x - w/2)/sigma)), zero beyond the 3-sigma support
// |x| > w/2 + 3 sigma, and strands lie every p texels, so per texel
//   T = sum_i -ln(1 - a(x_i))  ~=  (1/p) * integral of -ln(1 - a(x)) dx.
// Integrated here in double with the exact erf (composite Simpson, 20000 intervals).
inline double sheet_optical_depth(double alpha, double w, double p, double sigma) {
  const double cut = 0.5 * w + 3.0 * sigma;
  const auto f = [&](double x) {
    const double c = 0.5 * (std::erf((x + 0.5 * w) / (std::sqrt(2.0) * sigma)) -
                            std::erf((x - 0.5 * w) / (std::sqrt(2.0) * sigma)));
    return -std::log1p(-alpha * c);
  };
  const int n = 20000;
  const double h = 2.0 * cut / n;
  double sum = f(-cut) + f(cut);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * f(-cut + i * h);
  return sum * h / 3.0 / p;
}

// The largest single-fragment optical weight at the edge of the 3-sigma support: a texel sum over
// strands that are cut off there differs from the integral above by at most this much per edge
// (a Riemann sum of a monotone tail is off by at most its first term).
inline double sheet_cut_jump(double alpha, double w, double sigma) {
  const double x = 0.5 * w + 3.0 * sigma;
  const double c = 0.5 * (std::erf((x + 0.5 * w) / (std::sqrt(2.0) * sigma)) -
                          std::erf((x - 0.5 * w) / (std::sqrt(2.0) * sigma)));
  return -std::log1p(-alpha * c);
}

// ---- through the C API -----------------------------------------------------------------------
namespace api {

// The calling thread's last error message ("" if none); reading it clears it.
inline std::string last_message() {
  const char* m = nullptr;
  hsGetLastError(&m);
  return m ? m : "";
}

inline HSBuffer buffer(const void* data, size_t count, HSFormat format) {
  HSBuffer b;
  std::memset(&b, 0, sizeof b);
  b.data = data;
  b.count = count;
  b.format = format;
  return b;
}

// n radial strands over a unit sphere's directions (a Fibonacci spiral), `points` points each from
// radius 0.6 outwards `step` apart, shifted by `shift` in x: a small head of hair, dense enough to
// shadow itself and what lies behind it.
struct Ball {
  std::vector<float> xyz;
  std::vector<uint32_t> offsets{0};
  float default_radius = 0.004f, default_opacity = 0.6f;
  explicit Ball(int n, int points = 4, float step = 0.1f, float shift = 0.0f) {
    for (int s = 0; s < n; ++s) {
      const float u = (float(s) + 0.5f) / float(n), z = 1.0f - 2.0f * u, r = std::sqrt(1.0f - z * z);
      const float a = 2.399963f * float(s);
      for (int i = 0; i < points; ++i) {
        const float t = 0.6f + step * float(i);
        xyz.insert(xyz.end(), {t * r * std::cos(a) + shift, t * r * std::sin(a), t * z});
      }
      offsets.push_back(uint32_t(xyz.size() / 3));
    }
  }
  HSHairDesc desc() const {
    HSHairDesc d;
    std::memset(&d, 0, sizeof d);
    d.points = buffer(xyz.data(), xyz.size() / 3, HS_FORMAT_FLOAT3);
    d.strand_offsets = buffer(offsets.data(), offsets.size(), HS_FORMAT_UINT32);
    d.default_radius = default_radius;
    d.default_opacity = default_opacity;
    return d;
  }
};

inline HSLightDesc sun_desc(float dx, float dy, float dz, float power = 3.0f) {
  HSLightDesc l;
  std::memset(&l, 0, sizeof l);
  l.type = HS_LIGHT_SUN;
  l.direction[0] = dx, l.direction[1] = dy, l.direction[2] = dz;
  l.color[0] = l.color[1] = l.color[2] = 1.0f;
  l.power = power;
  return l;
}

inline HSLightDesc point_light_desc(float x, float y, float z, float power = 800.0f) {
  HSLightDesc l = sun_desc(0.0f, 0.0f, -1.0f, power);
  l.type = HS_LIGHT_POINT;
  l.position[0] = x, l.position[1] = y, l.position[2] = z;
  return l;
}

// A perspective camera at `eye` looking at the origin, +Z up (column-major camera_to_world;
// Blender's convention: the camera looks down its local -Z).
inline HSCameraDesc camera_at(float ex, float ey, float ez) {
  HSCameraDesc c;
  std::memset(&c, 0, sizeof c);
  c.type = HS_CAMERA_PERSPECTIVE;
  c.sensor_fit = HS_SENSOR_FIT_AUTO;
  const float e[3] = {ex, ey, ez};
  float f[3] = {-ex, -ey, -ez};  // forward
  const float fl = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  for (float& v : f) v /= fl;
  float r[3] = {f[1] * 1.0f - f[2] * 0.0f, f[2] * 0.0f - f[0] * 1.0f, 0.0f};  // f x up(0,0,1)
  const float rl = std::sqrt(r[0] * r[0] + r[1] * r[1]);
  for (float& v : r) v /= rl;
  const float u[3] = {r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]};
  float* m = c.camera_to_world;
  for (int i = 0; i < 3; ++i) {
    m[0 + i] = r[i];   // column 0: camera +X
    m[4 + i] = u[i];   // column 1: camera +Y
    m[8 + i] = -f[i];  // column 2: camera +Z
    m[12 + i] = e[i];
  }
  m[15] = 1.0f;
  c.lens_mm = 50.0f;
  c.sensor_width_mm = 36.0f;
  c.sensor_height_mm = 24.0f;
  c.ortho_scale = 6.0f;
  c.clip_start = 0.1f;
  c.clip_end = 100.0f;
  return c;
}

inline HSRenderDesc render_desc(int width, int height) {
  HSRenderDesc r;
  std::memset(&r, 0, sizeof r);
  r.width = width, r.height = height;
  r.ambient = 0.05f;
  return r;
}

// A context on `backend` holding `hair`, `light` and (if given) `camera`, or nullptr with the
// library's reason in *why.
inline HSContext context_with(const char* backend, const HSHairDesc& hair, const HSLightDesc& light,
                              const HSCameraDesc* camera, std::string* why) {
  HSContext ctx = nullptr;
  if (hsContextCreate(backend, &ctx) != HS_OK) {
    *why = last_message();
    return nullptr;
  }
  if (hsContextAddHair(ctx, &hair, nullptr) != HS_OK || hsContextAddLight(ctx, &light, nullptr) != HS_OK ||
      (camera && hsContextSetCamera(ctx, camera) != HS_OK)) {
    *why = last_message();
    hsContextRelease(ctx);
    return nullptr;
  }
  return ctx;
}

}  // namespace api
}  // namespace hs_test

// A C-API call that must succeed; on failure the library's message is part of the report.
#define ASSERT_HS_OK(call)                                                                        \
  do {                                                                                            \
    const HSStatus hs_status_ = (call);                                                           \
    ASSERT_EQ(hs_status_, HS_OK) << #call << ": " << (hs_status_ ? ::hs_test::api::last_message() : ""); \
  } while (0)
