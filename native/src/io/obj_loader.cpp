#include "io/obj_loader.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <new>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <vector>

#include <glm/geometric.hpp>

#include "core/error.h"
#include "io/input_file.h"

namespace hs::io {
namespace {

constexpr uint32_t kNoNormal = UINT32_MAX;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Splits a line on whitespace; a stray '\r' (CRLF files) is whitespace too.
class Tokens {
 public:
  explicit Tokens(std::string_view line) : rest_(line) {}
  bool next(std::string_view& token) {
    size_t i = 0;
    while (i < rest_.size() && is_space(rest_[i])) ++i;
    if (i == rest_.size()) return false;
    size_t j = i;
    while (j < rest_.size() && !is_space(rest_[j])) ++j;
    token = rest_.substr(i, j - i);
    rest_ = rest_.substr(j);
    return true;
  }

 private:
  std::string_view rest_;
};

// Statements that carry nothing a shadow receiver needs. Anything else unknown is refused, so a
// file with free-form surfaces (or one that is not OBJ at all) does not load as an empty mesh.
bool ignored_statement(std::string_view keyword) {
  static constexpr std::string_view kIgnored[] = {
      "vt", "o",   "g",     "s",        "usemtl",   "mtllib",     "l",         "p",      "vp",
      "mg", "lod", "bevel", "c_interp", "d_interp", "shadow_obj", "trace_obj", "usemap", "maplib"};
  for (std::string_view k : kIgnored)
    if (keyword == k) return true;
  return false;
}

glm::vec3 to_z_up(const glm::vec3& v, UpAxis up) { return up == UpAxis::Y ? glm::vec3(v.x, -v.z, v.y) : v; }

class ObjParser {
 public:
  ObjParser(const std::string& name, UpAxis up) : name_(name), up_(up) {}

  void line(std::string_view text) {
    ++line_;
    const size_t hash = text.find('#');  // comments, whole-line or trailing
    if (hash != std::string_view::npos) text = text.substr(0, hash);
    Tokens tokens(text);
    std::string_view keyword;
    if (!tokens.next(keyword)) return;
    if (keyword == "v") {
      vertex(tokens);
    } else if (keyword == "vn") {
      normal(tokens);
    } else if (keyword == "f") {
      face(tokens);
    } else if (keyword == "vt") {
      ++texcoord_count_;  // counted only so that i/t/n can be range-checked
    } else if (!ignored_statement(keyword)) {
      error("unsupported statement '" + std::string(keyword) + "'");
    }
  }

  Mesh finish() {
    if (corners_.empty())
      fail(Status::Io,
           name_ + ": no triangles (" + std::to_string(positions_.size()) + " vertices and no faces)");
    Mesh mesh;
    mesh.name = name_;
    mesh.indices.reserve(corners_.size());
    if (!with_normals_) {
      mesh.positions = std::move(positions_);
      for (const Corner& c : corners_) mesh.indices.push_back(c.position);
      return mesh;
    }
    // One vertex per distinct (position, normal) pair, numbered in order of first use.
    std::unordered_map<uint64_t, uint32_t> vertex_of;
    vertex_of.reserve(positions_.size() * 2);
    for (const Corner& c : corners_) {
      const uint64_t key = uint64_t(c.position) << 32 | c.normal;
      auto [it, inserted] = vertex_of.try_emplace(key, uint32_t(mesh.positions.size()));
      if (inserted) {
        if (mesh.positions.size() >= kMaxObjVertices)
          fail(Status::OutOfMemory, name_ + ": more than " + std::to_string(kMaxObjVertices) +
                                        " distinct (position, normal) pairs");
        mesh.positions.push_back(positions_[c.position]);
        mesh.normals.push_back(normals_[c.normal]);
      }
      mesh.indices.push_back(it->second);
    }
    return mesh;
  }

 private:
  struct Corner {
    uint32_t position;
    uint32_t normal;  // kNoNormal when the face has none
  };

  [[noreturn]] void error(const std::string& what, Status status = Status::Io) const {
    fail(status, name_ + ":" + std::to_string(line_) + ": " + what);
  }

  float number(std::string_view token, const char* what) const {
    std::string_view digits = token;
    if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);  // from_chars refuses '+'
    double value = 0.0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (ec == std::errc::result_out_of_range)
      error(std::string(what) + " '" + std::string(token) + "' is out of range");
    if (ec != std::errc() || end != digits.data() + digits.size() || digits.empty())
      error(std::string("malformed ") + what + " '" + std::string(token) + "'");
    const float f = float(value);
    if (!std::isfinite(f)) error(std::string(what) + " '" + std::string(token) + "' is not a finite float");
    return f;
  }

  // Reads exactly three numbers; `extra_ok` allows (and checks) up to four more.
  glm::vec3 triple(Tokens& tokens, const char* statement, const char* what, size_t extra_ok) const {
    float xyz[3];
    std::string_view token;
    for (float& c : xyz) {
      if (!tokens.next(token)) error(std::string("'") + statement + "' needs 3 numbers");
      c = number(token, what);
    }
    size_t extra = 0;
    while (tokens.next(token)) {
      if (++extra > extra_ok) error(std::string("too many numbers after '") + statement + "'");
      number(token, what);
    }
    return {xyz[0], xyz[1], xyz[2]};
  }

  void vertex(Tokens& tokens) {
    const glm::vec3 p = triple(tokens, "v", "coordinate", 4);  // x y z [w] or x y z r g b [a]
    if (positions_.size() >= kMaxObjVertices)
      error("more than " + std::to_string(kMaxObjVertices) + " vertices", Status::OutOfMemory);
    positions_.push_back(to_z_up(p, up_));
  }

