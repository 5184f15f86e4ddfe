// dc-plus's tile program: its planned passes (shadow/method_plan.cpp) as sweeps over one tile's
// fragments, with the kernels of shaders/dc_plus_shared.h.
#pragma once

#include <memory>

#include "core/settings.h"
#include "cpu/tile_program.h"
#include "shadow/method_plan.h"
#include "shadow/visibility_map.h"

namespace hs::cpu {

// Pass i of `plan` is timed as stage i + 1; `after`, if any, runs once the tile's texels are
// final, as stage passes + 1 (the other methods' programs in cpu_backend.cpp do the same).
std::unique_ptr<TileWork> dc_plus_tiles(const MethodPlan& plan, const Settings& settings, VisibilityMap& map,
                                        TileWork* after);

}  // namespace hs::cpu
