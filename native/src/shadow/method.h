// The shadow methods. Every one is built from the same light-view fragments.
#pragma once

#include <string>
#include <vector>

#include "enums_shared.h"

namespace hs {

// Numbered by shaders/enums_shared.h, which the shaders read too.
enum class Method {
  Dc = HS_METHOD_DC,             // density clustering, 4 passes: depth range, means, spread, histogram
                                 // (the paper)
  DcFused = HS_METHOD_DC_FUSED,  // the same model, spread from sum b d^2 in the mean pass: 3 passes
  Exact = HS_METHOD_EXACT,       // every fragment per texel, sorted and prefix-summed: the true T(s)
  Uniform = HS_METHOD_UNIFORM,   // N equal bins between the texel's z_min and z_max (the paper's comparison)
  Osm = HS_METHOD_OSM,           // opacity shadow maps: N slices over the global caster depth range
  Dom = HS_METHOD_DOM,           // deep opacity maps: front depth, then K layers measured from it
  Depth = HS_METHOD_DEPTH,       // a plain depth shadow map with PCF: the speed floor
  // Baselines from the literature (shadow/baseline_math.h; CPU only but occ, which both build):
  Occ = HS_METHOD_OCC,          // occupancy bits over [z_min, z_max] plus slab optical depths (Sintorn 2009)
  Avsm = HS_METHOD_AVSM,        // adaptive volumetric shadow map: N (depth, T) nodes (Salvi 2010)
  Moments = HS_METHOD_MOMENTS,  // power moments of depth, Hamburger bounds (MBOIT, Muenstermann 2018)
  Fom = HS_METHOD_FOM,          // Fourier opacity map: N Fourier coefficients (Jansen & Bavoil 2010)
  DcPlus = HS_METHOD_DC_PLUS,    // the DC family with named choices (dcplus_*); defaults: 8 Gaussian
                                 // clusters from quantile centres, 64 occupancy bits, 64 B, 3 passes
};

const char* method_name(Method m);
// Parses a name ("dc", "dc-fused", ...). Throws hs::Error(InvalidArgument) listing valid names.
Method parse_method(const std::string& name);
// The project's methods ("all"): what both backends build.
const std::vector<Method>& all_methods();
// The literature's baselines ("baselines"): the CPU builds them all, the Vulkan backend occ
// (Backend::supports); their lookups in the camera view run on the CPU.
const std::vector<Method>& baseline_methods();
bool is_baseline(Method m);
// Parses "dc,exact,depth", "all" or "baselines" (names and the two words may be mixed).
std::vector<Method> parse_method_list(const std::string& list);

}  // namespace hs
