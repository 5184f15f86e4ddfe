/*
 * hairshadow.h: the C API of the Hairshadow library (self-shadowed hair by density clustering).
 *
 * Contract, for every function below:
 *  - Handles are opaque. Passing NULL, an unknown handle, or a released one returns
 *    HS_ERROR_INVALID_ARGUMENT; it never crashes.
 *  - Every function returns an HSStatus. On failure, hsGetLastError() on the same thread returns
 *    the status and a message naming what was wrong. No exception, abort or exit ever leaves the
 *    library.
 *  - Input buffers are (pointer, byte stride, count, format) and are read during the call only:
 *    the library copies what it keeps, so NumPy arrays can be passed without conversion and freed
 *    afterwards.
 *  - Threads (the threading contract; docs/RELIABILITY.md has the reasons and the tests):
 *    - Different contexts, and the objects they made, are independent: calls on them may run
 *      concurrently from any threads. Functions that take no handle may be called at any time.
 *    - On one context, one call at a time. A call made while another thread is inside a call on
 *      the same context (e.g. hsContextSetInt during hsRender) is refused at once with
 *      HS_ERROR_INVALID_OPERATION and a message naming the call in progress; nothing waits and
 *      nothing changes. The exceptions are the next two.
 *    - hsContextCancel() may be called from any thread at any time, also while another thread is
 *      inside any call on that context; it asks a running hsBuildVisibility or hsRender to stop
 *      (that call returns HS_ERROR_CANCELLED). A cancel that arrives while no build or render is
 *      running has no effect on the next one (each build and render starts uncancelled).
 *    - hsContextRelease() may be called from any thread at any time. It returns at once: the
 *      handle is dead from then on (every later call with it is refused), a build or render
 *      running on it is cancelled and returns HS_ERROR_CANCELLED, and the context's memory is
 *      freed when the last call still running on it returns. A release never frees memory that
 *      a running call uses.
 *    - A visibility map or image may be read (hsVisibilityEvaluate, hsVisibilityGetStats,
 *      hsImageGet*) from several threads at once; its release follows the same rule as the
 *      context's (the handle dies at once, the memory goes when the last reader returns).
 *    - Handles are typed: a visibility or image handle passed where a context is expected (or any
 *      other mix-up) is refused with HS_ERROR_INVALID_ARGUMENT.
 *    - Rule for new functions: every entry point that reads or changes a context holds the API's
 *      per-context guard (ContextCall in hairshadow_api.cpp) for its whole body; every one that
 *      takes another handle holds a reference to it (acquire) for its whole body.
 *
 * Lifecycle: create a context -> add hair (and meshes) -> add lights -> set parameters ->
 * hsBuildVisibility() per light and method -> hsVisibilityEvaluate() at receiver points ->
 * release visibility maps and the context.
 */
#ifndef HAIRSHADOW_H
#define HAIRSHADOW_H

#include <stddef.h>
#include <stdint.h>

#if defined(HS_BUILDING_LIBRARY)
#define HS_API __attribute__((visibility("default")))
#else
#define HS_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* Enums are 32-bit in both languages; in C++ the fixed underlying type also makes any value a
 * caller passes (even an unknown one) well defined to read, so it can be refused cleanly. */
#ifdef __cplusplus
#define HS_ENUM(name) enum name : int32_t
#else
#define HS_ENUM(name) enum name
#endif

#define HS_VERSION_MAJOR 0
#define HS_VERSION_MINOR 1
#define HS_VERSION_PATCH 0
/* HS_VERSION_MAJOR * 10000 + HS_VERSION_MINOR * 100 + HS_VERSION_PATCH */
#define HS_VERSION 100

/* ---- Status and errors ------------------------------------------------------------------- */

typedef HS_ENUM(HSStatus) {
  HS_OK = 0,
  HS_ERROR_INVALID_ARGUMENT = 1,  /* bad value, handle, NaN input or unknown name */
  HS_ERROR_OUT_OF_MEMORY = 2,     /* allocation failed, or memory_limit_mb would be exceeded */
  HS_ERROR_UNSUPPORTED = 3,       /* backend or feature not available */
  HS_ERROR_INVALID_OPERATION = 4, /* call in the wrong order (e.g. a light index not added) */
  HS_ERROR_IO = 5,                /* file missing, truncated or corrupt */
  HS_ERROR_CANCELLED = 6,         /* hsContextCancel() interrupted the call */
  HS_ERROR_INTERNAL = 7           /* an unexpected failure inside the library (a bug) */
} HSStatus;

