// The parameter tables (core/params.h) against the structs they describe, the renderer's range
// checks at exactly the table's ends, and the one object -> world convention (core/ingest.h).
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "core/error.h"
#include "core/ingest.h"
#include "core/params.h"
#include "render/renderer.h"

namespace {

// The message of the hs::Error `fn` throws ("" when it throws none).
template <class Fn>
std::string error_of(const Fn& fn) {
  try {
    fn();
  } catch (const hs::Error& e) {
    EXPECT_EQ(e.status(), hs::Status::InvalidArgument);
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Params, DefaultsAreTheStructInitialisers) {
  const hs::Settings s;
  for (const hs::ParamInfo& p : hs::settings_params()) {
    SCOPED_TRACE(p.name);
    EXPECT_EQ(p.default_value, hs::get_param(s, p.name, false));
    EXPECT_TRUE(p.contains(p.default_value));
  }
  EXPECT_EQ(hs::settings_param("shadow_resolution").default_value, double(s.shadow_resolution));
  EXPECT_EQ(hs::settings_param("kernel_width").default_value, double(s.kernel_width));
  EXPECT_EQ(hs::settings_param("memory_limit_mb").default_value, double(s.memory_limit_mb));
  const hs::RenderSettings r;
  EXPECT_EQ(hs::render_param("width").default_value, double(r.width));
  EXPECT_EQ(hs::render_param("height").default_value, double(r.height));
  EXPECT_EQ(hs::render_param("camera_filter").default_value, double(r.camera_filter));
  EXPECT_EQ(hs::render_param("oit_clusters").default_value, double(r.oit_clusters));
  EXPECT_EQ(hs::render_param("ambient").default_value, double(r.ambient));
  EXPECT_EQ(hs::settings_param("shadow_resolution").min, double(hs::kMinShadowResolution));
  EXPECT_EQ(hs::settings_param("shadow_resolution").max, double(hs::kMaxShadowResolution));
}

TEST(Params, MessagesNameTheParameterAndItsRange) {
  hs::Settings s;
  s.clusters = 9;
  EXPECT_EQ(error_of([&] { hs::validate_settings(s); }), "clusters must be in [1, 8] (got 9)");
  s = hs::Settings{};
  s.kernel_width = 0.0f;
  EXPECT_EQ(error_of([&] { hs::validate_settings(s); }), "kernel_width must be in (0, 64] texels (got 0)");
  s = hs::Settings{};
  EXPECT_EQ(error_of([&] { hs::set_param(s, "memory_limit_mb", double(int64_t(1) << 40), true); }),
            "memory_limit_mb must be in [16, 16777216] MB (got 1099511627776)");
  EXPECT_EQ(s.memory_limit_mb, hs::Settings{}.memory_limit_mb) << "unchanged after a refusal";
  EXPECT_NE(error_of([&] { hs::set_param(s, "clustres", 2, true); }).find("unknown parameter 'clustres' (valid: "),
            std::string::npos);
  hs::RenderSettings r;
  r.camera_filter = 0.0f;
  EXPECT_EQ(error_of([&] { hs::render::validate_render_settings(r); }),
            "render: camera_filter must be in (0, 8] pixels (got 0)");
}

TEST(Params, RenderRangesAreEnforcedAtExactlyTheirEnds) {
  for (const hs::ParamInfo& p : hs::render_params()) {
    SCOPED_TRACE(p.name);
    const bool is_int = p.type == hs::ParamType::Int;
    const auto check = [&](double value, bool accepted) {
      hs::RenderSettings r;
      const std::string name = p.name;
      if (name == "width") r.width = int(value);
      else if (name == "height") r.height = int(value);
      else if (name == "oit_clusters") r.oit_clusters = int(value);
      else if (name == "camera_filter") r.camera_filter = float(value);
      else if (name == "ambient") r.ambient = float(value);
      else FAIL() << "a render parameter this test does not know";
      const std::string message = error_of([&] { hs::render::validate_render_settings(r); });
      if (accepted) EXPECT_EQ(message, "") << value;
      else EXPECT_EQ(message.find("render: " + name + " must be in "), 0u) << value << ": " << message;
    };
    const auto step = [&](double end, double direction) {
      return is_int ? end + direction
                    : double(std::nextafter(float(end), float(direction) * std::numeric_limits<float>::infinity()));
    };
    check(p.min, p.min_inclusive);
    check(step(p.min, -1.0), false);
    check(step(p.min, +1.0), true);
    check(p.max, p.max_inclusive);
    check(step(p.max, +1.0), false);
    check(step(p.max, -1.0), true);
  }
}

// ---- core/ingest.h ----------------------------------------------------------------------------

namespace {

hs::Strands two_strands() {
  hs::Strands s;
  s.points = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 1, 0}};
  s.offsets = {0, 2, 4};
  s.radius = {0.01f, 0.02f, 0.03f, 0.04f};
  s.opacity = {1, 1, 1, 1};
  return s;
}

// One triangle in z = 0, counter-clockwise seen from +Z, with +Z vertex normals.
hs::Mesh triangle() {
  hs::Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  m.indices = {0, 1, 2};
  return m;
}

glm::vec3 winding_normal(const hs::Mesh& m) {
  const glm::vec3* p = m.positions.data();
  return glm::cross(p[m.indices[1]] - p[m.indices[0]], p[m.indices[2]] - p[m.indices[0]]);
}

}  // namespace

