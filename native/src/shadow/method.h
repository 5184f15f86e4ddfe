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
  DcPlus = HS_METHOD_DC_PLUS,    // the DC family with named choices (dcplus_*); defaults: 8 Gaussian
                                 // clusters from quantile centres, 64 occupancy bits, 64 B, 3 passes
};

const char* method_name(Method m);
// Parses a name ("dc", "dc-fused", ...). Throws hs::Error(InvalidArgument) listing valid names.
Method parse_method(const std::string& name);
const std::vector<Method>& all_methods();
// Parses "dc,exact,depth" or "all".
std::vector<Method> parse_method_list(const std::string& list);

}  // namespace hs
