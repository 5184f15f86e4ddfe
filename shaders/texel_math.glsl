// The per-texel math for the shaders: shaders/texel_math_shared.h, the text the CPU passes run too,
// reading the Gaussian CDF table from its binding (texel::gaussian_cdf_table(), uploaded by the
// host).
#ifndef HS_TEXEL_MATH_GLSL
#define HS_TEXEL_MATH_GLSL

#include "raster_shared.h"

layout(std430, set = 0, binding = HS_BINDING_CDF) readonly buffer CdfBuffer { float cdf_table[]; };

#include "texel_math_shared.h"

#endif  // HS_TEXEL_MATH_GLSL