/* Returns the status of the most recent failed call on this thread (HS_OK if none since the last
 * query) and resets it. *message (if not NULL) receives its message, valid until the next failing
 * call on this thread. */
HS_API HSStatus hsGetLastError(const char** message);

/* Library version as HS_VERSION; compare with the header's HS_VERSION to detect drift. */
HS_API uint32_t hsGetVersion(void);
HS_API const char* hsGetVersionString(void);

/* ---- Struct-size check: bindings assert their struct mirrors have these sizes -------------- */

typedef HS_ENUM(HSStructType) {
  HS_STRUCT_BUFFER = 0,
  HS_STRUCT_HAIR_DESC = 1,
  HS_STRUCT_MESH_DESC = 2,
  HS_STRUCT_LIGHT_DESC = 3,
  HS_STRUCT_STATS = 4,
  HS_STRUCT_CAMERA_DESC = 5,
  HS_STRUCT_RENDER_DESC = 6,
  HS_STRUCT_RENDER_STATS = 7,
  HS_STRUCT_PARAMETER_INFO = 8
} HSStructType;

/* Size in bytes of the library's struct of that type, or 0 for an unknown type. */
HS_API size_t hsGetStructSize(HSStructType type);

/* ---- Buffers ------------------------------------------------------------------------------- */

typedef HS_ENUM(HSFormat) {
  HS_FORMAT_UNDEFINED = 0,
  HS_FORMAT_FLOAT = 1,   /* float32 */
  HS_FORMAT_FLOAT2 = 2,
  HS_FORMAT_FLOAT3 = 3,
  HS_FORMAT_FLOAT4 = 4,  /* read as FLOAT3, w ignored (e.g. TressFX positions) */
  HS_FORMAT_UINT32 = 10,
  HS_FORMAT_INT32 = 11   /* must be >= 0 */
} HSFormat;

/* A strided array. stride 0 means tightly packed. count 0 (and data NULL) means "absent". */
typedef struct HSBuffer {
  const void* data;
  size_t stride; /* bytes from one element to the next */
  size_t count;  /* elements */
  HSFormat format;
  uint32_t _pad0;
} HSBuffer;

/* ---- Context ------------------------------------------------------------------------------- */

typedef struct HSContextImpl* HSContext;
typedef struct HSVisibilityImpl* HSVisibility;

/* backend: "cpu", "vulkan" or "auto" (a discrete, else an integrated GPU through Vulkan where the
 * library has the Vulkan backend and the machine a device; else the CPU, saying so once on stderr). */
HS_API HSStatus hsContextCreate(const char* backend, HSContext* out_context);
/* Releases the context and everything it owns except visibility maps and images, which stay valid.
 * NULL is a no-op returning HS_OK. Safe from any thread at any time: a build or render running on
 * the context is cancelled, and the memory is freed when it returns (see the threading contract). */
HS_API HSStatus hsContextRelease(HSContext context);
/* The backend in use: "cpu" or "vulkan". The string is static. */
HS_API HSStatus hsContextGetBackend(HSContext context, const char** out_name);

/* Parameters by name: the HS_PARAMETERS_CONTEXT table below lists every name with its type,
 * default and range (README "Parameters" is generated from it). An INT parameter is set with
 * hsContextSetInt (hsContextSetFloat takes whole numbers only); a FLOAT one with hsContextSetFloat.
 * Out-of-range values are refused with HS_ERROR_INVALID_ARGUMENT, a message naming the parameter and
 * its range, and leave the parameter unchanged. */
HS_API HSStatus hsContextSetInt(HSContext context, const char* name, int64_t value);
HS_API HSStatus hsContextSetFloat(HSContext context, const char* name, float value);
HS_API HSStatus hsContextGetInt(HSContext context, const char* name, int64_t* out_value);
HS_API HSStatus hsContextGetFloat(HSContext context, const char* name, float* out_value);

