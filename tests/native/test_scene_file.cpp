// Tests for the OBJ loader and JSON scene files: hand-made OBJ text, tiny hair and mesh files
// written per test, a table of bad scene files (each must name the JSON path of the bad field),
// plus the real Sintel head when the shared data folder is present.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "core/error.h"
#include "core/params.h"
#include "core/scene.h"
#include "io/hair_files.h"
#include "io/obj_loader.h"
#include "io/scene_file.h"

namespace {

using hs::Mesh;
using hs::Status;
using hs::io::UpAxis;

constexpr double kPi = 3.14159265358979323846;

// Runs `fn`, expects an hs::Error with `status`, and returns its message.
std::string error_message(Status status, const std::function<void()>& fn) {
  try {
    fn();
  } catch (const hs::Error& e) {
    EXPECT_EQ(int(e.status()), int(status)) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no hs::Error thrown";
  return {};
}

void expect_near(const glm::vec3& a, const glm::vec3& b, float tolerance, const std::string& what = "") {
  EXPECT_NEAR(a.x, b.x, tolerance) << what;
  EXPECT_NEAR(a.y, b.y, tolerance) << what;
  EXPECT_NEAR(a.z, b.z, tolerance) << what;
}

// A fresh folder per test, so tests can run in parallel processes.
std::filesystem::path test_dir() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path dir = std::filesystem::path(HS_TEST_TMP_DIR) / "scene_file" /
                                    (std::string(info->test_suite_name()) + "_" + info->name());
  std::filesystem::create_directories(dir);
  return dir;
}

std::string write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  EXPECT_TRUE(out) << "could not write " << path;
  return path.string();
}

// A minimal cyHair file: points only (flags = 2), every strand defaultSegments + 1 points. The
// header's thickness 0 and NaN transparency and colour mean "none", so the loader falls back to
// HairLoadOptions' default radius and opacity and loads no colour.
std::string write_cyhair(const std::filesystem::path& path, const std::vector<glm::vec3>& points,
                         uint32_t points_per_strand) {
  std::vector<uint8_t> bytes;
  const auto u32 = [&](uint32_t v) {
    for (int i = 0; i < 4; ++i) bytes.push_back(uint8_t(v >> (8 * i)));
  };
  const auto f32 = [&](float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    u32(bits);
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  bytes.insert(bytes.end(), {'H', 'A', 'I', 'R'});
  u32(uint32_t(points.size() / points_per_strand));
  u32(uint32_t(points.size()));
  u32(2);                                // flags: points only
  u32(points_per_strand - 1);            // defaultSegments
  f32(0.0f);                             // defaultThickness: none
  f32(nan);                              // defaultTransparency: none
  for (int i = 0; i < 3; ++i) f32(nan);  // defaultColor: none
  bytes.resize(128, 0);                  // info[88]
  for (const glm::vec3& p : points) {
    f32(p.x);
    f32(p.y);
    f32(p.z);
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  out.close();
  EXPECT_TRUE(out) << "could not write " << path;
  return path.string();
}

// Two strands of two points, Y-up: they become (0,0,0)-(0,0,1) and (1,0,0)-(1,0,1) in Z-up.
const std::vector<glm::vec3> kTinyHairYUp = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}};

// A unit quad in the z = 0 plane (Z-up) facing +Z.
const char* const kTinyObj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\n";

std::filesystem::path shared_data_dir() {
  const char* override_dir = std::getenv("HS_SHARED_DATA");
  return override_dir && *override_dir ? std::filesystem::path(override_dir)
                                       : std::filesystem::path(HS_SHARED_DATA_DIR);
}

// =============================================================================================
// OBJ

TEST(ObjLoader, QuadBecomesTwoTriangles) {
  const Mesh mesh = hs::io::parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "quad", UpAxis::Z);
  ASSERT_EQ(mesh.positions.size(), 4u);
  EXPECT_TRUE(mesh.normals.empty());
  EXPECT_EQ(mesh.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(mesh.name, "quad");
  expect_near(mesh.positions[2], {1, 1, 0}, 0.0f);
}

TEST(ObjLoader, PolygonsAreFanTriangulated) {
  const Mesh mesh = hs::io::parse_obj("v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\nf 1 2 3\n",
                                      "pentagon", UpAxis::Z);
  EXPECT_EQ(mesh.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 1, 2}));
}

TEST(ObjLoader, NegativeIndicesCountBackFromTheLatestVertex) {
  // Relative to the vertices defined so far at each face, not at the end of the file.
  const Mesh mesh = hs::io::parse_obj(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\nf 2 -1 3\n", "relative", UpAxis::Z);
  EXPECT_EQ(mesh.indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2, 1, 3, 2}));
}

TEST(ObjLoader, FaceCornersWithNormalsBecomeUniqueVertices) {
  // The first two triangles share positions 2 and 3 but not normals, so they share no vertex; the
  // third reuses two (position, normal) pairs of the first and adds one: 7 vertices in all.
  const Mesh mesh = hs::io::parse_obj(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
      "vn 0 0 2\nvn 0 1 1\n"  // not unit: normalised on load
      "vt 0 0\nvt 1 1\n"
      "f 1//1 2//1 3//1\n"
      "f 2/1/2 4/2/2 3/1/2\n"
      "f 3//1 2//1 4//1\n",  // reuses (3,1) and (2,1), adds (4,1)
      "pairs", UpAxis::Z);
  ASSERT_EQ(mesh.positions.size(), 7u);
  ASSERT_EQ(mesh.normals.size(), 7u);
  EXPECT_EQ(mesh.indices, (std::vector<uint32_t>{0, 1, 2, 3, 4, 5, 2, 1, 6}));
  expect_near(mesh.normals[0], {0, 0, 1}, 1e-6f);
  expect_near(mesh.normals[3], glm::normalize(glm::vec3(0, 1, 1)), 1e-6f);
  expect_near(mesh.positions[3], {1, 0, 0}, 0.0f);
  expect_near(mesh.positions[6], {1, 1, 0}, 0.0f);
  for (const glm::vec3& n : mesh.normals) EXPECT_NEAR(glm::length(n), 1.0f, 1e-6f);
}

