// Small synthetic scenes and helpers shared by the shadow-method and rasterizer tests: sheets of
// parallel strands (whose optical depth has a closed form), clouds of curly strands, and a
// deterministic random generator whose sequence does not depend on the standard library.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/light_view.h"
#include "core/settings.h"
#include "core/strands.h"
#include "cpu/cpu_backend.h"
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

// Test settings: explicit kernel width (the library default may change) and resolution.
inline hs::Settings settings(int resolution, float kernel_width = 1.0f) {
  hs::Settings st;
  st.shadow_resolution = resolution;
  st.kernel_width = kernel_width;
  return st;
}

inline hs::VisibilityMap build(const std::vector<const hs::Strands*>& hair, const hs::Light& light,
                               const hs::Settings& st, hs::Method method) {
  hs::BuildRequest req;
  req.hair = hair;
  req.light = light;
  req.settings = st;
  req.method = method;
  return hs::cpu::build_visibility(req);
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

}  // namespace hs_test