/* ---- Parameter table: names, types, defaults and ranges, for bindings and UIs --------------- */

typedef HS_ENUM(HSParameterTable) {
  HS_PARAMETERS_CONTEXT = 0, /* the hsContextSet{Int,Float} parameters */
  HS_PARAMETERS_RENDER = 1   /* HSRenderDesc's numeric fields (there 0 in camera_filter and
                                oit_clusters means the default) */
} HSParameterTable;

typedef HS_ENUM(HSParameterType) { HS_PARAMETER_INT = 0, HS_PARAMETER_FLOAT = 1 } HSParameterType;

#define HS_PARAMETER_MIN_INCLUSIVE 1u /* min_value itself is accepted */
#define HS_PARAMETER_MAX_INCLUSIVE 2u /* max_value itself is accepted */

typedef struct HSParameterInfo {
  const char* name;        /* the strings are static: valid while the library is loaded */
  const char* units;       /* "" when unitless, e.g. "texels", "pixels", "MB" */
  const char* description; /* one line */
  HSParameterType type;
  uint32_t flags;          /* HS_PARAMETER_MIN_INCLUSIVE | HS_PARAMETER_MAX_INCLUSIVE */
  double default_value;    /* what a new context (or a zeroed HSRenderDesc field) uses */
  double min_value;        /* accepted values lie between min_value and max_value, the ends as */
  double max_value;        /* flags say; a FLOAT parameter compares as float, as it is stored */
} HSParameterInfo;

/* Entries in `table`; hsGetParameterInfo takes indices 0 .. count - 1 (the order is stable within
 * one library version). */
HS_API HSStatus hsGetParameterCount(HSParameterTable table, uint32_t* out_count);
HS_API HSStatus hsGetParameterInfo(HSParameterTable table, uint32_t index, HSParameterInfo* out_info);
/* The names of an INT parameter's values min_value, min_value + 1, ..., max_value, '|'-separated
 * ("uniform|quantile" for dcplus_init: 0 is "uniform"), for a UI's menu; "" where the parameter's
 * values are plain numbers. The string is static. hsContextSetInt takes the numbers only. */
HS_API HSStatus hsGetParameterChoices(HSParameterTable table, uint32_t index, const char** out_choices);

/* Removes all hair, meshes and lights. */
HS_API HSStatus hsContextClearScene(HSContext context);

/* Object -> world transforms (HSHairDesc, HSMeshDesc, and the scene file's "transform" keys alike):
 * points by the affine transform M (column-major, bottom row 0, 0, 0, 1); radii are in the hair
 * object's space and scale with the object, by cbrt(|det|) of M's 3x3 part (its uniform scale, so
 * a Blender object scaled 2x has strands twice as thick); normals by the inverse transpose; a
 * mirroring M (det < 0) reverses triangle winding, keeping it in agreement with the normals. */

/* One hair object. Strand s owns points [offsets[s], offsets[s+1]). */
typedef struct HSHairDesc {
  HSBuffer points;         /* FLOAT3 or FLOAT4, object space */
  HSBuffer strand_offsets; /* UINT32 or INT32, strand count + 1 entries, first 0, last = points */
  HSBuffer radius;         /* FLOAT per point, object space, or absent (default_radius) */
  HSBuffer opacity;        /* FLOAT per point or per strand, or absent (default_opacity) */
  HSBuffer color;          /* FLOAT3 per point or per strand, or absent */
  float default_radius;    /* object space, as radius; used when radius is absent */
  float default_opacity;   /* [0, 1]; used when opacity is absent */
  float transform[16];     /* object -> world, column-major; all zeros means identity */
  /* Material, as Cycles' Principled Hair BSDF: use_melanin 0 takes `base_color`, 1 takes the melanin
   * concentrations (plus tint). A zeroed material is replaced by the defaults (brown, roughness 0.3,
   * opacity and radius scale 1). */
  int32_t use_melanin;
  float base_color[3];     /* linear RGB, the colour when use_melanin is 0 */
  float melanin;           /* [0, 1] */
  float melanin_redness;   /* [0, 1] */
  float tint[3];
  float roughness;         /* [0, 1] */
  float radial_roughness;  /* [0, 1] */
  float opacity_scale;     /* multiplies the strand opacity, [0, 1] */
  float radius_scale;      /* multiplies the strand radius, > 0 */
} HSHairDesc;

