#include "io/scene_file.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <memory>
#include <set>
#include <system_error>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/ingest.h"
#include "core/params.h"
#include "io/hair_files.h"
#include "io/input_file.h"
#include "io/obj_loader.h"
#include "shadow/method.h"

namespace hs::io {
namespace {

using json = nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegrees = 3.14159265358979323846 / 180.0;
constexpr uint64_t kMaxSceneFileBytes = uint64_t(256) << 20;  // far beyond any hand-written scene

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// An accepted interval; it also words the "expected ..." part of messages.
struct Range {
  double lo = -kInf, hi = kInf;
  bool lo_open = false, hi_open = false;

  bool contains(double v) const { return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi); }
  std::string text() const {
    if (std::isinf(lo) && std::isinf(hi)) return "a finite number";
    if (std::isinf(hi)) return std::string("a number ") + (lo_open ? "> " : ">= ") + number_text(lo);
    if (std::isinf(lo)) return std::string("a number ") + (hi_open ? "< " : "<= ") + number_text(hi);
    return "a number in " + std::string(lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) +
           (hi_open ? ")" : "]");
  }
};

constexpr Range kFinite{};
constexpr Range kNonNegative{0.0, kInf, false, false};
constexpr Range kPositive{0.0, kInf, true, false};
constexpr Range kUnit{0.0, 1.0, false, false};

// The value as it appears in the file, shortened, for "got ..." in messages.
std::string shown(const json& value) {
  std::string text = value.dump();
  if (text.size() > 40) {
    size_t cut = 37;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // whole UTF-8 only
    text = text.substr(0, cut) + "...";
  }
  return text;
}

std::string key_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

std::string index_path(const std::string& parent, size_t i) { return parent + "[" + std::to_string(i) + "]"; }

bool is_comment(const std::string& key) { return !key.empty() && key[0] == '_'; }

class SceneParser {
 public:
  SceneParser(const std::string& name, const std::string& base_dir) : name_(name), base_dir_(base_dir) {}

  SceneFile parse(const json& root) {
    SceneFile out;
    out.path = name_;
    expect_object(root, "");
    check_keys(root, "", {"hair", "meshes", "lights", "camera", "render", "settings"});
    // The cheap sections first, so that a typo there is reported before any geometry is loaded.
    if (const json* settings = find(root, "settings")) out.settings = shadow_settings(*settings, "settings");
    if (const json* render = find(root, "render")) out.render = render_settings(*render, "render");
    if (const json* camera = find(root, "camera")) {
      out.scene.camera = this->camera(*camera, "camera");
      out.scene.has_camera = true;
    }
    if (const json* lights = find(root, "lights")) {
      expect_array(*lights, "lights");
      for (size_t i = 0; i < lights->size(); ++i)
        out.scene.lights.push_back(light((*lights)[i], index_path("lights", i)));
    }
    const json* hair = find(root, "hair");
    const json* meshes = find(root, "meshes");
    if (hair) expect_array(*hair, "hair");
    if (meshes) expect_array(*meshes, "meshes");
    if (meshes)
      for (size_t i = 0; i < meshes->size(); ++i)
        out.scene.meshes.push_back(mesh((*meshes)[i], index_path("meshes", i)));
    if (hair)
      for (size_t i = 0; i < hair->size(); ++i)
        out.scene.hair.push_back(hair_object((*hair)[i], index_path("hair", i)));
    return out;
  }

 private:
  // ------------------------------------------------------------------------------------------
  // Messages and basic values

  [[noreturn]] void error(const std::string& path, const std::string& what,
                          Status status = Status::InvalidArgument) const {
    std::string message = name_.empty() ? std::string() : name_ + ": ";
    message += (path.empty() ? std::string("top level") : path) + ": " + what;
    fail(status, message);
  }

  // Re-raises a loader's or set_param's error with its JSON path in front, keeping the status.
  template <class Fn>
  auto prefixed(const std::string& path, const Fn& fn) const -> decltype(fn()) {
    try {
      return fn();
    } catch (const Error& e) {
      error(path, e.what(), e.status());
    }
  }