TEST(Ingest, RadiusScalesWithTheObjectsUniformScale) {
  const glm::dmat4 move = glm::translate(glm::dmat4(1.0), glm::dvec3(1, 2, 3));
  // Uniform scale 2: radii double, points move.
  hs::Strands s = two_strands();
  hs::transform_hair(s, glm::scale(move, glm::dvec3(2.0)));
  EXPECT_EQ(s.points[1], glm::vec3(1, 2, 5));
  EXPECT_EQ(s.points[3], glm::vec3(3, 4, 3));
  for (size_t i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(s.radius[i], 2.0f * two_strands().radius[i]);
  // Non-uniform (1, 2, 4): cbrt(8) = 2. A mirror keeps radii positive.
  s = two_strands();
  hs::transform_hair(s, glm::scale(glm::dmat4(1.0), glm::dvec3(1, 2, 4)));
  EXPECT_FLOAT_EQ(s.radius[0], 0.02f);
  s = two_strands();
  hs::transform_hair(s, glm::scale(glm::dmat4(1.0), glm::dvec3(-1, 1, 1)));
  EXPECT_FLOAT_EQ(s.radius[2], 0.03f);
  EXPECT_EQ(s.points[2], glm::vec3(-1, 0, 0));
  // Identity leaves everything as it was; a zero scale gives radius 0 (an object scaled away).
  s = two_strands();
  hs::transform_hair(s, glm::dmat4(1.0));
  EXPECT_EQ(s.points, two_strands().points);
  EXPECT_EQ(s.radius, two_strands().radius);
  hs::transform_hair(s, glm::scale(move, glm::dvec3(0.0)));
  for (float r : s.radius) EXPECT_EQ(r, 0.0f);
}

TEST(Ingest, RefusesNonAffineAndOverflowingTransforms) {
  hs::Strands s = two_strands();
  glm::dmat4 projective(1.0);
  projective[0][3] = 5.0;  // a translation written row-major lands in the bottom row
  EXPECT_NE(error_of([&] { hs::transform_hair(s, projective); }).find("bottom row"), std::string::npos);
  hs::Mesh m = triangle();
  EXPECT_NE(error_of([&] { hs::transform_mesh(m, projective); }).find("bottom row"), std::string::npos);
  glm::dmat4 nan(1.0);
  nan[1][1] = std::nan("");
  EXPECT_NE(error_of([&] { hs::transform_hair(s, nan); }).find("non-finite"), std::string::npos);
  const glm::dmat4 huge = glm::scale(glm::dmat4(1.0), glm::dvec3(1e30));
  s.points[1] = glm::vec3(0, 0, 1e20f);
  EXPECT_NE(error_of([&] { hs::transform_hair(s, huge); }).find("after the transform"), std::string::npos);
  m.positions[1] = glm::vec3(1e20f, 0, 0);
  EXPECT_NE(error_of([&] { hs::transform_mesh(m, huge); }).find("overflows float"), std::string::npos);
}

TEST(Ingest, MeshNormalsAndWindingAgreeUnderMirrorsAndShear) {
  const glm::dmat4 transforms[] = {
      glm::dmat4(1.0),
      glm::scale(glm::dmat4(1.0), glm::dvec3(-1, 1, 1)),                                        // mirror
      glm::scale(glm::rotate(glm::dmat4(1.0), 0.7, glm::dvec3(1, 2, 3)), glm::dvec3(2, -3, 0.5)),  // mirror, rotated
      glm::scale(glm::dmat4(1.0), glm::dvec3(1, 1, -2)),
  };
  for (const glm::dmat4& xf : transforms) {
    hs::Mesh m = triangle();
    hs::transform_mesh(m, xf);
    const glm::vec3 face = glm::normalize(winding_normal(m));
    for (const glm::vec3& n : m.normals) {
      EXPECT_NEAR(glm::length(n), 1.0f, 1e-6f);                // renormalised (float rounding)
      EXPECT_NEAR(glm::dot(n, face), 1.0f, 1e-5f) << "winding and normal agree";  // a flat triangle
    }
    const bool mirror = glm::determinant(glm::dmat3(xf)) < 0.0;
    EXPECT_EQ(m.indices, mirror ? (std::vector<uint32_t>{0, 2, 1}) : (std::vector<uint32_t>{0, 1, 2}));
  }
  // Non-uniform scale: normals by the inverse transpose. The plane x + y = 0 scaled (2, 1, 1)
  // becomes x / 2 + y = 0, normal (1/2, 1, 0) normalised.
  hs::Mesh m;
  m.positions = {{0, 0, 0}, {0, 0, 1}, {1, -1, 0}};
  m.normals = {glm::normalize(glm::vec3(1, 1, 0))};
  m.normals.resize(3, m.normals[0]);
  m.indices = {0, 1, 2};
  hs::transform_mesh(m, glm::scale(glm::dmat4(1.0), glm::dvec3(2, 1, 1)));
  const glm::vec3 want = glm::normalize(glm::vec3(0.5f, 1.0f, 0.0f));
  for (const glm::vec3& n : m.normals) EXPECT_NEAR(glm::length(n - want), 0.0f, 1e-6f);
  // A singular transform leaves finite normals (zero where the surface collapses).
  hs::Mesh flat = triangle();
  hs::transform_mesh(flat, glm::scale(glm::dmat4(1.0), glm::dvec3(1, 1, 0)));
  for (const glm::vec3& n : flat.normals) EXPECT_TRUE(std::isfinite(n.x) && std::isfinite(n.y) && std::isfinite(n.z));
}