/* Copies the hair in. Refuses NaN/Inf coordinates, bad offsets and out-of-range values with a
 * message naming the strand or point. Strands with 0 or 1 point are kept (they cast nothing). */
HS_API HSStatus hsContextAddHair(HSContext context, const HSHairDesc* desc, uint32_t* out_id);

/* An opaque triangle mesh. It casts shadows in every method: V is 0 behind it (from mesh_bias
 * behind its surface on). */
typedef struct HSMeshDesc {
  HSBuffer positions;  /* FLOAT3 or FLOAT4, object space */
  HSBuffer indices;    /* UINT32 or INT32, 3 per triangle */
  float transform[16]; /* object -> world, column-major; all zeros means identity */
  HSBuffer normals;    /* FLOAT3 per vertex, or absent (flat shading) */
  float color[3];      /* linear base colour; all zeros means the default grey 0.8 */
  uint32_t _pad0;
} HSMeshDesc;

HS_API HSStatus hsContextAddMesh(HSContext context, const HSMeshDesc* desc, uint32_t* out_id);

typedef HS_ENUM(HSLightType) { HS_LIGHT_SUN = 0, HS_LIGHT_POINT = 1, HS_LIGHT_SPOT = 2, HS_LIGHT_AREA = 3 } HSLightType;

/* A light. The view is fitted to the casters: orthographic along `direction` for a sun,
 * perspective from `position` for point, spot and area lights. */
typedef struct HSLightDesc {
  HSLightType type;
  int32_t shadow_resolution; /* texels per side; 0 = the context's shadow_resolution */
  float position[3];         /* world; point, spot, area */
  float direction[3];        /* the way light travels; sun, spot, area */
  float color[3];            /* linear RGB */
  float power;               /* Blender's units: W for point/spot/area, W/m^2 (irradiance) for sun */
  float spot_size;           /* radians, full cone angle */
  float spot_blend;          /* [0, 1] */
  float angle;               /* sun angular diameter, radians */
  float size;                /* area light / soft radius, world units */
} HSLightDesc;

/* Appends a light; *out_index (if not NULL) receives its index for hsBuildVisibility(). */
HS_API HSStatus hsContextAddLight(HSContext context, const HSLightDesc* desc, uint32_t* out_index);

/* Per-object ray visibility, as Cycles' visible_camera / visible_shadow: `flags` is a combination of
 * HS_VISIBLE_CAMERA (drawn in the camera view) and HS_CAST_SHADOW (a caster in the light views).
 * Objects start with both. `id` is the one hsContextAddHair / hsContextAddMesh returned. */
typedef HS_ENUM(HSObjectKind) { HS_OBJECT_HAIR = 0, HS_OBJECT_MESH = 1 } HSObjectKind;
#define HS_VISIBLE_CAMERA 1u
#define HS_CAST_SHADOW 2u
HS_API HSStatus hsContextSetObjectVisibility(HSContext context, HSObjectKind kind, uint32_t id, uint32_t flags);

/* Per-light overrides by name: "kernel_width" (shadow softness in texels; 0 = the context's). */
HS_API HSStatus hsContextSetLightFloat(HSContext context, uint32_t light_index, const char* name, float value);

/* ---- Incremental frames: changing a scene in place ---------------------------------------------
 *
 * A context keeps each light's visibility map from one hsRender to the next and reuses it while
 * everything it depends on is unchanged: the light's view fields (type, position, direction,
 * shadow_resolution, kernel_width), the parameters (all but "threads"), the shadow method, and the
 * shadow casters (every casting hair object's points, radii and opacities with its material's
 * radius and opacity scale applied, and every casting mesh). So a camera-only change re-runs only
 * the camera view; a light change rebuilds that light's map; a change to a caster rebuilds every
 * light's map (each light's view is fitted to all casters), while a change that casts nothing (a
 * hair colour, roughness, a mesh colour, an object with HS_CAST_SHADOW off) rebuilds none.
 * HSRenderStats says which maps were reused. Images are the same as a fresh context's: builds are
 * deterministic. The maps kept are those of the last frames (up to 2 per light plus 2), freed with
 * the context or by hsContextDropMaps. */