  void expect_object(const json& v, const std::string& path) const {
    if (!v.is_object()) error(path, "expected an object, got " + shown(v));
  }

  void expect_array(const json& v, const std::string& path) const {
    if (!v.is_array()) error(path, "expected an array, got " + shown(v));
  }

  void check_keys(const json& object, const std::string& path,
                  std::initializer_list<const char*> allowed) const {
    for (const auto& item : object.items()) {
      if (is_comment(item.key())) continue;
      bool known = false;
      for (const char* k : allowed) known = known || item.key() == k;
      if (known) continue;
      std::string valid;
      for (const char* k : allowed) valid += std::string(valid.empty() ? "" : ", ") + k;
      error(key_path(path, item.key()), "unknown key (valid here: " + valid + ")");
    }
  }

  static const json* find(const json& object, const char* key) {
    const auto it = object.find(key);
    return it == object.end() ? nullptr : &*it;
  }

  const json& require(const json& object, const std::string& path, const char* key,
                      const std::string& why) const {
    const json* v = find(object, key);
    if (!v) error(key_path(path, key), "required" + why);
    return *v;
  }

  double real(const json& v, const std::string& path, const Range& range) const {
    if (!v.is_number()) error(path, "expected " + range.text() + ", got " + shown(v));
    const double d = v.get<double>();
    if (!std::isfinite(float(d)) || !range.contains(d))
      error(path, "expected " + range.text() + ", got " + shown(v));
    return d;
  }

  float real_or(const json& object, const std::string& path, const char* key, const Range& range,
                float fallback) const {
    const json* v = find(object, key);
    return v ? float(real(*v, key_path(path, key), range)) : fallback;
  }

  int integer(const json& v, const std::string& path, int lo, int hi,
              const std::string& expected = "") const {
    const std::string what = expected.empty()
                                 ? "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]"
                                 : expected;
    if (!v.is_number()) error(path, "expected " + what + ", got " + shown(v));
    const double d = v.get<double>();
    if (!(d == std::floor(d) && d >= lo && d <= hi)) error(path, "expected " + what + ", got " + shown(v));
    return int(d);
  }

  static Range table_range(const ParamInfo& p) { return Range{p.min, p.max, !p.min_inclusive, !p.max_inclusive}; }

  // An integer parameter of the table (whose integer ranges are closed).
  int table_integer(const json& v, const std::string& path, const ParamInfo& p) const {
    return integer(v, path, int(p.min), int(p.max));
  }

  std::string string(const json& v, const std::string& path) const {
    if (!v.is_string()) error(path, "expected a string, got " + shown(v));
    return v.get<std::string>();
  }

  // Returns the index of the value in `names`.
  size_t choice(const json& v, const std::string& path, std::initializer_list<const char*> names) const {
    std::string valid;
    for (const char* n : names) valid += std::string(valid.empty() ? "" : ", ") + n;
    if (v.is_string()) {
      size_t i = 0;
      for (const char* n : names) {
        if (v.get<std::string>() == n) return i;
        ++i;
      }
    }
    error(path, "expected one of " + valid + ", got " + shown(v));
  }

  template <int N>
  glm::vec<N, double> vector(const json& v, const std::string& path, const Range& range) const {
    if (!v.is_array() || v.size() != N)
      error(path, "expected an array of " + std::to_string(N) + " numbers, got " + shown(v));
    glm::vec<N, double> out;
    for (int i = 0; i < N; ++i) out[i] = real(v[size_t(i)], index_path(path, size_t(i)), range);
    return out;
  }

  glm::dvec3 vec3(const json& v, const std::string& path, const Range& range = kFinite) const {
    return vector<3>(v, path, range);
  }