  void normal(Tokens& tokens) {
    const glm::vec3 n = triple(tokens, "vn", "normal component", 0);
    const float length = glm::length(n);
    if (!(length > 0.0f) || !std::isfinite(length)) error("zero-length normal");
    if (normals_.size() >= kMaxObjVertices)
      error("more than " + std::to_string(kMaxObjVertices) + " normals", Status::OutOfMemory);
    normals_.push_back(to_z_up(n / length, up_));
  }

  // Resolves a 1-based or negative (relative) OBJ index against the `count` items defined so far.
  uint32_t resolve(std::string_view token, std::string_view field, size_t count, const char* what) const {
    int64_t value = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (ec != std::errc() || end != field.data() + field.size() || field.empty())
      error("malformed face corner '" + std::string(token) + "'");
    if (value == 0) error("index 0 in face corner '" + std::string(token) + "' (OBJ indices start at 1)");
    const bool in_range = value > 0 ? uint64_t(value) <= count : uint64_t(-(value + 1)) < count;
    if (!in_range)
      error(std::string(what) + " index " + std::to_string(value) + " in face corner '" + std::string(token) +
            "' is out of range (" + std::to_string(count) + " defined so far)");
    return uint32_t(value > 0 ? uint64_t(value) - 1 : count - uint64_t(-(value + 1)) - 1);
  }

  Corner corner(std::string_view token) const {
    std::string_view fields[3];
    size_t count = 0;
    size_t start = 0;
    for (;;) {
      const size_t slash = token.find('/', start);
      if (count == 3) error("malformed face corner '" + std::string(token) + "'");
      fields[count++] = token.substr(start, slash == std::string_view::npos ? slash : slash - start);
      if (slash == std::string_view::npos) break;
      start = slash + 1;
    }
    Corner c;
    c.position = resolve(token, fields[0], positions_.size(), "vertex");
    // i//n leaves the texture field empty; i/ and i/t/ are malformed.
    if (count >= 2 && !(count == 3 && fields[1].empty()))
      resolve(token, fields[1], texcoord_count_, "texture");
    c.normal = count == 3 ? resolve(token, fields[2], normals_.size(), "normal") : kNoNormal;
    return c;
  }

  void face(Tokens& tokens) {
    polygon_.clear();
    std::string_view token;
    while (tokens.next(token)) polygon_.push_back(corner(token));
    if (polygon_.size() < 3)
      error("a face needs at least 3 vertices, this one has " + std::to_string(polygon_.size()));
    const bool has_normals = polygon_[0].normal != kNoNormal;
    for (const Corner& c : polygon_)
      if ((c.normal != kNoNormal) != has_normals) error("a face mixes corners with and without normals");
    if (first_face_line_ == 0) {
      first_face_line_ = line_;
      with_normals_ = has_normals;
    } else if (has_normals != with_normals_) {
      error(std::string("this face has ") + (has_normals ? "normals" : "no normals") +
            " but the face on line " + std::to_string(first_face_line_) +
            (with_normals_ ? " has" : " has none") + "; a mesh needs normals on every face or none");
    }
    const size_t triangles = polygon_.size() - 2;
    if (triangles > kMaxObjTriangles - corners_.size() / 3)
      error("more than " + std::to_string(kMaxObjTriangles) + " triangles", Status::OutOfMemory);
    for (size_t i = 1; i + 1 < polygon_.size(); ++i) {  // a fan around the first corner
      corners_.push_back(polygon_[0]);
      corners_.push_back(polygon_[i]);
      corners_.push_back(polygon_[i + 1]);
    }
  }

  std::string name_;
  UpAxis up_;
  size_t line_ = 0;
  std::vector<glm::vec3> positions_;
  std::vector<glm::vec3> normals_;
  size_t texcoord_count_ = 0;
  std::vector<Corner> corners_;  // 3 per triangle
  std::vector<Corner> polygon_;  // scratch for the face being read
  size_t first_face_line_ = 0;
  bool with_normals_ = false;
};

}  // namespace

Mesh parse_obj(const std::string& text, const std::string& name, UpAxis up) {
  return guard_allocation(name + ": out of memory while loading the mesh", [&] {
    ObjParser parser(name, up);
    std::string_view rest(text);
    while (!rest.empty()) {
      const size_t end = rest.find('\n');
      parser.line(rest.substr(0, end));
      rest = end == std::string_view::npos ? std::string_view() : rest.substr(end + 1);
    }
    return parser.finish();
  });
}

Mesh load_obj(const std::string& path, UpAxis up) {
  const InputFile file = open_input_file(path);

  Mesh mesh = guard_allocation(path + ": out of memory while loading the mesh", [&] {
    // Streamed in blocks, so a large file is never held in memory as text.
    ObjParser parser(path, up);
    std::vector<char> block(size_t(1) << 20);
    std::string partial;  // a line split across blocks
    for (;;) {
      errno = 0;
      const size_t got = std::fread(block.data(), 1, block.size(), file.get());
      if (got == 0) {
        if (std::ferror(file.get())) fail(Status::Io, "cannot read '" + path + "': " + std::strerror(errno));
        break;
      }
      std::string_view rest(block.data(), got);
      for (size_t end; (end = rest.find('\n')) != std::string_view::npos; rest = rest.substr(end + 1)) {
        if (partial.empty()) {
          parser.line(rest.substr(0, end));
        } else {
          partial.append(rest.substr(0, end));
          parser.line(partial);
          partial.clear();
        }
      }
      partial.append(rest);
    }
    if (!partial.empty()) parser.line(partial);
    return parser.finish();
  });
  mesh.name = std::filesystem::path(path).stem().string();
  return mesh;
}

}  // namespace hs::io
