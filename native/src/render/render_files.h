// From renderer and visibility maps to files: the beauty and AOV channels of a render as one EXR
// (through io/exr_io, the only OpenEXR user), and a light's visibility map as a deep EXR.
#pragma once

#include <string>
#include <vector>

#include "io/exr_io.h"
#include "render/renderer.h"
#include "shadow/visibility_map.h"

namespace hs::render {

// Channels R, G, B, A (premultiplied beauty), Z, HairAlpha, HairVisibility, plus `attributes`
// and the render's timings as "hairshadow/..." attributes.
io::FlatImage render_image(const RenderOutput& out, std::vector<io::ExrAttribute> attributes);

// A visibility map as deep samples: per texel one volume sample per bin (Z = L, ZBack = R,
// A = 1 - exp(-B)), so that OpenEXR's deep compositing of uniform-density samples reproduces the
// map's piecewise-linear T(s) exactly; `exact` gives one point sample per fragment, `depth` one
// opaque sample, and a mesh's opaque depth one opaque sample. Z is light-view distance in world
// units; attributes record the method, near and far planes and the light view matrix.
io::DeepImage deep_visibility_image(const VisibilityMap& map);

// Transmittance at distance z of one pixel of a deep image, by OpenEXR's rules for compositing
// (point samples at Z <= z count whole; a volume sample counts the fraction of [Z, ZBack] in front
// of z with alpha 1 - (1 - A)^fraction). Used to round-trip test the export.
float deep_transmittance(const io::DeepImage& image, size_t pixel, float z);

}  // namespace hs::render