  glm::vec3 color_or(const json& object, const std::string& path, const char* key,
                     const glm::vec3& fallback) const {
    const json* v = find(object, key);
    return v ? glm::vec3(vec3(*v, key_path(path, key), kNonNegative)) : fallback;
  }

  glm::vec3 direction(const json& v, const std::string& path) const {
    const glm::dvec3 d = vec3(v, path);
    const double length = glm::length(d);
    if (!(length > 0.0)) error(path, "must be non-zero, got " + shown(v));
    return glm::vec3(d / length);
  }

  io::UpAxis up_axis(const json& object, const std::string& path) const {
    const json* v = find(object, "up");
    if (!v) return UpAxis::Y;
    return choice(*v, key_path(path, "up"), {"y", "z"}) == 0 ? UpAxis::Y : UpAxis::Z;
  }

  std::string resolve(const std::string& file) const {
    const std::filesystem::path p(file);
    if (p.is_absolute() || base_dir_.empty()) return file;
    return (std::filesystem::path(base_dir_) / p).string();
  }

  // ------------------------------------------------------------------------------------------
  // Transforms

  glm::dmat4 transform(const json& v, const std::string& path) const {
    glm::dmat4 m(1.0);
    if (v.is_array()) {
      if (v.size() != 16) error(path, "expected 16 numbers (column-major 4x4), got " + shown(v));
      for (size_t k = 0; k < 16; ++k) m[int(k / 4)][int(k % 4)] = real(v[k], index_path(path, k), kFinite);
      const double tolerance = 1e-6;
      if (std::fabs(m[0][3]) > tolerance || std::fabs(m[1][3]) > tolerance ||
          std::fabs(m[2][3]) > tolerance || std::fabs(m[3][3] - 1.0) > tolerance)
        error(path,
              "elements 3, 7, 11, 15 (the bottom row) must be 0, 0, 0, 1: the matrix is column-major, "
              "translation in elements 12, 13, 14 (was it written row-major?)");
    } else if (v.is_object()) {
      check_keys(v, path, {"translate", "rotate_deg", "scale"});
      glm::dvec3 translate(0.0), rotate(0.0), scale(1.0);
      if (const json* t = find(v, "translate")) translate = vec3(*t, key_path(path, "translate"));
      if (const json* r = find(v, "rotate_deg")) rotate = vec3(*r, key_path(path, "rotate_deg")) * kDegrees;
      if (const json* s = find(v, "scale")) {
        const std::string spath = key_path(path, "scale");
        if (s->is_array()) {
          scale = vec3(*s, spath);
        } else if (s->is_number()) {
          scale = glm::dvec3(real(*s, spath, kFinite));
        } else {
          error(spath, "expected a number or an array of 3 numbers, got " + shown(*s));
        }
      }
      // Blender's XYZ Euler: X first, then Y, then Z about the world axes, so R = Rz * Ry * Rx.
      m = glm::translate(glm::dmat4(1.0), translate);
      m = glm::rotate(m, rotate.z, glm::dvec3(0, 0, 1));
      m = glm::rotate(m, rotate.y, glm::dvec3(0, 1, 0));
      m = glm::rotate(m, rotate.x, glm::dvec3(1, 0, 0));
      m = glm::scale(m, scale);
    } else {
      error(path, "expected 16 numbers (column-major) or {\"translate\", \"rotate_deg\", \"scale\"}, got " +
                      shown(v));
    }
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(float(m[c][r]))) error(path, "the transform overflows float");
    if (!(std::fabs(glm::determinant(glm::dmat3(m))) > 0.0))
      error(path, "the transform is singular (determinant 0)");
    return m;
  }

  // ------------------------------------------------------------------------------------------
  // Sections