TEST(ObjLoader, YUpBecomesZUp) {
  const Mesh mesh =
      hs::io::parse_obj("v 1 2 3\nv 0 0 0\nv 1 0 0\nvn 0 1 0\nf 1//1 2//1 3//1\n", "y", UpAxis::Y);
  expect_near(mesh.positions[0], {1, -3, 2}, 0.0f);
  expect_near(mesh.normals[0], {0, 0, 1}, 0.0f);  // Y-up's up is Z-up's up
  const Mesh same = hs::io::parse_obj("v 1 2 3\nv 0 0 0\nv 1 0 0\nf 1 2 3\n", "z", UpAxis::Z);
  expect_near(same.positions[0], {1, 2, 3}, 0.0f);
}

TEST(ObjLoader, CrlfCommentsBlankLinesAndIgnoredStatements) {
  const std::string text =
      "# Blender 4.0\r\n"
      "mtllib head.mtl\r\n"
      "o Head\r\n"
      "\r\n"
      "v 0 0 0\r\n"
      "v 1.5e0 0 0 # trailing comment\r\n"
      "v\t0\t+1\t0  1.0\r\n"  // tabs, a '+' sign and the optional w
      "vt 0.5 0.5\r\n"
      "g group\r\ns 1\r\nusemtl skin\r\nl 1 2\r\np 1\r\n"
      "f 1/1 2/1 3/1\r\n"
      "   \r\n"
      "f 1 2 3";  // no newline at the end
  const Mesh mesh = hs::io::parse_obj(text, "crlf", UpAxis::Z);
  ASSERT_EQ(mesh.positions.size(), 3u);
  EXPECT_EQ(mesh.indices.size(), 6u);
  expect_near(mesh.positions[1], {1.5f, 0, 0}, 0.0f);
  expect_near(mesh.positions[2], {0, 1, 0}, 0.0f);
}

TEST(ObjLoader, ErrorsNameTheLine) {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";  // lines 1-3
  struct Case {
    std::string text;
    std::string expected;
  };
  const Case cases[] = {
      {tri + "f 1 2 4\n", "m.obj:4: vertex index 4 in face corner '4' is out of range (3 defined so far)"},
      {tri + "f 1 2 -4\n", "m.obj:4: vertex index -4"},
      {tri + "f 0 1 2\n", "m.obj:4: index 0"},
      {tri + "f 1//1 2//1 3//1\n", "m.obj:4: normal index 1"},
      {tri + "f 1/2 2/2 3/2\n", "m.obj:4: texture index 2"},
      {tri + "f 1 2\n", "m.obj:4: a face needs at least 3 vertices"},
      {tri + "f 1 2 x\n", "m.obj:4: malformed face corner 'x'"},
      {tri + "f 1/ 2/ 3/\n", "m.obj:4: malformed face corner '1/'"},
      {tri + "f 1/1/1/1 2 3\n", "m.obj:4: malformed face corner"},
      {"v 0 0 0\nv 1 0 zero\n", "m.obj:2: malformed coordinate 'zero'"},
      {"v 0 0 0\nv 1 0 nan\n", "m.obj:2: coordinate 'nan' is not a finite float"},
      {"v inf 0 0\n", "m.obj:1: coordinate 'inf' is not a finite float"},
      {"v 1e39 0 0\n", "m.obj:1: coordinate '1e39' is not a finite float"},
      {"v 0 0\n", "m.obj:1: 'v' needs 3 numbers"},
      {"vn 0 0 0\n", "m.obj:1: zero-length normal"},
      {"vn 0 0 1 1\n", "m.obj:1: too many numbers after 'vn'"},
      {tri + "vn 0 0 1\nf 1//1 2 3\n", "m.obj:5: a face mixes corners with and without normals"},
      {tri + "vn 0 0 1\nf 1//1 2//1 3//1\nf 1 2 3\n",
       "m.obj:6: this face has no normals but the face on line 5"},
      {tri + "curv 0 1 1 2\n", "m.obj:4: unsupported statement 'curv'"},
      {"\n\n# only comments\n" + tri, "m.obj: no triangles (3 vertices and no faces)"},
      {"", "m.obj: no triangles"},
  };
  for (const Case& c : cases) {
    const std::string message =
        error_message(Status::Io, [&] { hs::io::parse_obj(c.text, "m.obj", UpAxis::Z); });
    EXPECT_NE(message.find(c.expected), std::string::npos) << "text:\n" << c.text << "message: " << message;
  }
}

TEST(ObjLoader, MissingFileNamesThePath) {
  const std::string path = (test_dir() / "missing.obj").string();
  const std::string message = error_message(Status::Io, [&] { hs::io::load_obj(path, UpAxis::Y); });
  EXPECT_NE(message.find("cannot open '" + path + "'"), std::string::npos) << message;
  EXPECT_NE(message.find("No such file"), std::string::npos) << message;
}

TEST(ObjLoader, FileMatchesTextAcrossReadBlocks) {
  // Over 1 MiB, so lines straddle the loader's read blocks; the file name sets Mesh::name.
  std::ostringstream text;
  const int n = 40000;
  for (int i = 0; i < n; ++i) text << "v " << i << ".25 " << (i % 7) << ".5 -" << (i % 13) << ".125\n";
  for (int i = 1; i + 2 <= n; i += 3) text << "f " << i << ' ' << i + 1 << ' ' << i + 2 << "\r\n";
  ASSERT_GT(text.str().size(), size_t(1) << 20);
  const std::string path = write_text(test_dir() / "big_mesh.obj", text.str());
  const Mesh from_file = hs::io::load_obj(path, UpAxis::Y);
  const Mesh from_text = hs::io::parse_obj(text.str(), "big_mesh", UpAxis::Y);
  EXPECT_EQ(from_file.name, "big_mesh");
  ASSERT_EQ(from_file.positions.size(), size_t(n));
  EXPECT_EQ(from_file.indices, from_text.indices);
  for (size_t i = 0; i < from_file.positions.size(); ++i)
    ASSERT_EQ(from_file.positions[i], from_text.positions[i]) << "vertex " << i;
  expect_near(from_file.positions[123], {123.25f, 6.125f, 4.5f}, 1e-4f);  // (x, -z, y)
}

