#include "cpu/tile_program.h"

#include <numeric>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/error.h"

namespace hs::cpu {

uint64_t TileScratch::memory_bytes() const {
  uint64_t n = 0;
  for (const TileThreadScratch& s : per_thread_)
    n += s.narrow.memory_bytes() + s.wide.memory_bytes() + s.texel_state.capacity() * sizeof(float);
  return n;
}

StageTimes::StageTimes(std::vector<std::string> names) : names_(std::move(names)) {
  if (names_.size() > size_t(kMaxStages)) fail(Status::Internal, "too many tile stages");
}

void StageTimes::report(double wall_ms, const std::vector<bool>& geometry, BuildStats& stats) const {
  int64_t total = 0;
  for (int i = 0; i < count(); ++i) total += ns_[size_t(i)].load();
  for (int i = 0; i < count(); ++i) {
    const double core_ms = double(ns_[size_t(i)].load()) * 1e-6;
    const double share = total > 0 ? double(ns_[size_t(i)].load()) / double(total) : 1.0 / double(count());
    const bool geo = size_t(i) < geometry.size() && geometry[size_t(i)];
    stats.passes.push_back({names_[size_t(i)], wall_ms * share, geo, core_ms});
  }
}

TilePhaseResult run_tiles(const SegmentRaster& raster, TileScratch& scratch, bool wide, uint64_t buffer_budget,
                          const std::atomic<bool>* cancel, StageTimes& times, int raster_stage, TileWork& work) {
  const uint32_t n_tiles = raster.tile_count();
  const size_t threads = size_t(std::max(1, tbb::this_task_arena::max_concurrency()));
  const size_t per_fragment = wide ? TileFragments::kWideBytes : TileFragments::kNarrowBytes;
  // The buffers of every thread stay within the budget; under it, at least one tile's worth.
  const size_t cap = std::max<size_t>(kTileTexels, std::min<size_t>(scratch.max_fragments(),
                                                                    buffer_budget / threads / per_fragment));
  std::vector<uint64_t> fragments(n_tiles, 0);
  std::vector<uint8_t> kept(n_tiles, 0);
  std::vector<uint32_t> largest(n_tiles, 0);
  const auto cancelled = [&] { return cancel && cancel->load(std::memory_order_relaxed); };
  tbb::parallel_for(tbb::blocked_range<uint32_t>(0, n_tiles, 1), [&](const tbb::blocked_range<uint32_t>& r) {
    for (uint32_t t = r.begin(); t != r.end(); ++t) {
      if (cancelled()) return;
      TileThreadScratch& s = scratch.local();
      TileFragments& buf = wide ? s.wide : s.narrow;
      if (buf.capacity() == 0 || buf.capacity() > cap) buf.reserve(std::min(TileScratch::kFirstFragments, cap), wide);
      TileContext ctx(raster, t, s, buf, false, times);
      bool fits = rasterize_tile_into(raster, t, buf);
      while (!fits && buf.capacity() < cap) {  // a denser tile than any before: grow, up to the cap
        buf.reserve(std::min(cap, buf.capacity() * 4), wide);
        fits = rasterize_tile_into(raster, t, buf);
      }
      if (fits) {
        fragments[t] = buf.count;
        largest[t] = uint32_t(buf.count);
      } else {
        uint64_t n = 0;
        raster.rasterize_tile(t, [&](const Fragment&) { ++n; });
        fragments[t] = n;
      }
      kept[t] = fits;
      ctx.keep(fits);
      ctx.lap(raster_stage);
      work.run(ctx);
    }
  });
  if (cancelled()) fail(Status::Cancelled, "visibility build cancelled");
  TilePhaseResult res;
  res.fragments = std::accumulate(fragments.begin(), fragments.end(), uint64_t(0));
  for (uint32_t t = 0; t < n_tiles; ++t) {
    (kept[t] ? res.kept_tiles : res.fallback_tiles) += 1;
    res.largest_tile = std::max<size_t>(res.largest_tile, largest[t]);
  }
  return res;
}

}  // namespace hs::cpu