  HairMaterial material(const json& v, const std::string& path) const {
    expect_object(v, path);
    check_keys(v, path,
               {"color", "melanin", "melanin_redness", "tint", "roughness", "radial_roughness", "opacity",
                "radius_scale"});
    HairMaterial m;
    const json* color = find(v, "color");
    const json* melanin = find(v, "melanin");
    if (color && melanin) error(path, "give either \"color\" or \"melanin\", not both");
    if (!melanin)
      for (const char* key : {"melanin_redness", "tint"})
        if (find(v, key)) error(key_path(path, key), "only applies with \"melanin\"");
    if (color) {
      m.mode = HairMaterial::Mode::Color;
      m.color = glm::vec3(vec3(*color, key_path(path, "color"), kNonNegative));
    }
    if (melanin) {
      m.mode = HairMaterial::Mode::Melanin;
      m.melanin = float(real(*melanin, key_path(path, "melanin"), kUnit));
      m.melanin_redness = real_or(v, path, "melanin_redness", kUnit, m.melanin_redness);
      m.tint = color_or(v, path, "tint", m.tint);
    }
    m.roughness = real_or(v, path, "roughness", kUnit, m.roughness);
    m.radial_roughness = real_or(v, path, "radial_roughness", kUnit, m.radial_roughness);
    m.opacity = real_or(v, path, "opacity", kUnit, m.opacity);
    m.radius_scale = real_or(v, path, "radius_scale", kPositive, m.radius_scale);
    return m;
  }

  HairObject hair_object(const json& v, const std::string& path) const {
    expect_object(v, path);
    check_keys(v, path, {"file", "up", "name", "transform", "radius", "opacity", "material"});
    // Every field is checked before the file is read, so a typo costs no loading time.
    const std::string file =
        string(require(v, path, "file", " (a .tfx or .hair file)"), key_path(path, "file"));
    HairLoadOptions options;
    options.up = up_axis(v, path);
    options.default_radius = real_or(v, path, "radius", kPositive, 1e-4f);
    options.default_opacity = real_or(v, path, "opacity", kUnit, 1.0f);
    const json* t = find(v, "transform");
    const glm::dmat4 m = t ? transform(*t, key_path(path, "transform")) : glm::dmat4(1.0);
    HairObject hair;
    if (const json* material = find(v, "material"))
      hair.material = this->material(*material, key_path(path, "material"));
    const json* name = find(v, "name");
    hair.name = name ? string(*name, key_path(path, "name")) : std::filesystem::path(file).stem().string();

    hair.strands = prefixed(key_path(path, "file"), [&] { return load_hair_file(resolve(file), options); });
    if (t) prefixed(key_path(path, "transform"), [&] { transform_hair(hair.strands, m); });  // core/ingest.h
    return hair;
  }

  Mesh mesh(const json& v, const std::string& path) const {
    expect_object(v, path);
    check_keys(v, path, {"file", "up", "transform", "color", "name"});
    const std::string file = string(require(v, path, "file", " (an .obj file)"), key_path(path, "file"));
    const UpAxis up = up_axis(v, path);
    const json* t = find(v, "transform");
    const glm::dmat4 m = t ? transform(*t, key_path(path, "transform")) : glm::dmat4(1.0);
    const glm::vec3 color = color_or(v, path, "color", Mesh().color);
    const json* name = find(v, "name");
    const std::string mesh_name = name ? string(*name, key_path(path, "name")) : std::string();

    Mesh mesh = prefixed(key_path(path, "file"), [&] { return load_obj(resolve(file), up); });
    mesh.color = color;
    if (name) mesh.name = mesh_name;
    if (t) prefixed(key_path(path, "transform"), [&] { transform_mesh(mesh, m); });  // core/ingest.h
    return mesh;
  }