/* Replaces hair object `id`'s strands and material (as hsContextAddHair reads them); its
 * visibility flags stay. The same checks as hsContextAddHair; on failure the object is unchanged. */
HS_API HSStatus hsContextUpdateHair(HSContext context, uint32_t id, const HSHairDesc* desc);
/* Replaces mesh `id`'s geometry and colour (as hsContextAddMesh reads them); its flags stay. */
HS_API HSStatus hsContextUpdateMesh(HSContext context, uint32_t id, const HSMeshDesc* desc);
/* Removes an object: it draws and casts nothing from then on. Ids are never reused; other objects
 * keep theirs. Updating, or removing again, a removed id is HS_ERROR_INVALID_OPERATION. */
HS_API HSStatus hsContextRemoveObject(HSContext context, HSObjectKind kind, uint32_t id);
/* Replaces light `light_index` (its kernel_width override stays). */
HS_API HSStatus hsContextUpdateLight(HSContext context, uint32_t light_index, const HSLightDesc* desc);
/* Removes light `light_index`; the lights after it move down one index. */
HS_API HSStatus hsContextRemoveLight(HSContext context, uint32_t light_index);
/* Frees the kept maps (the next hsRender builds every map and redoes the camera view's eye-space work). */
HS_API HSStatus hsContextDropMaps(HSContext context);

/* Asks a build or render running on another thread to stop; that call returns HS_ERROR_CANCELLED.
 * Safe from any thread at any time (see the threading contract at the top). */
HS_API HSStatus hsContextCancel(HSContext context);

/* ---- Visibility maps ----------------------------------------------------------------------- */

/* Builds light `light_index`'s visibility map with `method`: "dc" (density clustering), "dc-fused",
 * "exact", "uniform", "osm", "dom", "depth" or "dc-plus" (the DC family's choices, the dcplus_*
 * parameters), or one of the literature's baselines "occ", "avsm", "moments", "fom" (on the CPU;
 * the Vulkan backend builds occ only). Errors: an empty scene, a light inside the hair, an
 * unknown method, a memory limit, cancellation. */
HS_API HSStatus hsBuildVisibility(HSContext context, uint32_t light_index, const char* method,
                                  HSVisibility* out_visibility);
HS_API HSStatus hsVisibilityRelease(HSVisibility visibility);

/* Transmittance V in [0, 1] at world points (FLOAT3 or FLOAT4), written to out[i * out_stride]
 * (out_stride in floats; 0 means 1). Points off the map are unshadowed (V = 1); NaN points are
 * refused. */
HS_API HSStatus hsVisibilityEvaluate(HSVisibility visibility, const HSBuffer* points, float* out, size_t out_stride);

#define HS_MAX_PASSES 16

typedef struct HSPassStats {
  char name[32];
  double ms;
  int32_t geometry; /* 1 for a rasterization of every segment */
  uint32_t _pad0;
} HSPassStats;

typedef struct HSStats {
  char method[16];
  char backend[16];
  int32_t resolution;
  int32_t geometry_passes;
  int32_t pass_count;        /* entries used in passes[] */
  uint32_t _pad0;
  HSPassStats passes[HS_MAX_PASSES];
  double build_ms;           /* all stages, setup included */
  double bytes_per_texel;    /* stored lookup data */
  uint64_t fragments;        /* per geometry pass */
  uint64_t peak_bytes;       /* largest working set of the build */
} HSStats;

HS_API HSStatus hsVisibilityGetStats(HSVisibility visibility, HSStats* out_stats);

/* ---- Camera and rendering -------------------------------------------------------------------- */

typedef HS_ENUM(HSCameraType) { HS_CAMERA_PERSPECTIVE = 0, HS_CAMERA_ORTHOGRAPHIC = 1 } HSCameraType;
typedef HS_ENUM(HSSensorFit) { HS_SENSOR_FIT_AUTO = 0, HS_SENSOR_FIT_HORIZONTAL = 1, HS_SENSOR_FIT_VERTICAL = 2 } HSSensorFit;

