// The C API: argument checks, handle registry, error state, and the one place where C++
// exceptions stop. Every exported function body runs inside HS_TRY / HS_CATCH.
#include "hairshadow.h"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include <glm/mat4x4.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <tbb/task_arena.h>

#include "core/params.h"
#include "core/error.h"
#include "core/ingest.h"
#include "core/scene.h"
#include "render/camera.h"
#include "render/renderer.h"
#include "select/backend_select.h"
#include "shadow/visibility_map.h"

static_assert(int(hs::Status::Internal) == HS_ERROR_INTERNAL, "hs::Status mirrors HSStatus");
static_assert(int(hs::LightType::Area) == HS_LIGHT_AREA, "hs::LightType mirrors HSLightType");

struct HSContextImpl {
  // The threading contract (hairshadow.h): one call at a time per context. `busy` is taken with
  // try_lock by ContextCall, so a second concurrent call is refused, never queued; `running`
  // names the call holding it (for that refusal's message). Cancel and release take neither.
  std::mutex busy;
  std::atomic<const char*> running{nullptr};
  std::atomic<bool> cancel{false};
  std::atomic<bool> released{false};     // hsContextRelease ran; a call in flight is cancelled
  std::unique_ptr<hs::Backend> backend;  // cpu or vulkan; a lost device moves it to the CPU
  hs::Settings settings;
  hs::Scene scene;
  // Incremental frames (hsContextUpdate*, hsContextRemove*): maps kept between hsRender calls,
  // and the object ids removed so far.
  hs::render::MapCache map_cache;
  std::unordered_set<uint32_t> removed_hair, removed_meshes;
};

struct HSImageImpl {
  hs::render::RenderOutput output;
};

struct HSVisibilityImpl {
  hs::VisibilityMap map;
  int threads = 0;
};

namespace {

// ---- error state ------------------------------------------------------------------------------
struct LastError {
  HSStatus status = HS_OK;
  std::string message;
};
thread_local LastError g_last_error;

HSStatus set_error(HSStatus status, const std::string& message) {
  g_last_error.status = status;
  g_last_error.message = message;
  return status;
}

// ---- handle registry ----------------------------------------------------------------------------
// Every live handle maps to the shared_ptr that owns its object, with its kind. A call first
// *acquires* the handle: under the registry mutex it finds it, checks its kind and copies the
// shared_ptr, so the object outlives the call even when another thread releases the handle
// meanwhile (release only unregisters it; the last holder frees it). Unknown, released and
// wrong-kind handles are refused without being dereferenced.
enum class Kind { Context, Visibility, Image };
template <class T> struct KindOf;
template <> struct KindOf<HSContextImpl> { static constexpr Kind value = Kind::Context; };
template <> struct KindOf<HSVisibilityImpl> { static constexpr Kind value = Kind::Visibility; };
template <> struct KindOf<HSImageImpl> { static constexpr Kind value = Kind::Image; };
const char* kind_name(Kind k) {
  return k == Kind::Context ? "context" : k == Kind::Visibility ? "visibility" : "image";
}

struct Registry {
  std::mutex mutex;
  std::unordered_map<const void*, std::pair<Kind, std::shared_ptr<void>>> live;
};
Registry& registry() {
  static auto* r = new Registry();  // leaked on purpose: safe at exit and from late threads
  return *r;
}

template <class T>
T* register_handle(std::shared_ptr<T> object) {
  T* raw = object.get();
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.live[raw] = {KindOf<T>::value, std::move(object)};
  return raw;
}

// The registry entry of `h`, checked: live and of kind T. Called with the registry mutex held.
template <class T>
std::shared_ptr<void>& entry_of(Registry& r, const T* h, const char* what) {
  const auto it = r.live.find(h);
  if (it == r.live.end()) hs::fail(hs::Status::InvalidArgument, std::string(what) + " is not a live handle (released?)");
  if (it->second.first != KindOf<T>::value)
    hs::fail(hs::Status::InvalidArgument, std::string(what) + " is a handle of kind '" + kind_name(it->second.first) + "', not '" +
                                              kind_name(KindOf<T>::value) + "'");
  return it->second.second;
}

// Keeps the object alive for the caller; see above.
template <class T>
std::shared_ptr<T> acquire(T* h, const char* what) {
  if (!h) hs::fail(hs::Status::InvalidArgument, std::string(what) + " is NULL");
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return std::static_pointer_cast<T>(entry_of(r, h, what));
}

// Unregisters a live handle and hands back its owner (NULL for NULL, a no-op); an unknown or
// twice-released one is refused. The caller drops the owner outside the registry lock, so a
// heavy destructor (a Vulkan device) never blocks other threads' calls.
template <class T>
std::shared_ptr<T> unregister_handle(T* h, const char* what) {
  if (!h) return nullptr;
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::shared_ptr<void>& owner = entry_of(r, h, what);
  std::shared_ptr<T> out = std::static_pointer_cast<T>(std::move(owner));
  r.live.erase(h);
  return out;
}

// The guard every context entry point except hsContextCancel and hsContextRelease holds for its
// whole body: it keeps the context alive (acquire) and takes its `busy` lock with try_lock, so a
// second call on the same context from another thread is refused with
// HS_ERROR_INVALID_OPERATION instead of racing. New entry points that touch a context must open
// with `ContextCall ctx(context, __func__);` and use `ctx->` (hairshadow.h states the rule).
class ContextCall {
 public:
  ContextCall(HSContext handle, const char* call) : ctx_(acquire(handle, "context")), lock_(ctx_->busy, std::try_to_lock) {
    if (!lock_.owns_lock()) {
      const char* other = ctx_->running.load();
      hs::fail(hs::Status::InvalidOperation,
               std::string(call) + ": the context is busy: " + (other ? other : "another call") +
                   " is running on it on another thread (one call at a time per context; hsContextCancel "
                   "may be called at any time)");
    }
    ctx_->running.store(call);
  }
  ~ContextCall() { ctx_->running.store(nullptr); }
  ContextCall(const ContextCall&) = delete;
  ContextCall& operator=(const ContextCall&) = delete;