  SceneLight light(const json& v, const std::string& path) const {
    expect_object(v, path);
    // Keys are checked in two steps: unknown anywhere, then not applicable to this type.
    check_keys(v, path,
               {"type", "name", "direction", "look_at", "position", "color", "power", "spot_size_deg",
                "spot_blend", "angle_deg", "size", "shadow_resolution"});
    static const char* const kTypeNames[] = {"sun", "point", "spot", "area"};
    const size_t type_index = choice(require(v, path, "type", " (one of sun, point, spot, area)"),
                                     key_path(path, "type"), {"sun", "point", "spot", "area"});
    const LightType type = LightType(type_index);
    const std::string type_name = kTypeNames[type_index];
    const auto applies = [&](const char* key, bool ok) {
      if (!ok && find(v, key)) error(key_path(path, key), "does not apply to a " + type_name + " light");
    };
    const bool sun = type == LightType::Sun, point = type == LightType::Point, spot = type == LightType::Spot;
    applies("direction", !point);
    applies("look_at", !point);
    applies("spot_size_deg", spot);
    applies("spot_blend", spot);
    applies("angle_deg", sun);
    applies("size", !sun);

    SceneLight light;
    light.view.type = type;
    const json* name = find(v, "name");
    light.name = name ? string(*name, key_path(path, "name")) : path;

    const json* position = find(v, "position");
    const json* look_at = find(v, "look_at");
    const json* direction = find(v, "direction");
    if (sun && position && !look_at)
      error(key_path(path, "position"),
            "a sun light has no position (give \"direction\", or \"position\" with \"look_at\")");
    if (!sun && !position) error(key_path(path, "position"), "required for a " + type_name + " light");
    if (position) light.view.position = glm::vec3(vec3(*position, key_path(path, "position")));
    if (direction && look_at) error(key_path(path, "look_at"), "give \"direction\" or \"look_at\", not both");
    if (direction) light.view.direction = this->direction(*direction, key_path(path, "direction"));
    if (look_at) {
      if (!position) error(key_path(path, "look_at"), "needs \"position\"");
      const glm::dvec3 to = vec3(*look_at, key_path(path, "look_at")) - glm::dvec3(light.view.position);
      const double length = glm::length(to);
      if (!(length > 0.0)) error(key_path(path, "look_at"), "equals \"position\"");
      light.view.direction = glm::vec3(to / length);
    }
    if (const json* res = find(v, "shadow_resolution")) {
      const std::string rpath = key_path(path, "shadow_resolution");
      const ParamInfo& p = settings_param("shadow_resolution");
      const std::string expected = "0 (the default) or an integer in " + p.range_text();
      light.view.shadow_resolution = integer(*res, rpath, 0, int(p.max), expected);
      if (light.view.shadow_resolution != 0 && !p.contains(light.view.shadow_resolution))
        error(rpath, "expected " + expected + ", got " + shown(*res));
    }

    LightShading& s = light.shading;
    s.color = color_or(v, path, "color", s.color);
    s.power = float(real(require(v, path, "power", sun ? " (strength, W/m^2)" : " (W)"),
                         key_path(path, "power"), kNonNegative));
    s.spot_size = float(real_or(v, path, "spot_size_deg", Range{0.0, 180.0, true, false}, 45.0f) * kDegrees);
    s.spot_blend = real_or(v, path, "spot_blend", kUnit, s.spot_blend);
    s.angle = float(real_or(v, path, "angle_deg", Range{0.0, 180.0, false, false}, 0.0f) * kDegrees);
    s.size = real_or(v, path, "size", kNonNegative, s.size);
    return light;
  }