/* Blender's camera: looks down its local -Z with +Y up; framing as BKE_camera_params does. */
typedef struct HSCameraDesc {
  HSCameraType type;
  HSSensorFit sensor_fit;
  float camera_to_world[16]; /* column-major (Blender's matrix_world, transposed to columns) */
  float lens_mm;
  float sensor_width_mm;
  float sensor_height_mm;
  float ortho_scale;
  float shift_x, shift_y;    /* in units of the sensor-fit dimension */
  float clip_start, clip_end;
} HSCameraDesc;

HS_API HSStatus hsContextSetCamera(HSContext context, const HSCameraDesc* desc);

/* Ranges of the numeric fields: the HS_PARAMETERS_RENDER table, but camera_strand_step's (a preview's
 * choice, not a render setting: its range is in its comment). */
typedef struct HSRenderDesc {
  int32_t width, height;
  const char* shadow_method; /* NULL = "dc" */
  const char* oit;           /* "clustered" (eye-space clustering), "sorted" (reference); NULL = clustered */
  float ambient;             /* fraction of the lit colour added unshadowed */
  float camera_filter;       /* strand prefilter sigma in pixels; 0 = 0.5 */
  int32_t oit_clusters;      /* 0 = 4 */
  /* A preview's cost (added in 0.1 where the struct had padding): the camera view draws every n-th
   * strand of each object, each n times as wide, so about the same coverage with 1/n of the
   * fragments; shadows are still cast by every strand. 0 or 1 = every strand; at most 64. */
  int32_t camera_strand_step;
} HSRenderDesc;

typedef struct HSImageImpl* HSImage;

/* Renders the context's scene. Honours hsContextCancel() (HS_ERROR_CANCELLED). */
HS_API HSStatus hsRender(HSContext context, const HSRenderDesc* desc, HSImage* out_image);
HS_API HSStatus hsImageRelease(HSImage image);
HS_API HSStatus hsImageGetSize(HSImage image, int32_t* out_width, int32_t* out_height);
/* Copies a channel, rows top to bottom: "rgba" (4 floats per pixel, linear premultiplied), "depth"
 * (camera distance; 1e10 where nothing), "hair_alpha", "visibility" (1 = unshadowed). `count` is
 * the capacity of `out` in floats and must be at least the channel's size. */
HS_API HSStatus hsImageGetChannel(HSImage image, const char* name, float* out, size_t count);

typedef struct HSRenderStats {
  double shadow_ms;   /* all lights' visibility maps (built this frame; reused ones cost 0) */
  double camera_ms;   /* meshes, hair in the camera view, compositing */
  uint64_t camera_fragments;
  int32_t lights;
  uint32_t camera_on_device; /* 1: the camera view ran on the Vulkan device, 0: on the CPU */
  /* Incremental frames (appended in 0.1; older bindings see a prefix of the struct): */
  int32_t maps_reused;       /* lights whose map the context kept from an earlier hsRender */
  int32_t maps_built;        /* lights whose map this hsRender built */
  uint64_t reused_lights;    /* bit l set: light l's map was reused (lights 0..63) */
} HSRenderStats;

HS_API HSStatus hsImageGetStats(HSImage image, HSRenderStats* out_stats);

/* The frame's stage timings, in the order they ran: the light maps ("shadow 0 (dc)", "shadow 0
 * (reused)"), the renderer's own setup ("prepare hair", "mesh gather") and the camera view's stages
 * ("meshes", "hair setup", the eye-space passes as "eye <pass>", "composite"). Writes up to
 * `capacity` entries to `out` (names cut to 31 characters; `geometry` is 0) and the frame's entry
 * count to *out_count; out may be NULL when capacity is 0, to ask for the count. (Added in 0.1.) */
HS_API HSStatus hsImageGetTimings(HSImage image, HSPassStats* out, uint32_t capacity, uint32_t* out_count);

#ifdef __cplusplus
}
#endif

#endif /* HAIRSHADOW_H */
