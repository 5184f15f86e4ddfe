// The enums both languages number: hs::Method (shadow/method.h) and hs::LightType
// (core/light_view.h) take their values from these, and the shaders compare against them.
#ifndef HS_ENUMS_SHARED_H
#define HS_ENUMS_SHARED_H

#define HS_METHOD_DC 0
#define HS_METHOD_DC_FUSED 1
#define HS_METHOD_EXACT 2
#define HS_METHOD_UNIFORM 3
#define HS_METHOD_OSM 4
#define HS_METHOD_DOM 5
#define HS_METHOD_DEPTH 6
// The literature's baselines (CPU only: the Vulkan backend refuses them).
#define HS_METHOD_OCC 8
#define HS_METHOD_AVSM 9
#define HS_METHOD_MOMENTS 10
#define HS_METHOD_FOM 11
#define HS_METHOD_DC_PLUS 7

#define HS_LIGHT_TYPE_SUN 0
#define HS_LIGHT_TYPE_POINT 1
#define HS_LIGHT_TYPE_SPOT 2
#define HS_LIGHT_TYPE_AREA 3

#endif  // HS_ENUMS_SHARED_H