  Camera camera(const json& v, const std::string& path) const {
    expect_object(v, path);
    check_keys(v, path,
               {"type", "position", "look_at", "up", "transform", "lens_mm", "sensor_width_mm",
                "sensor_height_mm", "sensor_fit", "ortho_scale", "shift", "clip_start", "clip_end"});
    Camera c;
    if (const json* type = find(v, "type"))
      c.type = choice(*type, key_path(path, "type"), {"perspective", "orthographic"}) == 0
                   ? CameraType::Perspective
                   : CameraType::Orthographic;
    const json* transform = find(v, "transform");
    const json* position = find(v, "position");
    const json* look_at = find(v, "look_at");
    const json* up = find(v, "up");
    if (transform) {
      for (const char* key : {"position", "look_at", "up"})
        if (find(v, key))
          error(key_path(path, key), "give \"transform\" or \"position\"/\"look_at\", not both");
      c.camera_to_world = glm::mat4(this->transform(*transform, key_path(path, "transform")));
    } else {
      if (!position && !look_at) error(path, "needs \"transform\", or \"position\" and \"look_at\"");
      if (!position) error(key_path(path, "position"), "required with \"look_at\"");
      if (!look_at) error(key_path(path, "look_at"), "required with \"position\"");
      const glm::dvec3 eye = vec3(*position, key_path(path, "position"));
      const glm::dvec3 target = vec3(*look_at, key_path(path, "look_at"));
      const glm::dvec3 up_hint = up ? vec3(*up, key_path(path, "up")) : glm::dvec3(0, 0, 1);
      const glm::dvec3 to = target - eye;
      if (!(glm::length(to) > 0.0)) error(key_path(path, "look_at"), "equals \"position\"");
      const glm::dvec3 forward = glm::normalize(to);
      const glm::dvec3 side = glm::cross(forward, up_hint);
      if (!(glm::length(side) > 1e-9 * glm::length(up_hint)) || !(glm::length(up_hint) > 0.0))
        error(key_path(path, "up"), "must be non-zero and not parallel to the view direction");
      // Blender's camera looks down local -Z with +Y up: X = right, Y = true up, Z = backwards.
      const glm::dvec3 x = glm::normalize(side);
      const glm::dvec3 y = glm::cross(x, forward);
      glm::dmat4 m(1.0);
      m[0] = glm::dvec4(x, 0.0);
      m[1] = glm::dvec4(y, 0.0);
      m[2] = glm::dvec4(-forward, 0.0);
      m[3] = glm::dvec4(eye, 1.0);
      c.camera_to_world = glm::mat4(m);
    }
    c.lens_mm = real_or(v, path, "lens_mm", kPositive, c.lens_mm);
    c.sensor_width_mm = real_or(v, path, "sensor_width_mm", kPositive, c.sensor_width_mm);
    c.sensor_height_mm = real_or(v, path, "sensor_height_mm", kPositive, c.sensor_height_mm);
    if (const json* fit = find(v, "sensor_fit")) {
      static constexpr SensorFit kFits[] = {SensorFit::Auto, SensorFit::Horizontal, SensorFit::Vertical};
      c.sensor_fit = kFits[choice(*fit, key_path(path, "sensor_fit"), {"auto", "horizontal", "vertical"})];
    }
    c.ortho_scale = real_or(v, path, "ortho_scale", kPositive, c.ortho_scale);
    if (const json* shift = find(v, "shift")) {
      const glm::dvec2 s = vector<2>(*shift, key_path(path, "shift"), kFinite);
      c.shift_x = float(s.x);
      c.shift_y = float(s.y);
    }
    c.clip_start = real_or(v, path, "clip_start", kPositive, c.clip_start);
    c.clip_end = real_or(v, path, "clip_end", kPositive, c.clip_end);
    if (!(c.clip_start < c.clip_end))
      error(key_path(path, "clip_start"), "must be less than clip_end (" + number_text(c.clip_start) +
                                              " >= " + number_text(c.clip_end) + ")");
    return c;
  }

  RenderSettings render_settings(const json& v, const std::string& path) const {
    expect_object(v, path);
    check_keys(
        v, path,
        {"width", "height", "method", "ambient", "background", "oit", "oit_clusters", "camera_filter"});
    RenderSettings r;
    // Ranges from core/params.cpp's render table, as the renderer checks them.
    if (const json* w = find(v, "width")) r.width = table_integer(*w, key_path(path, "width"), render_param("width"));
    if (const json* h = find(v, "height"))
      r.height = table_integer(*h, key_path(path, "height"), render_param("height"));
    if (const json* method = find(v, "method")) {
      const std::string mpath = key_path(path, "method");
      r.method = string(*method, mpath);
      prefixed(mpath, [&] { parse_method(r.method); });
    }
    r.ambient = real_or(v, path, "ambient", table_range(render_param("ambient")), r.ambient);
    r.background = color_or(v, path, "background", r.background);
    if (const json* oit = find(v, "oit"))
      r.oit = choice(*oit, key_path(path, "oit"), {"clustered", "sorted"}) == 0 ? "clustered" : "sorted";
    if (const json* k = find(v, "oit_clusters"))
      r.oit_clusters = table_integer(*k, key_path(path, "oit_clusters"), render_param("oit_clusters"));
    r.camera_filter = real_or(v, path, "camera_filter", table_range(render_param("camera_filter")), r.camera_filter);
    return r;
  }