  HSContextImpl* operator->() const { return ctx_.get(); }
  HSContextImpl& operator*() const { return *ctx_; }

  // For builds and renders: clears an old cancel request, then refuses to start on a context
  // released meanwhile (release sets `released` before `cancel`, so one of the two is seen).
  void begin_cancellable() const {
    ctx_->cancel.store(false);
    if (ctx_->released.load()) hs::fail(hs::Status::Cancelled, "cancelled: the context was released");
  }

 private:
  std::shared_ptr<HSContextImpl> ctx_;
  std::unique_lock<std::mutex> lock_;
};

void check_pointer(const void* p, const char* what) {
  if (!p) hs::fail(hs::Status::InvalidArgument, std::string(what) + " is NULL");
}

// Re-raises an hs::Error with `what: ` in front, keeping its status.
template <class Fn>
void prefixed(const char* what, const Fn& fn) {
  try {
    fn();
  } catch (const hs::Error& e) {
    hs::fail(e.status(), std::string(what) + ": " + e.what());
  }
}

// ---- strided buffers --------------------------------------------------------------------------
size_t element_size(HSFormat f) {
  switch (f) {
    case HS_FORMAT_FLOAT: return 4;
    case HS_FORMAT_FLOAT2: return 8;
    case HS_FORMAT_FLOAT3: return 12;
    case HS_FORMAT_FLOAT4: return 16;
    case HS_FORMAT_UINT32:
    case HS_FORMAT_INT32: return 4;
    default: return 0;
  }
}

constexpr size_t kMaxElements = size_t(1) << 32;  // refuse absurd counts before touching memory

const uint8_t* buffer_base(const HSBuffer& b, const std::string& what, bool need_float3) {
  if (b.count == 0) return nullptr;
  if (!b.data) hs::fail(hs::Status::InvalidArgument, what + ": data is NULL but count is " + std::to_string(b.count));
  if (b.count > kMaxElements) hs::fail(hs::Status::InvalidArgument, what + ": count " + std::to_string(b.count) + " is absurd");
  const size_t es = element_size(b.format);
  if (es == 0) hs::fail(hs::Status::InvalidArgument, what + ": unknown format " + std::to_string(int(b.format)));
  if (need_float3 && b.format != HS_FORMAT_FLOAT3 && b.format != HS_FORMAT_FLOAT4)
    hs::fail(hs::Status::InvalidArgument, what + ": format must be FLOAT3 or FLOAT4");
  if (b.stride != 0 && b.stride < es)
    hs::fail(hs::Status::InvalidArgument, what + ": stride " + std::to_string(b.stride) + " is smaller than one element");
  return static_cast<const uint8_t*>(b.data);
}
size_t stride_of(const HSBuffer& b) { return b.stride ? b.stride : element_size(b.format); }

std::vector<glm::vec3> read_vec3(const HSBuffer& b, const std::string& what) {
  const uint8_t* base = buffer_base(b, what, true);
  std::vector<glm::vec3> out(b.count);
  for (size_t i = 0; i < b.count; ++i) std::memcpy(&out[i], base + i * stride_of(b), sizeof(glm::vec3));
  return out;
}

std::vector<float> read_float(const HSBuffer& b, const std::string& what) {
  const uint8_t* base = buffer_base(b, what, false);
  if (b.count && b.format != HS_FORMAT_FLOAT) hs::fail(hs::Status::InvalidArgument, what + ": format must be FLOAT");
  std::vector<float> out(b.count);
  for (size_t i = 0; i < b.count; ++i) std::memcpy(&out[i], base + i * stride_of(b), sizeof(float));
  return out;
}

std::vector<uint32_t> read_index(const HSBuffer& b, const std::string& what) {
  const uint8_t* base = buffer_base(b, what, false);
  if (b.count && b.format != HS_FORMAT_UINT32 && b.format != HS_FORMAT_INT32)
    hs::fail(hs::Status::InvalidArgument, what + ": format must be UINT32 or INT32");
  std::vector<uint32_t> out(b.count);
  for (size_t i = 0; i < b.count; ++i) {
    std::memcpy(&out[i], base + i * stride_of(b), sizeof(uint32_t));
    if (b.format == HS_FORMAT_INT32 && int32_t(out[i]) < 0)
      hs::fail(hs::Status::InvalidArgument, what + ": entry " + std::to_string(i) + " is negative");
  }
  return out;
}

glm::mat4 read_transform(const float m[16]) {
  bool zero = true;
  for (int i = 0; i < 16; ++i) {
    if (!std::isfinite(m[i])) hs::fail(hs::Status::InvalidArgument, "transform has a non-finite entry");
    zero = zero && m[i] == 0.0f;
  }
  return zero ? glm::mat4(1.0f) : glm::make_mat4(m);
}

hs::Strands strands_from_desc(const HSHairDesc& d) {
  hs::Strands s;
  s.points = read_vec3(d.points, "hair points");
  s.offsets = read_index(d.strand_offsets, "hair strand_offsets");
  if (s.offsets.empty()) hs::fail(hs::Status::InvalidArgument, "hair strand_offsets must have strand count + 1 entries");
  const size_t n = s.points.size(), n_strands = s.offsets.size() - 1;
  if (s.offsets.front() != 0 || s.offsets.back() != n)
    hs::fail(hs::Status::InvalidArgument, "hair strand_offsets must start at 0 and end at the point count (" +
                                              std::to_string(n) + ")");
  for (size_t k = 0; k < n_strands; ++k)
    if (s.offsets[k + 1] < s.offsets[k])
      hs::fail(hs::Status::InvalidArgument, "hair strand_offsets decrease at strand " + std::to_string(k));
  // Radius: per point or default.
  s.radius = read_float(d.radius, "hair radius");
  if (s.radius.empty()) s.radius.assign(n, d.default_radius);
  else if (s.radius.size() != n) hs::fail(hs::Status::InvalidArgument, "hair radius must have one value per point");
  // Opacity and colour: per point, per strand (expanded), or default / absent.
  const auto per_point = [&](std::vector<float> v, float fallback, const char* what) {
    if (v.empty()) return std::vector<float>(n, fallback);
    if (v.size() == n) return v;
    if (v.size() != n_strands)
      hs::fail(hs::Status::InvalidArgument, std::string("hair ") + what + " must have one value per point or per strand");
    std::vector<float> out(n);
    for (size_t k = 0; k < n_strands; ++k)
      for (uint32_t i = s.offsets[k]; i < s.offsets[k + 1]; ++i) out[i] = v[k];
    return out;
  };
  s.opacity = per_point(read_float(d.opacity, "hair opacity"), d.default_opacity, "opacity");
  std::vector<glm::vec3> color = read_vec3(d.color, "hair color");
  if (color.size() == n) s.color = std::move(color);
  else if (!color.empty()) {
    if (color.size() != n_strands)
      hs::fail(hs::Status::InvalidArgument, "hair color must have one value per point or per strand");
    s.color.resize(n);
    for (size_t k = 0; k < n_strands; ++k)
      for (uint32_t i = s.offsets[k]; i < s.offsets[k + 1]; ++i) s.color[i] = color[k];
  }
  hs::validate(s, "hair");
  prefixed("hair", [&] { hs::transform_hair(s, glm::dmat4(read_transform(d.transform))); });
  return s;
}

bool all_zero(const float* v, int n) {
  for (int i = 0; i < n; ++i)
    if (v[i] != 0.0f) return false;
  return true;
}

void check_unit(float v, const char* what) {
  if (!(v >= 0.0f && v <= 1.0f)) hs::fail(hs::Status::InvalidArgument, std::string(what) + " must be in [0, 1]");
}

hs::HairMaterial material_from_desc(const HSHairDesc& d) {
  hs::HairMaterial m;
  const bool zeroed = d.use_melanin == 0 && all_zero(d.base_color, 3) && d.melanin == 0.0f && d.melanin_redness == 0.0f &&
                      all_zero(d.tint, 3) && d.roughness == 0.0f && d.radial_roughness == 0.0f &&
                      d.opacity_scale == 0.0f && d.radius_scale == 0.0f;
  if (zeroed) return m;
  if (d.use_melanin != 0 && d.use_melanin != 1) hs::fail(hs::Status::InvalidArgument, "hair use_melanin must be 0 or 1");
  m.mode = d.use_melanin ? hs::HairMaterial::Mode::Melanin : hs::HairMaterial::Mode::Color;
  for (int i = 0; i < 3; ++i) {
    if (!(d.base_color[i] >= 0.0f && std::isfinite(d.base_color[i])) || !(d.tint[i] >= 0.0f && std::isfinite(d.tint[i])))
      hs::fail(hs::Status::InvalidArgument, "hair color and tint must be finite and >= 0");
    m.color[i] = d.base_color[i];
    m.tint[i] = d.tint[i];
  }
  check_unit(d.melanin, "hair melanin");
  check_unit(d.melanin_redness, "hair melanin_redness");
  check_unit(d.roughness, "hair roughness");
  check_unit(d.radial_roughness, "hair radial_roughness");
  check_unit(d.opacity_scale, "hair opacity_scale");
  if (!(d.radius_scale > 0.0f && d.radius_scale < 1e6f)) hs::fail(hs::Status::InvalidArgument, "hair radius_scale must be > 0");
  m.melanin = d.melanin;
  m.melanin_redness = d.melanin_redness;
  m.roughness = d.roughness;
  m.radial_roughness = d.radial_roughness;
  m.opacity = d.opacity_scale;
  m.radius_scale = d.radius_scale;
  return m;
}

HSStatus status_of(const hs::Error& e) { return HSStatus(int(e.status())); }

// ---- descriptors: what hsContextAdd{Mesh,Light} and hsContextUpdate{Mesh,Light} read ----------
hs::Mesh mesh_from_desc(const HSMeshDesc& d) {
  hs::Mesh mesh;
  mesh.positions = read_vec3(d.positions, "mesh positions");
  mesh.indices = read_index(d.indices, "mesh indices");
  if (mesh.indices.size() % 3 != 0) hs::fail(hs::Status::InvalidArgument, "mesh indices must be a multiple of 3 (triangles)");
  for (size_t i = 0; i < mesh.indices.size(); ++i)
    if (mesh.indices[i] >= mesh.positions.size())
      hs::fail(hs::Status::InvalidArgument, "mesh index " + std::to_string(i) + " (" + std::to_string(mesh.indices[i]) +
                                                ") is past the vertex count " + std::to_string(mesh.positions.size()));
  for (size_t i = 0; i < mesh.positions.size(); ++i)
    if (!std::isfinite(mesh.positions[i].x) || !std::isfinite(mesh.positions[i].y) || !std::isfinite(mesh.positions[i].z))
      hs::fail(hs::Status::InvalidArgument, "mesh vertex " + std::to_string(i) + " has a non-finite coordinate");
  mesh.normals = read_vec3(d.normals, "mesh normals");
  if (!mesh.normals.empty() && mesh.normals.size() != mesh.positions.size())
    hs::fail(hs::Status::InvalidArgument, "mesh normals must have one value per vertex");
  for (const glm::vec3& n : mesh.normals)
    if (!std::isfinite(n.x) || !std::isfinite(n.y) || !std::isfinite(n.z))
      hs::fail(hs::Status::InvalidArgument, "mesh normals must be finite");
  prefixed("mesh", [&] { hs::transform_mesh(mesh, glm::dmat4(read_transform(d.transform))); });
  if (!all_zero(d.color, 3)) {
    for (int i = 0; i < 3; ++i)
      if (!(d.color[i] >= 0.0f && std::isfinite(d.color[i])))
        hs::fail(hs::Status::InvalidArgument, "mesh color must be finite and >= 0");
    mesh.color = glm::vec3(d.color[0], d.color[1], d.color[2]);
  }
  return mesh;
}

hs::SceneLight light_from_desc(const HSLightDesc& d) {
  hs::Light light;
  if (d.type < HS_LIGHT_SUN || d.type > HS_LIGHT_AREA)
    hs::fail(hs::Status::InvalidArgument, "light type " + std::to_string(int(d.type)) + " is unknown");
  light.type = hs::LightType(d.type);
  light.position = glm::vec3(d.position[0], d.position[1], d.position[2]);
  light.direction = glm::vec3(d.direction[0], d.direction[1], d.direction[2]);
  for (float v : {light.position.x, light.position.y, light.position.z, light.direction.x, light.direction.y,
                  light.direction.z, d.power, d.spot_size, d.spot_blend, d.angle, d.size})
    if (!std::isfinite(v)) hs::fail(hs::Status::InvalidArgument, "light has a non-finite field");
  if (light.type == hs::LightType::Sun && glm::length(light.direction) == 0.0f)
    hs::fail(hs::Status::InvalidArgument, "sun light direction is zero");
  const hs::ParamInfo& resolution = hs::settings_param("shadow_resolution");
  if (d.shadow_resolution != 0 && !resolution.contains(d.shadow_resolution))
    hs::fail(hs::Status::InvalidArgument, "light shadow_resolution " + std::to_string(d.shadow_resolution) +
                                              " is out of range " + resolution.range_text() + " (0 = context default)");
  light.shadow_resolution = d.shadow_resolution;
  hs::SceneLight scene_light;
  scene_light.view = light;
  scene_light.shading.color = glm::vec3(d.color[0], d.color[1], d.color[2]);
  scene_light.shading.power = d.power;
  scene_light.shading.spot_size = d.spot_size;
  scene_light.shading.spot_blend = d.spot_blend;
  scene_light.shading.angle = d.angle;
  scene_light.shading.size = d.size;
  return scene_light;
}

// ---- the update/remove entry points' lookup: the object or light a call names, checked --------
// A live (added, not removed) object id, else InvalidArgument (never added) or InvalidOperation.
void check_object(const HSContextImpl& c, HSObjectKind kind, uint32_t id) {
  const bool hair = kind == HS_OBJECT_HAIR;
  if (!hair && kind != HS_OBJECT_MESH)
    hs::fail(hs::Status::InvalidArgument, "object kind " + std::to_string(int(kind)) + " is unknown");
  const size_t n = hair ? c.scene.hair.size() : c.scene.meshes.size();
  const char* what = hair ? "hair" : "mesh";
  if (id >= n)
    hs::fail(hs::Status::InvalidArgument, std::string(what) + " id " + std::to_string(id) + " was not added (" +
                                              std::to_string(n) + " added)");
  if ((hair ? c.removed_hair : c.removed_meshes).count(id))
    hs::fail(hs::Status::InvalidOperation, std::string(what) + " id " + std::to_string(id) + " was removed");
}

hs::HairObject& live_hair(HSContextImpl& c, uint32_t id) {
  check_object(c, HS_OBJECT_HAIR, id);
  return c.scene.hair[id];
}

hs::Mesh& live_mesh(HSContextImpl& c, uint32_t id) {
  check_object(c, HS_OBJECT_MESH, id);
  return c.scene.meshes[id];
}

hs::SceneLight& live_light(HSContextImpl& c, uint32_t light_index) {
  if (light_index >= c.scene.lights.size())
    hs::fail(hs::Status::InvalidArgument, "light index " + std::to_string(light_index) + " was not added (" +
                                              std::to_string(c.scene.lights.size()) + " lights)");
  return c.scene.lights[light_index];
}

const std::vector<hs::ParamInfo>& parameter_table(HSParameterTable table) {
  if (table == HS_PARAMETERS_CONTEXT) return hs::settings_params();
  if (table == HS_PARAMETERS_RENDER) return hs::render_params();
  hs::fail(hs::Status::InvalidArgument, "parameter table " + std::to_string(int(table)) +
                                            " is unknown (HS_PARAMETERS_CONTEXT or HS_PARAMETERS_RENDER)");
}

}  // namespace