TEST(ObjLoader, ErrorsInFilesNameThePathAndLine) {
  const std::string path = write_text(test_dir() / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  const std::string message = error_message(Status::Io, [&] { hs::io::load_obj(path, UpAxis::Z); });
  EXPECT_EQ(message.rfind(path + ":4: vertex index 9", 0), 0u) << message;
}

TEST(ObjLoader, LoadsSintelHead) {
  const std::filesystem::path path = shared_data_dir() / "sintel" / "sintel_head.obj";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "Sintel data not found at " << path;
  const Mesh mesh = hs::io::load_obj(path.string(), UpAxis::Y);
  EXPECT_GE(mesh.positions.size(), 3046u);  // distinct (position, normal) pairs
  EXPECT_EQ(mesh.normals.size(), mesh.positions.size());
  EXPECT_EQ(mesh.indices.size(), 5952u * 3);
  for (uint32_t i : mesh.indices) ASSERT_LT(i, mesh.positions.size());
  for (const glm::vec3& n : mesh.normals) ASSERT_NEAR(glm::length(n), 1.0f, 1e-3f);
  std::set<std::pair<float, std::pair<float, float>>> distinct;
  float z_min = 1e9f, z_max = -1e9f;
  for (const glm::vec3& p : mesh.positions) {
    distinct.insert({p.x, {p.y, p.z}});
    z_min = std::min(z_min, p.z);
    z_max = std::max(z_max, p.z);
  }
  EXPECT_LE(distinct.size(), 3046u);
  // A head and bust about 1.4-1.7 m up once Y-up became Z-up (y would be near 0 otherwise).
  EXPECT_GT(z_max, 1.5f);
  EXPECT_LT(z_max, 1.9f);
  EXPECT_GT(z_min, 0.8f);
}

// =============================================================================================
// Scene files

TEST(SceneFile, FullSceneEveryField) {
  const std::filesystem::path dir = test_dir();
  std::filesystem::create_directories(dir / "assets");
  write_cyhair(dir / "assets" / "tiny.hair", kTinyHairYUp, 2);
  write_text(dir / "assets" / "tiny.obj", kTinyObj);
  const std::string scene_path = write_text(dir / "scene.json", R"({
    "_comment": "every field, relative paths",
    "hair": [{"file": "assets/tiny.hair", "up": "y", "name": "fringe", "transform": {"translate": [0, 0, 1]},
              "radius": 2e-4, "opacity": 0.5,
              "material": {"melanin": 0.3, "melanin_redness": 0.7, "tint": [1, 0.9, 0.8], "roughness": 0.25,
                           "radial_roughness": 0.4, "opacity": 0.8, "radius_scale": 1.5,
                           "_note": "skipped"}}],
    "meshes": [{"file": "assets/tiny.obj", "up": "z", "color": [0.1, 0.2, 0.3], "name": "floor",
                "transform": [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0.5, 0, 2, 1]}],
    "lights": [
      {"type": "sun", "name": "key", "direction": [0, 0, -2], "color": [1, 0.9, 0.8], "power": 3,
       "angle_deg": 0.5, "shadow_resolution": 2048},
      {"type": "spot", "position": [0, 0, 5], "look_at": [0, 0, 1], "power": 1000, "spot_size_deg": 60,
       "spot_blend": 0.3, "size": 0.1},
      {"type": "point", "position": [1, 2, 3], "power": 100, "size": 0.05},
      {"type": "area", "position": [0, -3, 1], "direction": [0, 1, 0], "power": 500, "size": 0.5}
    ],
    "camera": {"type": "orthographic", "position": [0, -5, 1], "look_at": [0, 0, 1], "up": [0, 0, 1],
               "lens_mm": 85, "sensor_width_mm": 30, "sensor_height_mm": 20, "sensor_fit": "vertical",
               "ortho_scale": 2.5, "shift": [0.1, -0.2], "clip_start": 0.5, "clip_end": 50},
    "render": {"width": 640, "height": 480, "method": "exact", "ambient": 0.1, "background": [0.2, 0.3, 0.4],
               "oit": "sorted", "oit_clusters": 6, "camera_filter": 0.75},
    "settings": {"shadow_resolution": 512, "clusters": 3, "kernel_width": 1.25, "receiver_bias": 0.01,
                 "_why": "comment keys are skipped here too"}
  })");
  const hs::io::SceneFile file = hs::io::load_scene_file(scene_path);
  EXPECT_EQ(file.path, scene_path);
  const hs::Scene& scene = file.scene;

  ASSERT_EQ(scene.hair.size(), 1u);
  const hs::HairObject& hair = scene.hair[0];
  EXPECT_EQ(hair.name, "fringe");
  ASSERT_EQ(hair.strands.strand_count(), 2u);
  ASSERT_EQ(hair.strands.point_count(), 4u);
  expect_near(hair.strands.points[0], {0, 0, 1}, 1e-6f);  // Y-up -> Z-up, then +1 in z
  expect_near(hair.strands.points[1], {0, 0, 2}, 1e-6f);
  expect_near(hair.strands.points[3], {1, 0, 2}, 1e-6f);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_FLOAT_EQ(hair.strands.radius[i], 2e-4f);  // radius_scale is not baked in
    EXPECT_FLOAT_EQ(hair.strands.opacity[i], 0.5f);  // nor the material's opacity
  }
  EXPECT_TRUE(hair.strands.color.empty());
  EXPECT_EQ(hair.material.mode, hs::HairMaterial::Mode::Melanin);
  EXPECT_FLOAT_EQ(hair.material.melanin, 0.3f);
  EXPECT_FLOAT_EQ(hair.material.melanin_redness, 0.7f);
  expect_near(hair.material.tint, {1, 0.9f, 0.8f}, 1e-7f);
  EXPECT_FLOAT_EQ(hair.material.roughness, 0.25f);
  EXPECT_FLOAT_EQ(hair.material.radial_roughness, 0.4f);
  EXPECT_FLOAT_EQ(hair.material.opacity, 0.8f);
  EXPECT_FLOAT_EQ(hair.material.radius_scale, 1.5f);

  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& mesh = scene.meshes[0];
  EXPECT_EQ(mesh.name, "floor");
  expect_near(mesh.color, {0.1f, 0.2f, 0.3f}, 1e-7f);
  ASSERT_EQ(mesh.positions.size(), 4u);
  expect_near(mesh.positions[0], {0.5f, 0, 2}, 1e-6f);  // column-major: translation in 12, 13, 14
  expect_near(mesh.positions[2], {1.5f, 1, 2}, 1e-6f);
  ASSERT_EQ(mesh.normals.size(), 4u);
  expect_near(mesh.normals[1], {0, 0, 1}, 1e-6f);
  EXPECT_EQ(mesh.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));

  ASSERT_EQ(scene.lights.size(), 4u);
  const hs::SceneLight& sun = scene.lights[0];
  EXPECT_EQ(sun.name, "key");
  EXPECT_EQ(sun.view.type, hs::LightType::Sun);
  expect_near(sun.view.direction, {0, 0, -1}, 1e-7f);  // normalised
  EXPECT_EQ(sun.view.shadow_resolution, 2048);
  expect_near(sun.shading.color, {1, 0.9f, 0.8f}, 1e-7f);
  EXPECT_FLOAT_EQ(sun.shading.power, 3.0f);
  EXPECT_NEAR(sun.shading.angle, 0.5 * kPi / 180.0, 1e-7);
  const hs::SceneLight& spot = scene.lights[1];
  EXPECT_EQ(spot.name, "lights[1]");
  EXPECT_EQ(spot.view.type, hs::LightType::Spot);
  expect_near(spot.view.position, {0, 0, 5}, 0.0f);
  expect_near(spot.view.direction, {0, 0, -1}, 1e-7f);  // from look_at: the axis, the way light travels
  EXPECT_EQ(spot.view.shadow_resolution, 0);
  expect_near(spot.shading.color, {1, 1, 1}, 0.0f);
  EXPECT_FLOAT_EQ(spot.shading.power, 1000.0f);
  EXPECT_NEAR(spot.shading.spot_size, kPi / 3.0, 1e-6);  // full cone angle
  EXPECT_FLOAT_EQ(spot.shading.spot_blend, 0.3f);
  EXPECT_FLOAT_EQ(spot.shading.size, 0.1f);
  const hs::SceneLight& point = scene.lights[2];
  EXPECT_EQ(point.view.type, hs::LightType::Point);
  expect_near(point.view.position, {1, 2, 3}, 0.0f);
  EXPECT_FLOAT_EQ(point.shading.power, 100.0f);
  EXPECT_FLOAT_EQ(point.shading.size, 0.05f);
  const hs::SceneLight& area = scene.lights[3];
  EXPECT_EQ(area.view.type, hs::LightType::Area);
  expect_near(area.view.position, {0, -3, 1}, 0.0f);
  expect_near(area.view.direction, {0, 1, 0}, 0.0f);
  EXPECT_FLOAT_EQ(area.shading.power, 500.0f);
  EXPECT_FLOAT_EQ(area.shading.size, 0.5f);

  ASSERT_TRUE(scene.has_camera);
  const hs::Camera& camera = scene.camera;
  EXPECT_EQ(camera.type, hs::CameraType::Orthographic);
  expect_near(glm::vec3(camera.camera_to_world[0]), {1, 0, 0}, 1e-6f);   // right
  expect_near(glm::vec3(camera.camera_to_world[1]), {0, 0, 1}, 1e-6f);   // up
  expect_near(glm::vec3(camera.camera_to_world[2]), {0, -1, 0}, 1e-6f);  // backwards: -Z looks at +Y
  expect_near(glm::vec3(camera.camera_to_world[3]), {0, -5, 1}, 1e-6f);
  EXPECT_FLOAT_EQ(camera.camera_to_world[3][3], 1.0f);
  EXPECT_FLOAT_EQ(camera.lens_mm, 85.0f);
  EXPECT_FLOAT_EQ(camera.sensor_width_mm, 30.0f);
  EXPECT_FLOAT_EQ(camera.sensor_height_mm, 20.0f);
  EXPECT_EQ(camera.sensor_fit, hs::SensorFit::Vertical);
  EXPECT_FLOAT_EQ(camera.ortho_scale, 2.5f);
  EXPECT_FLOAT_EQ(camera.shift_x, 0.1f);
  EXPECT_FLOAT_EQ(camera.shift_y, -0.2f);
  EXPECT_FLOAT_EQ(camera.clip_start, 0.5f);
  EXPECT_FLOAT_EQ(camera.clip_end, 50.0f);

  EXPECT_EQ(file.render.width, 640);
  EXPECT_EQ(file.render.height, 480);
  EXPECT_EQ(file.render.method, "exact");
  EXPECT_FLOAT_EQ(file.render.ambient, 0.1f);
  expect_near(file.render.background, {0.2f, 0.3f, 0.4f}, 1e-7f);
  EXPECT_EQ(file.render.oit, "sorted");
  EXPECT_EQ(file.render.oit_clusters, 6);
  EXPECT_FLOAT_EQ(file.render.camera_filter, 0.75f);

  EXPECT_EQ(file.settings.shadow_resolution, 512);
  EXPECT_EQ(file.settings.clusters, 3);
  EXPECT_FLOAT_EQ(file.settings.kernel_width, 1.25f);
  EXPECT_FLOAT_EQ(file.settings.receiver_bias, 0.01f);
  EXPECT_EQ(file.settings.osm_slices, hs::Settings().osm_slices);  // untouched
}