  Settings shadow_settings(const json& v, const std::string& path) const {
    expect_object(v, path);
    Settings s;
    for (const auto& item : v.items()) {
      if (is_comment(item.key())) continue;
      const std::string spath = key_path(path, item.key());
      if (!item.value().is_number()) error(spath, "expected a number, got " + shown(item.value()));
      // as_int = false: an integer parameter then refuses a fractional value instead of truncating it.
      prefixed(spath, [&] { set_param(s, item.key(), item.value().get<double>(), false); });
    }
    return s;
  }

  std::string name_;
  std::string base_dir_;
};

// nlohmann keeps the last of two equal keys without a word; a repeated "power" is as much a trap
// as a misspelt one, so the parse events are followed to refuse it with its JSON path.
class DuplicateKeyCheck {
 public:
  explicit DuplicateKeyCheck(const std::string& name) : name_(name) {}

  void event(json::parse_event_t event, const json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: frames_.push_back({false, 0, {}, {}}); break;
      case json::parse_event_t::array_start: frames_.push_back({true, 0, {}, {}}); break;
      case json::parse_event_t::key: {
        Frame& top = frames_.back();
        top.key = parsed.get<std::string>();
        if (!top.keys.insert(top.key).second)
          fail(Status::InvalidArgument, (name_.empty() ? "" : name_ + ": ") + path() + ": duplicate key");
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        frames_.pop_back();
        next_element();
        break;
      case json::parse_event_t::value: next_element(); break;
    }
  }

 private:
  struct Frame {
    bool array;
    size_t index;     // arrays: the element being read
    std::string key;  // objects: the latest key
    std::set<std::string> keys;
  };

  void next_element() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
  }

  std::string path() const {
    std::string out;
    for (const Frame& f : frames_) out = f.array ? index_path(out, f.index) : key_path(out, f.key);
    return out;
  }

  std::string name_;
  std::vector<Frame> frames_;
};

}  // namespace

SceneFile parse_scene_json(const std::string& text, const std::string& base_dir, const std::string& name) {
  json root;
  try {
    DuplicateKeyCheck check(name);
    root = json::parse(text, [&check](int, json::parse_event_t event, json& parsed) {
      check.event(event, parsed);
      return true;
    });
  } catch (const json::parse_error& e) {
    fail(Status::Io, name + ": malformed JSON at byte " + std::to_string(e.byte) + ": " + e.what());
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    fail(Status::Io, name + ": malformed JSON: " + e.what());
  }
  return SceneParser(name, base_dir).parse(root);
}

SceneFile load_scene_file(const std::string& path) {
  const InputFile file = open_input_file(path);
  const uint64_t size = input_file_size(path);
  if (size > kMaxSceneFileBytes)
    fail(Status::OutOfMemory,
         "'" + path + "': " + std::to_string(size) + " bytes is too large for a scene file");
  std::string text(size_t(size), '\0');
  errno = 0;
  if (std::fread(text.data(), 1, text.size(), file.get()) != text.size())
    fail(Status::Io, "cannot read '" + path +
                         "': " + (std::ferror(file.get()) ? std::strerror(errno) : "it ended early"));
  return parse_scene_json(text, std::filesystem::path(path).parent_path().string(), path);
}

}  // namespace hs::io