// Every exported body: exceptions become a status and the thread's last error.
#define HS_TRY try {
#define HS_CATCH                                                                           \
  return HS_OK;                                                                            \
  }                                                                                        \
  catch (const hs::Error& e) { return set_error(status_of(e), e.what()); }                 \
  catch (const std::bad_alloc&) { return set_error(HS_ERROR_OUT_OF_MEMORY, "out of memory"); } \
  catch (const std::exception& e) { return set_error(HS_ERROR_INTERNAL, std::string("internal error: ") + e.what()); } \
  catch (...) { return set_error(HS_ERROR_INTERNAL, "internal error: unknown exception"); }

extern "C" {

HS_API HSStatus hsGetLastError(const char** message) {
  const HSStatus s = g_last_error.status;
  if (message) *message = g_last_error.message.c_str();
  g_last_error.status = HS_OK;
  return s;
}

HS_API uint32_t hsGetVersion(void) { return HS_VERSION; }
HS_API const char* hsGetVersionString(void) { return HS_VERSION_STRING; }

HS_API size_t hsGetStructSize(HSStructType type) {
  switch (type) {
    case HS_STRUCT_BUFFER: return sizeof(HSBuffer);
    case HS_STRUCT_HAIR_DESC: return sizeof(HSHairDesc);
    case HS_STRUCT_MESH_DESC: return sizeof(HSMeshDesc);
    case HS_STRUCT_LIGHT_DESC: return sizeof(HSLightDesc);
    case HS_STRUCT_STATS: return sizeof(HSStats);
    case HS_STRUCT_CAMERA_DESC: return sizeof(HSCameraDesc);
    case HS_STRUCT_RENDER_DESC: return sizeof(HSRenderDesc);
    case HS_STRUCT_RENDER_STATS: return sizeof(HSRenderStats);
    case HS_STRUCT_PARAMETER_INFO: return sizeof(HSParameterInfo);
  }
  return 0;
}

HS_API HSStatus hsGetParameterCount(HSParameterTable table, uint32_t* out_count) {
  HS_TRY
  check_pointer(out_count, "out_count");
  *out_count = uint32_t(parameter_table(table).size());
  HS_CATCH
}

HS_API HSStatus hsGetParameterInfo(HSParameterTable table, uint32_t index, HSParameterInfo* out_info) {
  HS_TRY
  check_pointer(out_info, "out_info");
  const std::vector<hs::ParamInfo>& params = parameter_table(table);
  if (index >= params.size())
    hs::fail(hs::Status::InvalidArgument, "parameter index " + std::to_string(index) + " is past the table's " +
                                              std::to_string(params.size()) + " entries");
  const hs::ParamInfo& p = params[index];
  HSParameterInfo o;
  std::memset(&o, 0, sizeof o);
  o.name = p.name;  // string literals: static, as the header promises
  o.units = p.units;
  o.description = p.description;
  o.type = p.type == hs::ParamType::Int ? HS_PARAMETER_INT : HS_PARAMETER_FLOAT;
  o.flags = (p.min_inclusive ? HS_PARAMETER_MIN_INCLUSIVE : 0u) | (p.max_inclusive ? HS_PARAMETER_MAX_INCLUSIVE : 0u);
  o.default_value = p.default_value;
  o.min_value = p.min;
  o.max_value = p.max;
  *out_info = o;
  HS_CATCH
}

HS_API HSStatus hsGetParameterChoices(HSParameterTable table, uint32_t index, const char** out_choices) {
  HS_TRY
  check_pointer(out_choices, "out_choices");
  *out_choices = "";
  const std::vector<hs::ParamInfo>& params = parameter_table(table);
  if (index >= params.size())
    hs::fail(hs::Status::InvalidArgument, "parameter index " + std::to_string(index) + " is past the table's " +
                                              std::to_string(params.size()) + " entries");
  if (params[index].choices) *out_choices = params[index].choices;  // a string literal: static
  HS_CATCH
}

HS_API HSStatus hsContextCreate(const char* backend, HSContext* out_context) {
  HS_TRY
  check_pointer(out_context, "out_context");
  *out_context = nullptr;
  const std::string name = backend ? backend : "auto";
  auto ctx = std::make_shared<HSContextImpl>();
  // "vulkan" throws Unsupported when the backend is not built in or there is no loader or device;
  // "auto" takes a discrete or integrated GPU, else the CPU (saying so once on stderr).
  ctx->backend = hs::create_backend(name);
  *out_context = register_handle(std::move(ctx));
  HS_CATCH
}

HS_API HSStatus hsContextRelease(HSContext context) {
  HS_TRY
  std::shared_ptr<HSContextImpl> ctx = unregister_handle(context, "context");
  if (ctx) {  // a call in flight on another thread holds it too: stop it; the last holder frees it
    ctx->released.store(true);
    ctx->cancel.store(true);
  }
  HS_CATCH
}

HS_API HSStatus hsContextGetBackend(HSContext context, const char** out_name) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(out_name, "out_name");
  *out_name = ctx->backend->name();
  HS_CATCH
}