TEST(SceneFile, EmptySceneIsValidWithDefaults) {
  const hs::io::SceneFile file = hs::io::parse_scene_json("{}", "", "empty.json");
  EXPECT_EQ(file.path, "empty.json");
  EXPECT_TRUE(file.scene.hair.empty());
  EXPECT_TRUE(file.scene.meshes.empty());
  EXPECT_TRUE(file.scene.lights.empty());
  EXPECT_FALSE(file.scene.has_camera);
  EXPECT_EQ(file.render.width, hs::RenderSettings().width);
  EXPECT_EQ(file.render.method, "dc");
  EXPECT_EQ(file.settings.shadow_resolution, hs::Settings().shadow_resolution);
}

TEST(SceneFile, DefaultsOfOptionalFields) {
  const std::filesystem::path dir = test_dir();
  write_cyhair(dir / "curl.hair", kTinyHairYUp, 2);
  write_text(dir / "head.obj", kTinyObj);
  const hs::io::SceneFile file = hs::io::parse_scene_json(R"({
    "hair": [{"file": "curl.hair", "material": {"color": [0.5, 0.25, 0.125]}}],
    "meshes": [{"file": "head.obj"}],
    "lights": [{"type": "sun", "power": 2}, {"type": "spot", "position": [0, 0, 3], "power": 10}],
    "camera": {"transform": [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 4, 1]}
  })",
                                                          dir.string(), "defaults.json");
  const hs::HairObject& hair = file.scene.hair.at(0);
  EXPECT_EQ(hair.name, "curl");  // the file's stem
  EXPECT_FLOAT_EQ(hair.strands.radius.at(0), 1e-4f);
  EXPECT_FLOAT_EQ(hair.strands.opacity.at(0), 1.0f);
  expect_near(hair.strands.points.at(1), {0, 0, 1}, 1e-7f);  // "up" defaults to y
  EXPECT_EQ(hair.material.mode, hs::HairMaterial::Mode::Color);
  expect_near(hair.material.color, {0.5f, 0.25f, 0.125f}, 0.0f);
  EXPECT_FLOAT_EQ(hair.material.roughness, hs::HairMaterial().roughness);
  const Mesh& mesh = file.scene.meshes.at(0);
  EXPECT_EQ(mesh.name, "head");
  expect_near(mesh.color, Mesh().color, 0.0f);
  expect_near(mesh.positions.at(2), {1, 0, 1}, 1e-7f);  // "up" defaults to y: (1, 1, 0) -> (1, 0, 1)
  expect_near(mesh.normals.at(0), {0, -1, 0}, 1e-7f);   // and (0, 0, 1) -> (0, -1, 0)
  const hs::SceneLight& sun = file.scene.lights.at(0);
  EXPECT_EQ(sun.name, "lights[0]");
  expect_near(sun.view.direction, {0, 0, -1}, 0.0f);
  EXPECT_FLOAT_EQ(sun.shading.angle, 0.0f);
  const hs::SceneLight& spot = file.scene.lights.at(1);
  expect_near(spot.view.direction, {0, 0, -1}, 0.0f);  // Blender's new light points straight down
  EXPECT_NEAR(spot.shading.spot_size, kPi / 4.0, 1e-6);
  EXPECT_FLOAT_EQ(spot.shading.spot_blend, 0.15f);
  ASSERT_TRUE(file.scene.has_camera);
  EXPECT_EQ(file.scene.camera.type, hs::CameraType::Perspective);
  expect_near(glm::vec3(file.scene.camera.camera_to_world[3]), {0, 0, 4}, 0.0f);
  EXPECT_FLOAT_EQ(file.scene.camera.lens_mm, 50.0f);
  EXPECT_EQ(file.scene.camera.sensor_fit, hs::SensorFit::Auto);
}

