// Layouts shared by the camera view's resolve shader (camera_resolve.comp) and the Vulkan backend
// (native/src/vulkan/camera_view.cpp), in the style of raster_shared.h: GLSL and C++ both compile
// this file, every struct is scalars only (std430 without padding surprises) and its C++ size is
// static_asserted.
#ifndef HS_CAMERA_SHARED_H
#define HS_CAMERA_SHARED_H

#include "enums_shared.h"
#include "raster_shared.h"

#ifdef __cplusplus
namespace hs::gpu {
#endif

#define HS_NO_OFFSET 0xffffffffu  // == HS_NO_TRIANGLE

// One light: its visibility map's lookup parameters (VisibilityMap and LightView, field for
// field) and its shading (SceneLight). Host-computed values (cos_half, the normalised direction,
// the DOM layer ends) are computed once with the CPU's own expressions.
struct GpuLight {
  float view[16];        // LightView::view_matrix(), column-major as glm stores it
  uint has_map;          // 0: no map (V = 1)
  uint perspective;
  int method;            // HS_METHOD_*
  int resolution;
  int layers;
  int stride;
  float scale;           // LightView: texels per unit (of tan angle, perspective)
  float center_x, center_y;
  float near_z, far_z;
  float receiver_bias;
  uint texel_offset;     // into HS_BINDING_LIGHT_TEXELS
  uint opaque_offset;    // into HS_BINDING_LIGHT_TEXELS (opaque_depth); HS_NO_OFFSET without meshes
  uint exact_offset;     // exact: where its CSR offsets start in HS_BINDING_LIGHT_EXACT
  uint exact_depth_at;   // exact: where its sorted depths start there (offsets index from it)
  float dom_layer_end[HS_MAX_K];  // texel::dom_layer_end(k, layers, exponent, 1)
  int type;              // HS_LIGHT_*
  float position_x, position_y, position_z;
  float direction_x, direction_y, direction_z;  // normalised, the way light travels
  float power;
  float color_r, color_g, color_b;
  float cos_half;        // spot: cos(spot_size / 2)
  float spot_blend;
  uint exact_t_at;       // exact: where its optical depths start in HS_BINDING_LIGHT_EXACT
  uint format;           // dc-plus: VisibilityMap::format
  float pad1;
};
HS_SHARED_SIZE(GpuLight, 224)

struct GpuHairObject {
  float color_r, color_g, color_b;
  float exponent1, exponent2;
  float pad0, pad1, pad2;
};
HS_SHARED_SIZE(GpuHairObject, 32)

struct GpuFrame {
  float eye_x, eye_y, eye_z;
  float view_x, view_y, view_z;  // the camera's viewing direction
  uint perspective;
  uint light_count;
  float ambient;
  float clip_start, clip_range;  // Blender's Z = clip_start + depth * clip_range
  uint has_hair;
  float resolve_cutoff;  // resolve_cutoff(Settings) (backend/shading.h)
  uint pad0, pad1, pad2;
};
HS_SHARED_SIZE(GpuFrame, 64)

// HS_BINDING_IMAGE: 8 floats per pixel.
#define HS_IMAGE_R 0       // premultiplied linear RGBA
#define HS_IMAGE_A 3
#define HS_IMAGE_DEPTH 4   // Blender's Z; kEmptyZ (camera_shading_shared.h) where nothing
#define HS_IMAGE_HAIR_ALPHA 5
#define HS_IMAGE_VISIBILITY 6
#define HS_IMAGE_STRIDE 8

#ifdef __cplusplus
}  // namespace hs::gpu
#endif

#endif  // HS_CAMERA_SHARED_H