HS_API HSStatus hsContextSetInt(HSContext context, const char* name, int64_t value) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(name, "name");
  hs::set_param(ctx->settings, name, double(value), true);
  HS_CATCH
}

HS_API HSStatus hsContextSetFloat(HSContext context, const char* name, float value) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(name, "name");
  hs::set_param(ctx->settings, name, double(value), false);
  HS_CATCH
}

HS_API HSStatus hsContextGetInt(HSContext context, const char* name, int64_t* out_value) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(name, "name");
  check_pointer(out_value, "out_value");
  *out_value = int64_t(hs::get_param(ctx->settings, name, true));
  HS_CATCH
}

HS_API HSStatus hsContextGetFloat(HSContext context, const char* name, float* out_value) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(name, "name");
  check_pointer(out_value, "out_value");
  *out_value = float(hs::get_param(ctx->settings, name, false));
  HS_CATCH
}

HS_API HSStatus hsContextClearScene(HSContext context) {
  HS_TRY
  ContextCall ctx(context, __func__);
  ctx->scene = hs::Scene{};
  ctx->removed_hair.clear();  // ids start again from 0
  ctx->removed_meshes.clear();
  HS_CATCH
}

HS_API HSStatus hsContextAddHair(HSContext context, const HSHairDesc* desc, uint32_t* out_id) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(desc, "desc");
  hs::Strands strands = strands_from_desc(*desc);
  hs::HairObject object;
  object.strands = std::move(strands);
  object.material = material_from_desc(*desc);
  ctx->scene.hair.push_back(std::move(object));
  if (out_id) *out_id = uint32_t(ctx->scene.hair.size() - 1);
  HS_CATCH
}