TEST(SceneFile, CameraLookAtPointsMinusZAtTheTarget) {
  const glm::vec3 eye(1.5f, -4.0f, 2.0f), target(-0.3f, 0.4f, 1.2f), up(0.2f, 0.1f, 1.0f);
  const std::string text =
      R"({"camera": {"position": [1.5, -4, 2], "look_at": [-0.3, 0.4, 1.2], "up": [0.2, 0.1, 1]}})";
  const hs::Camera camera = hs::io::parse_scene_json(text, "", "cam.json").scene.camera;
  const glm::mat4& m = camera.camera_to_world;
  const glm::vec3 x(m[0]), y(m[1]), z(m[2]);
  expect_near(glm::vec3(m[3]), eye, 1e-6f, "position");
  expect_near(-z, glm::normalize(target - eye), 1e-6f, "-Z looks at the target");
  // +Y is up projected onto the image plane: the unit vector closest to `up` that is normal to -Z.
  const glm::vec3 forward = glm::normalize(target - eye);
  expect_near(y, glm::normalize(up - glm::dot(up, forward) * forward), 1e-5f, "+Y closest to up");
  EXPECT_NEAR(glm::dot(x, y), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(x, z), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(x), 1.0f, 1e-6f);
  EXPECT_NEAR(glm::determinant(glm::mat3(m)), 1.0f, 1e-5f);  // a rotation, right-handed
  EXPECT_GT(glm::dot(glm::cross(forward, up), x), 0.0f);     // +X is to the right
  const glm::vec4 bottom = glm::vec4(m[0][3], m[1][3], m[2][3], m[3][3]);
  EXPECT_EQ(bottom, glm::vec4(0, 0, 0, 1));
  // The same camera as a matrix gives the same camera_to_world.
  std::ostringstream matrix;
  matrix << R"({"camera": {"transform": [)";
  for (int k = 0; k < 16; ++k) matrix << (k ? ", " : "") << double(m[k / 4][k % 4]);
  matrix << "]}}";
  const hs::Camera again = hs::io::parse_scene_json(matrix.str(), "", "cam2.json").scene.camera;
  for (int c = 0; c < 4; ++c) expect_near(glm::vec3(again.camera_to_world[c]), glm::vec3(m[c]), 1e-5f);
}

// Rotation about one axis by `degrees`, written out by hand so the test does not share code
// with the parser.
glm::mat4 rotation(int axis, double degrees) {
  const float c = float(std::cos(degrees * kPi / 180.0)), s = float(std::sin(degrees * kPi / 180.0));
  glm::mat4 r(1.0f);  // r[column][row]
  const int i = (axis + 1) % 3, j = (axis + 2) % 3;
  r[i][i] = c;
  r[j][i] = -s;
  r[i][j] = s;
  r[j][j] = c;
  return r;
}

std::vector<glm::vec3> hair_points(const std::filesystem::path& dir, const std::string& transform) {
  const std::string text = R"({"hair": [{"file": "h.hair", "up": "z", "transform": )" + transform + "}]}";
  return hs::io::parse_scene_json(text, dir.string(), "t.json").scene.hair.at(0).strands.points;
}

