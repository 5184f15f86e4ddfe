// What a context holds between calls: the hair, meshes, lights and camera handed over through the
// API or read from a scene file. Conventions are Blender's: Z-up world, metres, a camera looking
// down its local -Z with +Y up, light power in Blender's units.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "core/light_view.h"
#include "core/strands.h"

namespace hs {

// Hair colour, as Cycles' Principled Hair BSDF parameterises it: a direct RGB colour, or melanin
// concentrations converted to an absorption coefficient (see render/hair_color.h).
struct HairMaterial {
  enum class Mode { Color, Melanin } mode = Mode::Color;
  glm::vec3 color{0.6f, 0.4f, 0.25f};  // linear RGB (Mode::Color)
  float melanin = 0.8f;                // [0, 1] (Mode::Melanin)
  float melanin_redness = 1.0f;        // [0, 1]
  glm::vec3 tint{1.0f};                // multiplies the melanin colour
  float roughness = 0.3f;              // longitudinal roughness (specular lobe width), [0, 1]
  float radial_roughness = 0.3f;       // Cycles' beta_N, used by the colour conversion, [0, 1]
  float opacity = 1.0f;                // multiplies the strands' own opacity, [0, 1]
  float radius_scale = 1.0f;           // multiplies the strands' radius, > 0
};

struct HairObject {
  Strands strands;                     // world space (transform applied)
  HairMaterial material;
  std::string name;
  bool visible_camera = true;          // drawn in the camera view (Cycles' ray visibility)
  bool casts_shadow = true;            // a caster in the light views
};

struct Mesh {
  std::vector<glm::vec3> positions;    // world space
  std::vector<glm::vec3> normals;      // per vertex, world space; empty = flat shading
  std::vector<uint32_t> indices;       // 3 per triangle
  glm::vec3 color{0.8f};               // linear base colour
  std::string name;
  bool visible_camera = true;
  bool casts_shadow = true;
};

// Extended light fields used by shading (the shadow view only needs Light).
struct LightShading {
  glm::vec3 color{1.0f};               // linear RGB
  float power = 1.0f;                  // W (point, spot, area) or W/m^2 "strength" (sun)
  float spot_size = 0.785398f;         // full cone angle, radians (spot)
  float spot_blend = 0.15f;            // [0, 1] (spot)
  float angle = 0.0f;                  // sun angular diameter, radians
  float size = 0.0f;                   // point/spot soft radius or area light side, metres
};

struct SceneLight {
  Light view;                          // type, position, direction, shadow resolution
  LightShading shading;
  std::string name;
};

enum class CameraType { Perspective, Orthographic };
enum class SensorFit { Auto, Horizontal, Vertical };

// Blender's camera model, so renders can frame exactly as Cycles does.
struct Camera {
  CameraType type = CameraType::Perspective;
  glm::mat4 camera_to_world{1.0f};     // camera looks down local -Z, +Y up (Blender)
  float lens_mm = 50.0f;               // focal length (perspective)
  float sensor_width_mm = 36.0f;
  float sensor_height_mm = 24.0f;
  SensorFit sensor_fit = SensorFit::Auto;
  float ortho_scale = 7.3142f;         // view width (or height, by sensor fit) in metres (ortho)
  float shift_x = 0.0f, shift_y = 0.0f;  // in units of the larger image dimension (Blender)
  float clip_start = 0.1f, clip_end = 100.0f;
};

struct RenderSettings {
  int width = 1280, height = 720;
  std::string method = "dc";
  float ambient = 0.05f;               // ambient term, as a fraction of the lit colour
  glm::vec3 background{0.0f};          // linear RGB behind everything (alpha 0 there)
  std::string oit = "clustered";       // camera-view blending: "clustered" (eye-space density
                                       // clustering, the paper's suggestion) or "sorted" (reference)
  int oit_clusters = 4;                // K of the eye-space clustering (ranges: core/params.cpp)
  float camera_filter = 0.5f;          // Gaussian sigma of the strand prefilter in pixels
};

struct Scene {
  std::vector<HairObject> hair;
  std::vector<Mesh> meshes;
  std::vector<SceneLight> lights;
  Camera camera;
  bool has_camera = false;

  // The shadow casters (objects with casts_shadow).
  std::vector<const Strands*> hair_pointers() const {
    std::vector<const Strands*> out;
    for (const HairObject& h : hair)
      if (h.casts_shadow) out.push_back(&h.strands);
    return out;
  }
  std::vector<const Mesh*> mesh_pointers() const {
    std::vector<const Mesh*> out;
    for (const Mesh& m : meshes)
      if (m.casts_shadow) out.push_back(&m);
    return out;
  }
};

}  // namespace hs