HS_API HSStatus hsContextAddMesh(HSContext context, const HSMeshDesc* desc, uint32_t* out_id) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(desc, "desc");
  ctx->scene.meshes.push_back(mesh_from_desc(*desc));
  if (out_id) *out_id = uint32_t(ctx->scene.meshes.size() - 1);
  HS_CATCH
}

HS_API HSStatus hsContextAddLight(HSContext context, const HSLightDesc* desc, uint32_t* out_index) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(desc, "desc");
  ctx->scene.lights.push_back(light_from_desc(*desc));
  if (out_index) *out_index = uint32_t(ctx->scene.lights.size() - 1);
  HS_CATCH
}

HS_API HSStatus hsContextSetObjectVisibility(HSContext context, HSObjectKind kind, uint32_t id, uint32_t flags) {
  HS_TRY
  ContextCall ctx(context, __func__);
  if (flags & ~(HS_VISIBLE_CAMERA | HS_CAST_SHADOW))
    hs::fail(hs::Status::InvalidArgument, "unknown visibility flags " + std::to_string(flags));
  const auto apply = [&](auto& objects, const char* what) {
    if (id >= objects.size())
      hs::fail(hs::Status::InvalidArgument, std::string(what) + " id " + std::to_string(id) + " was not added (" +
                                                std::to_string(objects.size()) + " added)");
    objects[id].visible_camera = (flags & HS_VISIBLE_CAMERA) != 0;
    objects[id].casts_shadow = (flags & HS_CAST_SHADOW) != 0;
  };
  if (kind == HS_OBJECT_HAIR) apply(ctx->scene.hair, "hair");
  else if (kind == HS_OBJECT_MESH) apply(ctx->scene.meshes, "mesh");
  else hs::fail(hs::Status::InvalidArgument, "object kind " + std::to_string(int(kind)) + " is unknown");
  HS_CATCH
}