TEST(SceneFile, MatrixAndTrsTransformsAgree) {
  const std::filesystem::path dir = test_dir();
  const std::vector<glm::vec3> points = {{0, 0, 0}, {1, 0, 0},           {0, 1, 0},
                                         {0, 0, 1}, {0.3f, -0.7f, 1.1f}, {2, 3, 4}};
  write_cyhair(dir / "h.hair", points, 2);

  // Single rotations and the Euler order (X first, then Y, then Z about world axes).
  std::vector<glm::vec3> p = hair_points(dir, R"({"rotate_deg": [90, 0, 0]})");
  expect_near(p[2], {0, 0, 1}, 1e-6f, "Rx(90): +Y -> +Z");
  p = hair_points(dir, R"({"rotate_deg": [0, 90, 0]})");
  expect_near(p[3], {1, 0, 0}, 1e-6f, "Ry(90): +Z -> +X");
  p = hair_points(dir, R"({"rotate_deg": [0, 0, 90]})");
  expect_near(p[1], {0, 1, 0}, 1e-6f, "Rz(90): +X -> +Y");
  p = hair_points(dir, R"({"rotate_deg": [90, 0, 90]})");
  expect_near(p[1], {0, 1, 0}, 1e-6f, "XYZ order: X unchanged by Rx, then Rz takes it to +Y");
  expect_near(p[2], {0, 0, 1}, 1e-6f, "XYZ order: Rx takes +Y to +Z, Rz keeps it");
  // Scale first, then rotate, then translate.
  p = hair_points(dir, R"({"translate": [10, 0, 0], "rotate_deg": [0, 0, 90], "scale": 2})");
  expect_near(p[1], {10, 2, 0}, 1e-5f, "T * R * S");

  // A general TRS against the column-major matrix built independently: M = T * Rz * Ry * Rx * S.
  const glm::mat4 t = glm::mat4(glm::vec4(1, 0, 0, 0), glm::vec4(0, 1, 0, 0), glm::vec4(0, 0, 1, 0),
                                glm::vec4(0.1f, -0.2f, 0.3f, 1));
  const glm::mat4 s = glm::mat4(glm::vec4(2, 0, 0, 0), glm::vec4(0, 3, 0, 0), glm::vec4(0, 0, 0.5f, 0),
                                glm::vec4(0, 0, 0, 1));
  const glm::mat4 m = t * rotation(2, 60) * rotation(1, -45) * rotation(0, 30) * s;
  std::ostringstream matrix;
  matrix.precision(9);
  matrix << "[";
  for (int k = 0; k < 16; ++k) matrix << (k ? ", " : "") << m[k / 4][k % 4];  // element k = row k%4, col k/4
  matrix << "]";
  const std::vector<glm::vec3> from_trs = hair_points(
      dir, R"({"translate": [0.1, -0.2, 0.3], "rotate_deg": [30, -45, 60], "scale": [2, 3, 0.5]})");
  const std::vector<glm::vec3> from_matrix = hair_points(dir, matrix.str());
  ASSERT_EQ(from_trs.size(), points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    expect_near(from_trs[i], from_matrix[i], 1e-5f, "point " + std::to_string(i));
    expect_near(from_matrix[i], glm::vec3(m * glm::vec4(points[i], 1.0f)), 1e-5f,
                "point " + std::to_string(i));
  }

  // Radius follows the uniform part of the scale: cbrt(|det|).
  const auto radius = [&](const std::string& transform) {
    const std::string text =
        R"({"hair": [{"file": "h.hair", "radius": 1e-4, "transform": )" + transform + "}]}";
    return hs::io::parse_scene_json(text, dir.string(), "r.json").scene.hair.at(0).strands.radius.at(0);
  };
  EXPECT_FLOAT_EQ(radius(R"({"scale": 2})"), 2e-4f);
  EXPECT_FLOAT_EQ(radius(R"({"scale": [2, 3, 0.5], "rotate_deg": [10, 20, 30]})"),
                  float(1e-4 * std::cbrt(3.0)));
  EXPECT_FLOAT_EQ(radius(R"({"scale": [-1, 1, 1]})"), 1e-4f);
  EXPECT_FLOAT_EQ(radius(matrix.str()), float(1e-4 * std::cbrt(3.0)));
}

TEST(SceneFile, MeshTransformsNormalsAndKeepsWindingUnderMirrors) {
  const std::filesystem::path dir = test_dir();
  const glm::vec3 n0 = glm::normalize(glm::vec3(1, 0, 1));
  write_text(dir / "tri.obj", "v 0 0 0\nv 1 0 -1\nv 0 1 0\nvn 0.70710678 0 0.70710678\nf 1//1 2//1 3//1\n");
  const auto load = [&](const std::string& transform) {
    const std::string text =
        R"({"meshes": [{"file": "tri.obj", "up": "z", "transform": )" + transform + "}]}";
    return hs::io::parse_scene_json(text, dir.string(), "m.json").scene.meshes.at(0);
  };
  // Non-uniform scale: normals take the inverse transpose, so they stay normal to the surface.
  Mesh mesh = load(R"({"scale": [1, 1, 2]})");
  const glm::vec3 edge1 = mesh.positions[1] - mesh.positions[0],
                  edge2 = mesh.positions[2] - mesh.positions[0];
  EXPECT_NEAR(glm::dot(mesh.normals[0], edge1), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(mesh.normals[0], edge2), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(mesh.normals[0]), 1.0f, 1e-6f);
  EXPECT_GT(glm::dot(mesh.normals[0], n0), 0.0f);
  // A mirror: winding reverses so the geometric normal still agrees with the vertex normals.
  mesh = load(R"({"scale": [-1, 1, 1]})");
  expect_near(mesh.normals[0], {-n0.x, 0, n0.z}, 1e-6f);
  EXPECT_EQ(mesh.indices, (std::vector<uint32_t>{0, 2, 1}));
  const glm::vec3 geometric = glm::cross(mesh.positions[mesh.indices[1]] - mesh.positions[mesh.indices[0]],
                                         mesh.positions[mesh.indices[2]] - mesh.positions[mesh.indices[0]]);
  EXPECT_GT(glm::dot(geometric, mesh.normals[0]), 0.0f);
}

TEST(SceneFile, EverySettingNameIsAccepted) {
  std::string text = R"({"settings": {)";
  const hs::Settings defaults;
  bool first = true;
  for (const std::string& name : hs::param_names()) {
    text +=
        (first ? "" : ", ") + ("\"" + name + "\": ") + std::to_string(hs::get_param(defaults, name, false));
    first = false;
  }
  text += "}}";
  const hs::io::SceneFile file = hs::io::parse_scene_json(text, "", "s.json");
  for (const std::string& name : hs::param_names())
    EXPECT_EQ(hs::get_param(file.settings, name, false), hs::get_param(defaults, name, false)) << name;
}

TEST(SceneFile, MalformedJsonIsIoWithTheBytePosition) {
  const std::string message =
      error_message(Status::Io, [] { hs::io::parse_scene_json("{\"hair\": [}", "", "broken.json"); });
  EXPECT_EQ(message.rfind("broken.json: malformed JSON at byte 11", 0), 0u) << message;
  error_message(Status::Io, [] { hs::io::parse_scene_json("", "", "empty.json"); });
  error_message(Status::Io, [] { hs::io::parse_scene_json("{\"a\": 1e999}", "", "huge.json"); });
}

