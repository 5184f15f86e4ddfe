// The tile programs of the literature's baselines (occ, avsm, moments, fom): the CPU's only
// implementation of them. Run by run_method_tiles (cpu/cpu_backend.cpp) like every method's.
#pragma once

#include <memory>

#include "core/settings.h"
#include "cpu/tile_program.h"
#include "shadow/method_plan.h"
#include "shadow/visibility_map.h"

namespace hs::cpu {

// The tile work of baseline `plan.method`, writing `map` (allocated in the plan's layout);
// `after`, if any, runs per tile once its texels are final, as stage passes.size() + 1.
std::unique_ptr<TileWork> make_baseline_tiles(const MethodPlan& plan, const Settings& settings, VisibilityMap& map,
                                              TileWork* after);

}  // namespace hs::cpu