HS_API HSStatus hsContextSetLightFloat(HSContext context, uint32_t light_index, const char* name, float value) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(name, "name");
  if (light_index >= ctx->scene.lights.size())
    hs::fail(hs::Status::InvalidArgument, "light index " + std::to_string(light_index) + " was not added");
  if (std::string(name) != "kernel_width")
    hs::fail(hs::Status::InvalidArgument, std::string("unknown light parameter '") + name + "' (valid: kernel_width)");
  const hs::ParamInfo& kernel = hs::settings_param("kernel_width");  // here 0 means the context's
  if (!(value == 0.0f || kernel.contains(value)))
    hs::fail(hs::Status::InvalidArgument, "light kernel_width must be in [0, " + hs::number_text(kernel.max) + "] " +
                                              kernel.units + " (0 = the context's)");
  ctx->scene.lights[light_index].view.kernel_width = value;
  HS_CATCH
}

HS_API HSStatus hsContextUpdateHair(HSContext context, uint32_t id, const HSHairDesc* desc) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(desc, "desc");
  hs::Strands strands = strands_from_desc(*desc);
  hs::HairMaterial material = material_from_desc(*desc);
  hs::HairObject& hair = live_hair(*ctx, id);
  hair.strands = std::move(strands);
  hair.material = material;
  HS_CATCH
}

HS_API HSStatus hsContextUpdateMesh(HSContext context, uint32_t id, const HSMeshDesc* desc) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(desc, "desc");
  hs::Mesh mesh = mesh_from_desc(*desc);
  hs::Mesh& old = live_mesh(*ctx, id);
  mesh.visible_camera = old.visible_camera;
  mesh.casts_shadow = old.casts_shadow;
  mesh.name = old.name;
  old = std::move(mesh);
  HS_CATCH
}

HS_API HSStatus hsContextRemoveObject(HSContext context, HSObjectKind kind, uint32_t id) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_object(*ctx, kind, id);
  // A removed object stays in place, empty and with no ray visibility, so other ids keep meaning.
  if (kind == HS_OBJECT_HAIR) {
    hs::HairObject& h = ctx->scene.hair[id];
    h.strands = hs::Strands{};
    h.strands.offsets = {0};
    h.visible_camera = h.casts_shadow = false;
    ctx->removed_hair.insert(id);
  } else {
    hs::Mesh& m = ctx->scene.meshes[id];
    m = hs::Mesh{};
    m.visible_camera = m.casts_shadow = false;
    ctx->removed_meshes.insert(id);
  }
  HS_CATCH
}

HS_API HSStatus hsContextUpdateLight(HSContext context, uint32_t light_index, const HSLightDesc* desc) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(desc, "desc");
  hs::SceneLight light = light_from_desc(*desc);
  hs::SceneLight& old = live_light(*ctx, light_index);
  light.view.kernel_width = old.view.kernel_width;
  light.name = old.name;
  old = light;
  HS_CATCH
}