TEST(SceneFile, MissingSceneFileNamesThePath) {
  const std::string path = (test_dir() / "nope.json").string();
  const std::string message = error_message(Status::Io, [&] { hs::io::load_scene_file(path); });
  EXPECT_NE(message.find("cannot open '" + path + "'"), std::string::npos) << message;
}

TEST(SceneFile, BadFilesNameTheJsonPath) {
  const std::filesystem::path dir = test_dir();
  write_cyhair(dir / "h.hair", kTinyHairYUp, 2);
  write_text(dir / "m.obj", kTinyObj);
  write_text(dir / "broken.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n");
  const std::string sun = R"({"type": "sun", "power": 1)";
  const std::string spot = R"({"type": "spot", "position": [0, 0, 1], "power": 1)";
  const std::string cam = R"({"position": [0, -1, 0], "look_at": [0, 0, 0])";
  const std::string hair = R"({"file": "h.hair")";
  const Status kArg = Status::InvalidArgument;
  struct Case {
    std::string json;
    Status status;
    std::string expected;  // the JSON path (followed by ": ") or more of the message
  };
  const Case cases[] = {
      // lights
      {R"({"lights": [{"type": "sun", "power": "bright"}]})", kArg,
       R"(bad.json: lights[0].power: expected a number >= 0, got "bright")"},
      {R"({"lights": [)" + sun + R"(}, {"type": "point", "position": [0, 0, 1], "power": -1}]})", kArg,
       "lights[1].power: expected a number >= 0, got -1"},
      {R"({"lights": [{"type": "sun"}]})", kArg, "lights[0].power: required"},
      {R"({"lights": [{"power": 1}]})", kArg, "lights[0].type: required"},
      {R"({"lights": [{"type": "laser", "power": 1}]})", kArg,
       R"(lights[0].type: expected one of sun, point, spot, area, got "laser")"},
      {R"({"lights": [)" + sun + R"(, "direction": [0, 0, 0]}]})", kArg,
       "lights[0].direction: must be non-zero"},
      {R"({"lights": [)" + sun + R"(, "direction": [0, 0]}]})", kArg,
       "lights[0].direction: expected an array of 3"},
      {R"({"lights": [)" + spot + R"(, "spot_size_deg": 0}]})", kArg,
       "lights[0].spot_size_deg: expected a number in (0, 180]"},
      {R"({"lights": [)" + spot + R"(, "spot_size_deg": 181}]})", kArg, "lights[0].spot_size_deg: "},
      {R"({"lights": [)" + spot + R"(, "spot_blend": 1.5}]})", kArg,
       "lights[0].spot_blend: expected a number in [0, 1]"},
      {R"({"lights": [{"type": "point", "power": 1}]})", kArg,
       "lights[0].position: required for a point light"},
      {R"({"lights": [)" + sun + R"(, "spot_size_deg": 30}]})", kArg,
       "lights[0].spot_size_deg: does not apply to a sun light"},
      {R"({"lights": [{"type": "point", "position": [0, 0, 1], "power": 1, "direction": [0, 0, -1]}]})", kArg,
       "lights[0].direction: does not apply to a point light"},
      {R"({"lights": [)" + sun + R"(, "position": [0, 0, 1]}]})", kArg,
       "lights[0].position: a sun light has no position"},
      {R"({"lights": [)" + spot + R"(, "direction": [0, 0, -1], "look_at": [0, 0, 0]}]})", kArg,
       "lights[0].look_at: "},
      {R"({"lights": [)" + spot + R"(, "look_at": [0, 0, 1]}]})", kArg, "lights[0].look_at: equals"},
      {R"({"lights": [)" + sun + R"(, "color": [1, -1, 1]}]})", kArg,
       "lights[0].color[1]: expected a number >= 0"},
      {R"({"lights": [)" + sun + R"(, "color": "white"}]})", kArg,
       "lights[0].color: expected an array of 3 numbers"},
      {R"({"lights": [)" + sun + R"(, "powr": 2}]})", kArg, "lights[0].powr: unknown key"},
      {R"({"lights": [)" + sun + R"(, "shadow_resolution": 4}]})", kArg, "lights[0].shadow_resolution: "},
      {R"({"lights": [)" + sun + R"(, "shadow_resolution": 1024.5}]})", kArg,
       "lights[0].shadow_resolution: "},
      {R"({"lights": [)" + sun + R"(, "angle_deg": -1}]})", kArg, "lights[0].angle_deg: "},
      {R"({"lights": {"type": "sun"}})", kArg, "lights: expected an array"},
      // camera
      {R"({"camera": )" + cam + R"(, "sensor_fit": "diagonal"}})", kArg,
       R"(camera.sensor_fit: expected one of auto, horizontal, vertical, got "diagonal")"},
      {R"({"camera": )" + cam + R"(, "type": "fisheye"}})", kArg,
       "camera.type: expected one of perspective, orthographic"},
      {R"({"camera": )" + cam + R"(, "lens_mm": 0}})", kArg, "camera.lens_mm: expected a number > 0, got 0"},
      {R"({"camera": )" + cam + R"(, "sensor_width_mm": -36}})", kArg, "camera.sensor_width_mm: "},
      {R"({"camera": )" + cam + R"(, "sensor_height_mm": null}})", kArg, "camera.sensor_height_mm: "},
      {R"({"camera": )" + cam + R"(, "ortho_scale": 0}})", kArg, "camera.ortho_scale: "},
      {R"({"camera": )" + cam + R"(, "clip_start": 0}})", kArg, "camera.clip_start: expected a number > 0"},
      {R"({"camera": )" + cam + R"(, "clip_start": 10, "clip_end": 5}})", kArg,
       "camera.clip_start: must be less than clip_end"},
      {R"({"camera": )" + cam + R"(, "shift": [0]}})", kArg, "camera.shift: expected an array of 2 numbers"},
      {R"({"camera": )" + cam + R"(, "up": [0, 2, 0]}})", kArg,
       "camera.up: must be non-zero and not parallel"},
      {R"({"camera": {"position": [0, -1, 0]}})", kArg, "camera.look_at: required with \"position\""},
      {R"({"camera": {"lens_mm": 35}})", kArg, "camera: needs \"transform\""},
      {R"({"camera": {"transform": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0]}})", kArg,
       "camera.transform: expected 16 numbers"},
      {R"({"camera": {"transform": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], "look_at": [0, 0, 0]}})",
       kArg, "camera.look_at: give \"transform\""},
      {R"({"camera": {"transform": {"translate": [0, 0, 1], "rotate": [90, 0, 0]}}})", kArg,
       "camera.transform.rotate: unknown key"},
      {R"({"camera": )" + cam + R"(, "fov": 40}})", kArg, "camera.fov: unknown key"},
      // render
      {R"({"render": {"width": 0}})", kArg, "render.width: expected an integer in [1, 16384], got 0"},
      {R"({"render": {"height": 20000}})", kArg, "render.height: "},
      {R"({"render": {"width": 10.5}})", kArg, "render.width: "},
      {R"({"render": {"method": "magic"}})", kArg, "render.method: unknown shadow method 'magic'"},
      {R"({"render": {"method": 3}})", kArg, "render.method: expected a string"},
      {R"({"render": {"ambient": -0.1}})", kArg, "render.ambient: "},
      {R"({"render": {"background": [0, 0, "black"]}})", kArg, "render.background[2]: "},
      {R"({"render": {"oit": "weighted"}})", kArg, "render.oit: expected one of clustered, sorted"},
      // settings
      {R"({"settings": {"clusters": 99}})", kArg, "settings.clusters: clusters must be in [1, 8]"},
      {R"({"settings": {"clusters": 2.5}})", kArg, "settings.clusters: parameter 'clusters' is an integer"},
      {R"({"settings": {"clustres": 2}})", kArg, "settings.clustres: unknown parameter 'clustres'"},
      {R"({"settings": {"clusters": "4"}})", kArg, R"(settings.clusters: expected a number, got "4")"},
      {R"({"settings": [1]})", kArg, "settings: expected an object"},
      // hair
      {R"({"hair": [{"radius": 1e-4}]})", kArg, "hair[0].file: required"},
      {R"({"hair": [{"file": "absent.tfx"}]})", Status::Io, "hair[0].file: cannot open '"},
      {R"({"hair": [{"file": "h.abc"}]})", kArg, "hair[0].file: '"},
      {R"({"hair": [)" + hair + R"(, "up": "x"}]})", kArg, R"(hair[0].up: expected one of y, z, got "x")"},
      {R"({"hair": [)" + hair + R"(, "radius": 0}]})", kArg, "hair[0].radius: expected a number > 0"},
      {R"({"hair": [)" + hair + R"(, "opacity": 2}]})", kArg, "hair[0].opacity: "},
      {R"({"hair": [)" + hair + R"(, "material": {"color": [1, 1, 1], "melanin": 0.5}}]})", kArg,
       "hair[0].material: give either"},
      {R"({"hair": [)" + hair + R"(, "material": {"melanin": 2}}]})", kArg, "hair[0].material.melanin: "},
      {R"({"hair": [)" + hair + R"(, "material": {"tint": [1, 1, 1]}}]})", kArg,
       "hair[0].material.tint: only applies with \"melanin\""},
      {R"({"hair": [)" + hair + R"(, "material": {"radius_scale": 0}}]})", kArg,
       "hair[0].material.radius_scale: "},
      {R"({"hair": [)" + hair + R"(, "material": {"colour": [1, 1, 1]}}]})", kArg,
       "hair[0].material.colour: unknown key"},
      {R"({"hair": [)" + hair + R"(, "transform": {"scale": 0}}]})", kArg,
       "hair[0].transform: the transform is singular"},
      {R"({"hair": [)" + hair + R"(, "transform": {"rotate_deg": 90}}]})", kArg,
       "hair[0].transform.rotate_deg: "},
      {R"({"hair": [)" + hair + R"(, "transform": {"scale": [1, 1, "2"]}}]})", kArg,
       "hair[0].transform.scale[2]: "},
      // Row-major by mistake: the translation lands in the bottom row.
      {R"({"hair": [)" + hair + R"(, "transform": [1, 0, 0, 5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}]})", kArg,
       "hair[0].transform: elements 3, 7, 11, 15 (the bottom row) must be 0, 0, 0, 1"},
      {R"({"hair": [)" + hair + R"(, "transform": "identity"}]})", kArg,
       "hair[0].transform: expected 16 numbers"},
      {R"({"hair": [)" + hair + R"(}, {"file": 7}]})", kArg, "hair[1].file: expected a string, got 7"},
      {R"({"hair": {}})", kArg, "hair: expected an array"},
      // meshes
      {R"({"meshes": [{"file": "absent.obj"}]})", Status::Io, "meshes[0].file: cannot open '"},
      {R"({"meshes": [{"file": "broken.obj"}]})", Status::Io, "meshes[0].file: "},
      {R"({"meshes": [{"file": "m.obj", "color": [-1, 0, 0]}]})", kArg, "meshes[0].color[0]: "},
      {R"({"meshes": [{"file": "m.obj", "material": {}}]})", kArg, "meshes[0].material: unknown key"},
      // duplicate keys (nlohmann would keep the last one silently)
      {R"({"lights": [{"type": "sun", "power": 1, "power": 2}]})", kArg, "lights[0].power: duplicate key"},
      {R"({"lights": [{"type": "sun", "power": 1}, {"a": [1, [2]], "b": {"c": 1}, "type": 1, "type": 0}]})",
       kArg, "lights[1].type: duplicate key"},
      {R"({"camera": {"shift": [0, 0], "shift": [1, 1]}})", kArg, "camera.shift: duplicate key"},
      {R"({"render": {}, "render": {}})", kArg, "bad.json: render: duplicate key"},
      // top level
      {R"({"lighst": []})", kArg, "bad.json: lighst: unknown key"},
      {R"([])", kArg, "bad.json: top level: expected an object"},
  };
  ASSERT_GE(std::size(cases), 20u);
  for (const Case& c : cases) {
    const std::string message =
        error_message(c.status, [&] { hs::io::parse_scene_json(c.json, dir.string(), "bad.json"); });
    EXPECT_NE(message.find(c.expected), std::string::npos) << c.json << "\n  message: " << message;
    EXPECT_EQ(message.rfind("bad.json: ", 0), 0u) << message;
  }
  // A mesh loader error keeps the OBJ's own line number behind the JSON path.
  const std::string message = error_message(Status::Io, [&] {
    hs::io::parse_scene_json(R"({"meshes": [{"file": "broken.obj"}]})", dir.string(), "bad.json");
  });
  EXPECT_NE(message.find("broken.obj:3: vertex index 3"), std::string::npos) << message;
}

}  // namespace