HS_API HSStatus hsContextRemoveLight(HSContext context, uint32_t light_index) {
  HS_TRY
  ContextCall ctx(context, __func__);
  live_light(*ctx, light_index);
  ctx->scene.lights.erase(ctx->scene.lights.begin() + light_index);
  HS_CATCH
}

HS_API HSStatus hsContextDropMaps(HSContext context) {
  HS_TRY
  ContextCall ctx(context, __func__);
  ctx->map_cache.clear();
  HS_CATCH
}

HS_API HSStatus hsContextCancel(HSContext context) {
  HS_TRY
  acquire(context, "context")->cancel.store(true);
  HS_CATCH
}

HS_API HSStatus hsBuildVisibility(HSContext context, uint32_t light_index, const char* method,
                                  HSVisibility* out_visibility) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(method, "method");
  check_pointer(out_visibility, "out_visibility");
  *out_visibility = nullptr;
  if (light_index >= ctx->scene.lights.size())
    hs::fail(hs::Status::InvalidOperation, "light index " + std::to_string(light_index) + " was not added (" +
                                               std::to_string(ctx->scene.lights.size()) + " lights)");
  hs::BuildRequest req;
  req.hair = ctx->scene.hair_pointers();
  req.meshes = ctx->scene.mesh_pointers();
  req.light = ctx->scene.lights[light_index].view;
  req.settings = ctx->settings;
  req.method = hs::parse_method(method);
  req.cancel = &ctx->cancel;
  ctx.begin_cancellable();
  auto vis = std::make_shared<HSVisibilityImpl>();
  vis->map = ctx->backend->build_visibility(req);
  vis->threads = ctx->settings.threads;
  *out_visibility = register_handle(std::move(vis));
  HS_CATCH
}

HS_API HSStatus hsVisibilityRelease(HSVisibility visibility) {
  HS_TRY
  unregister_handle(visibility, "visibility");  // freed here, or by a call in flight
  HS_CATCH
}

HS_API HSStatus hsVisibilityEvaluate(HSVisibility visibility, const HSBuffer* points, float* out, size_t out_stride) {
  HS_TRY
  const std::shared_ptr<HSVisibilityImpl> hold = acquire(visibility, "visibility");
  check_pointer(points, "points");
  if (points->count) check_pointer(out, "out");
  const std::vector<glm::vec3> p = read_vec3(*points, "points");
  for (size_t i = 0; i < p.size(); ++i)
    if (!std::isfinite(p[i].x) || !std::isfinite(p[i].y) || !std::isfinite(p[i].z))
      hs::fail(hs::Status::InvalidArgument, "point " + std::to_string(i) + " has a non-finite coordinate");
  const size_t stride = out_stride ? out_stride : 1;
  std::vector<float> v(p.size());
  tbb::task_arena arena(visibility->threads > 0 ? visibility->threads : tbb::task_arena::automatic);
  arena.execute([&] { visibility->map.transmittance(p.data(), p.size(), v.data()); });
  for (size_t i = 0; i < v.size(); ++i) out[i * stride] = v[i];
  HS_CATCH
}

HS_API HSStatus hsVisibilityGetStats(HSVisibility visibility, HSStats* out_stats) {
  HS_TRY
  const std::shared_ptr<HSVisibilityImpl> hold = acquire(visibility, "visibility");
  check_pointer(out_stats, "out_stats");
  const hs::BuildStats& s = visibility->map.stats;
  HSStats o;
  std::memset(&o, 0, sizeof(o));
  std::strncpy(o.method, hs::method_name(s.method), sizeof(o.method) - 1);
  std::strncpy(o.backend, s.backend.c_str(), sizeof(o.backend) - 1);
  o.resolution = visibility->map.resolution;
  o.geometry_passes = s.geometry_passes;
  o.pass_count = int32_t(std::min<size_t>(s.passes.size(), HS_MAX_PASSES));
  for (int i = 0; i < o.pass_count; ++i) {
    std::strncpy(o.passes[i].name, s.passes[i].name.c_str(), sizeof(o.passes[i].name) - 1);
    o.passes[i].ms = s.passes[i].ms;
    o.passes[i].geometry = s.passes[i].geometry ? 1 : 0;
  }
  o.build_ms = s.build_ms;
  o.bytes_per_texel = s.bytes_per_texel;
  o.fragments = s.fragments;
  o.peak_bytes = s.peak_bytes;
  *out_stats = o;
  HS_CATCH
}

HS_API HSStatus hsContextSetCamera(HSContext context, const HSCameraDesc* desc) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(desc, "desc");
  hs::Camera c;
  if (desc->type != HS_CAMERA_PERSPECTIVE && desc->type != HS_CAMERA_ORTHOGRAPHIC)
    hs::fail(hs::Status::InvalidArgument, "camera type is unknown");
  if (desc->sensor_fit < HS_SENSOR_FIT_AUTO || desc->sensor_fit > HS_SENSOR_FIT_VERTICAL)
    hs::fail(hs::Status::InvalidArgument, "camera sensor_fit is unknown");
  c.type = desc->type == HS_CAMERA_PERSPECTIVE ? hs::CameraType::Perspective : hs::CameraType::Orthographic;
  c.sensor_fit = hs::SensorFit(int(desc->sensor_fit));
  c.camera_to_world = read_transform(desc->camera_to_world);
  for (float v : {desc->lens_mm, desc->sensor_width_mm, desc->sensor_height_mm, desc->ortho_scale, desc->shift_x,
                  desc->shift_y, desc->clip_start, desc->clip_end})
    if (!std::isfinite(v)) hs::fail(hs::Status::InvalidArgument, "camera has a non-finite field");
  c.lens_mm = desc->lens_mm;
  c.sensor_width_mm = desc->sensor_width_mm;
  c.sensor_height_mm = desc->sensor_height_mm;
  c.ortho_scale = desc->ortho_scale;
  c.shift_x = desc->shift_x;
  c.shift_y = desc->shift_y;
  c.clip_start = desc->clip_start;
  c.clip_end = desc->clip_end;
  hs::render::camera_projection(c, 16, 16);  // validates lens, sensor, clip and the matrix
  ctx->scene.camera = c;
  ctx->scene.has_camera = true;
  HS_CATCH
}

HS_API HSStatus hsRender(HSContext context, const HSRenderDesc* desc, HSImage* out_image) {
  HS_TRY
  ContextCall ctx(context, __func__);
  check_pointer(desc, "desc");
  check_pointer(out_image, "out_image");
  *out_image = nullptr;
  hs::RenderSettings rs;
  rs.width = desc->width;
  rs.height = desc->height;
  if (desc->shadow_method) rs.method = hs::method_name(hs::parse_method(desc->shadow_method));
  if (desc->oit) rs.oit = desc->oit;
  if (rs.oit != "clustered" && rs.oit != "sorted") hs::parse_method(rs.oit);  // a method name works too
  if (!std::isfinite(desc->ambient)) hs::fail(hs::Status::InvalidArgument, "ambient must be finite");
  rs.ambient = desc->ambient;
  if (desc->camera_filter != 0.0f) rs.camera_filter = desc->camera_filter;
  if (desc->oit_clusters != 0) rs.oit_clusters = desc->oit_clusters;
  hs::render::FrameOptions frame;
  if (desc->camera_strand_step != 0) frame.camera_strand_step = desc->camera_strand_step;
  ctx.begin_cancellable();
  auto image = std::make_shared<HSImageImpl>();
  image->output = hs::render::render(ctx->scene, rs, ctx->settings, *ctx->backend, &ctx->cancel,
                                     &ctx->map_cache, frame);
  *out_image = register_handle(std::move(image));
  HS_CATCH
}

HS_API HSStatus hsImageRelease(HSImage image) {
  HS_TRY
  unregister_handle(image, "image");  // freed here, or by a call in flight
  HS_CATCH
}

HS_API HSStatus hsImageGetSize(HSImage image, int32_t* out_width, int32_t* out_height) {
  HS_TRY
  const std::shared_ptr<HSImageImpl> hold = acquire(image, "image");
  check_pointer(out_width, "out_width");
  check_pointer(out_height, "out_height");
  *out_width = image->output.width;
  *out_height = image->output.height;
  HS_CATCH
}

HS_API HSStatus hsImageGetChannel(HSImage image, const char* name, float* out, size_t count) {
  HS_TRY
  const std::shared_ptr<HSImageImpl> hold = acquire(image, "image");
  check_pointer(name, "name");
  check_pointer(out, "out");
  const hs::render::RenderOutput& o = image->output;
  const std::string n = name;
  const hs::LargeVector<float>* src = n == "rgba"     ? &o.rgba
                                  : n == "depth"      ? &o.depth
                                  : n == "hair_alpha" ? &o.hair_alpha
                                  : n == "visibility" ? &o.visibility
                                                      : nullptr;
  if (!src)
    hs::fail(hs::Status::InvalidArgument, "unknown image channel '" + n + "' (valid: rgba, depth, hair_alpha, visibility)");
  if (count < src->size())
    hs::fail(hs::Status::InvalidArgument, "channel '" + n + "' needs " + std::to_string(src->size()) +
                                              " floats; the buffer holds " + std::to_string(count));
  std::copy(src->begin(), src->end(), out);
  HS_CATCH
}

HS_API HSStatus hsImageGetTimings(HSImage image, HSPassStats* out, uint32_t capacity, uint32_t* out_count) {
  HS_TRY
  const std::shared_ptr<HSImageImpl> hold = acquire(image, "image");
  check_pointer(out_count, "out_count");
  if (capacity > 0) check_pointer(out, "out");
  const std::vector<hs::RenderTiming>& timings = image->output.timings;
  for (size_t i = 0; i < timings.size() && i < capacity; ++i) {
    HSPassStats p;
    std::memset(&p, 0, sizeof(p));
    std::strncpy(p.name, timings[i].name.c_str(), sizeof(p.name) - 1);
    p.ms = timings[i].ms;
    out[i] = p;
  }
  *out_count = uint32_t(timings.size());
  HS_CATCH
}

HS_API HSStatus hsImageGetStats(HSImage image, HSRenderStats* out_stats) {
  HS_TRY
  const std::shared_ptr<HSImageImpl> hold = acquire(image, "image");
  check_pointer(out_stats, "out_stats");
  HSRenderStats s;
  std::memset(&s, 0, sizeof(s));
  s.shadow_ms = image->output.shadow_ms;
  s.camera_ms = image->output.camera_ms;
  s.camera_fragments = image->output.camera_stats.fragments;
  s.lights = int32_t(image->output.shadow_stats.size());
  s.camera_on_device = image->output.camera_backend == "vulkan" ? 1u : 0u;
  for (size_t l = 0; l < image->output.map_reused.size(); ++l) {
    if (image->output.map_reused[l]) {
      ++s.maps_reused;
      if (l < 64) s.reused_lights |= uint64_t(1) << l;
    } else if (l < image->output.shadow_stats.size() && image->output.shadow_stats[l].build_ms > 0.0) {
      ++s.maps_built;
    }
  }
  *out_stats = s;
  HS_CATCH
}

}  // extern "C"
