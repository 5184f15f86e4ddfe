#include "cpu/tile_program.h"

#include <algorithm>
#include <numeric>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/error.h"

namespace hs::cpu {

uint64_t TileScratch::memory_bytes() const {
  uint64_t n = 0;
  for (const TileThreadScratch& s : per_thread_)
    n += s.narrow.memory_bytes() + s.wide.memory_bytes() + s.by_texel.memory_bytes() +
         (s.texel_state.capacity() + s.lane_depth.capacity() + s.lane_b.capacity()) * sizeof(float);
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

void TileContext::count_texels() {
  const TileFragments& F = fragments_;
  uint32_t* begin = scratch_.texel_begin;
  // Counted into four tables in turn: a strand's consecutive segments meet the same texels, and
  // one table's increments then waited on each other through memory.
  uint32_t counts[4][kTileTexels] = {};
  size_t i = 0;
  for (; i + 4 <= F.count; i += 4)
    for (int w = 0; w < 4; ++w) ++counts[w][F.texel[i + size_t(w)] & TileFragments::kTexelMask];
  for (; i < F.count; ++i) ++counts[0][F.texel[i] & TileFragments::kTexelMask];
  begin[0] = 0;
  for (int l = 0; l < kTileTexels; ++l)
    begin[l + 1] = begin[l] + counts[0][l] + counts[1][l] + counts[2][l] + counts[3][l];
}

void TileContext::group() {
  // Stable counting sort by texel: a texel's fragments keep their order, so its sums do too.
  const TileFragments& F = fragments_;
  TileFragments& G = scratch_.by_texel;
  if (G.capacity() < F.count || G.wide() != F.wide()) G.reserve(std::max(F.count, F.capacity()), F.wide());
  if (!interleaved_) count_texels();
  const uint32_t* begin = scratch_.texel_begin;
  uint32_t cursor[kTileTexels];
  std::copy(begin, begin + kTileTexels, cursor);
  const bool wide = F.wide();
  for (size_t i = 0; i < F.count; ++i) {
    const uint32_t at = cursor[F.texel[i] & TileFragments::kTexelMask]++;
    G.texel[at] = F.texel[i];
    G.depth[at] = F.depth[i];
    G.b[at] = F.b[i];
    if (wide) G.a[at] = F.a[i], G.t[at] = F.t[i], G.segment[at] = F.segment[i];
  }
  G.count = F.count;
  grouped_ = true;
}

void TileContext::interleave(bool by_count) {
  // The same counting sort, into the interleaved layout of TexelRuns: a texel's fragments keep
  // their order, one row apart.
  const TileFragments& F = fragments_;
  interleaved_ = false;
  by_count_ = by_count;
  count_texels();  // texel_begin stays in texel order: group() reads it
  const uint32_t* begin = scratch_.texel_begin;
  uint8_t* const texel_of = scratch_.slot_texel;
  uint8_t* const slot_of = scratch_.texel_slot;
  if (by_count) {
    // Texels by fragment count, ties in texel order: a stable counting sort of the counts, or of
    // their top 8 bits where a count exceeds 255 (any order gives the same maps; this one fills
    // the lanes). std::sort of the 256 keys took half again the interleave's time.
    uint32_t most = 0;
    for (int l = 0; l < kTileTexels; ++l) most = std::max(most, begin[l + 1] - begin[l]);
    int shift = 0;
    while ((most >> shift) > 255u) ++shift;
    uint32_t next[257] = {};  // each key's first slot, after the prefix sum
    for (int l = 0; l < kTileTexels; ++l) ++next[((begin[l + 1] - begin[l]) >> shift) + 1];
    for (int k = 0; k < 256; ++k) next[k + 1] += next[k];
    for (int l = 0; l < kTileTexels; ++l) {
      const uint32_t s = next[(begin[l + 1] - begin[l]) >> shift]++;
      texel_of[s] = uint8_t(l), slot_of[l] = uint8_t(s);
    }
    uint32_t* const slot_begin = scratch_.slot_begin;
    slot_begin[0] = 0;
    for (int s = 0; s < kTileTexels; ++s) {
      const uint32_t l = texel_of[s];
      slot_begin[s + 1] = slot_begin[s] + (begin[l + 1] - begin[l]);
    }
    begin = slot_begin;
  }
  const int N = sweeps::lanes();
  uint32_t* row = scratch_.lane_row;
  row[0] = 0;
  for (int v = 0; v < kTileTexels / N; ++v) {
    uint32_t most = 0;
    for (int i = 0; i < N; ++i) most = std::max(most, begin[v * N + i + 1] - begin[v * N + i]);
    row[v + 1] = row[v] + most;
  }
  const size_t slots = size_t(row[kTileTexels / N]) * size_t(N);
  // Neighbouring texels have similar counts (texels by count closer ones), so little is padding;
  // a tile whose counts differ wildly is grouped instead, which needs none.
  if (slots > 3 * F.count + size_t(kTileTexels)) return;
  if (scratch_.lane_depth.size() < slots) scratch_.lane_depth.resize(slots), scratch_.lane_b.resize(slots);
  float* const depth = scratch_.lane_depth.data();
  float* const b = scratch_.lane_b.data();
  uint32_t slot[kTileTexels];  // each texel's next slot
  for (int l = 0; l < kTileTexels; ++l) {
    const int at = by_count ? int(slot_of[l]) : l;
    slot[l] = row[at / N] * uint32_t(N) + uint32_t(at % N);
  }
  for (size_t i = 0; i < F.count; ++i) {
    uint32_t& at = slot[F.texel[i] & TileFragments::kTexelMask];
    depth[at] = F.depth[i];
    b[at] = F.b[i];
    at += uint32_t(N);
  }
  lanes_ = N;
  interleaved_ = true;
}

namespace {

// Hands `work` the band [bx0, bx1) x [by0, by1) of a tile too dense for the buffer, rasterized on
// its own; halves it (rows first, then columns) until each part fits. One texel always fits: the
// buffer holds at least the tile's segment count.
void run_band(const SegmentRaster& raster, uint32_t tile, TileThreadScratch& s, TileFragments& buf, int bx0, int by0,
              int bx1, int by1, StageTimes& times, int raster_stage, TileWork& work, uint64_t& fragments) {
  const Clock::time_point t0 = Clock::now();
  if (rasterize_band_into(raster, tile, bx0, by0, bx1, by1, buf)) {
    fragments += buf.count;
    TileContext ctx(raster, tile, s, buf, bx0, by0, bx1, by1, times, t0);
    ctx.lap(raster_stage);
    work.run(ctx);
    return;
  }
  if (by1 - by0 > 1) {
    const int ym = by0 + (by1 - by0) / 2;
    run_band(raster, tile, s, buf, bx0, by0, bx1, ym, times, raster_stage, work, fragments);
    run_band(raster, tile, s, buf, bx0, ym, bx1, by1, times, raster_stage, work, fragments);
  } else if (bx1 - bx0 > 1) {
    const int xm = bx0 + (bx1 - bx0) / 2;
    run_band(raster, tile, s, buf, bx0, by0, xm, by1, times, raster_stage, work, fragments);
    run_band(raster, tile, s, buf, xm, by0, bx1, by1, times, raster_stage, work, fragments);
  } else {
    fail(Status::Internal, "a texel's fragments exceed the tile buffer");
  }
}

}  // namespace

TilePhaseResult run_tiles(const SegmentRaster& raster, TileScratch& scratch, bool wide, uint64_t buffer_budget,
                          const std::atomic<bool>* cancel, StageTimes& times, int raster_stage, TileWork& work) {
  const uint32_t n_tiles = raster.tile_count();
  const size_t threads = size_t(std::max(1, tbb::this_task_arena::max_concurrency()));
  const size_t per_fragment = wide ? TileFragments::kWideBytes : TileFragments::kNarrowBytes;
  // The buffers of every thread stay within the budget, but always hold one texel's fragments
  // (at most one per segment of the tile), so that a band of one texel fits.
  size_t most_entries = kTileTexels;
  const std::vector<uint32_t>& offsets = raster.tile_offsets();
  for (uint32_t t = 0; t < n_tiles; ++t) most_entries = std::max<size_t>(most_entries, offsets[t + 1] - offsets[t]);
  const size_t cap = std::max(most_entries, std::min<size_t>(scratch.max_fragments(),
                                                             buffer_budget / threads / per_fragment));
  std::vector<uint64_t> fragments(n_tiles, 0);
  std::vector<uint8_t> whole(n_tiles, 0);
  std::vector<uint32_t> largest(n_tiles, 0);
  const auto cancelled = [&] { return cancel && cancel->load(std::memory_order_relaxed); };
  tbb::parallel_for(tbb::blocked_range<uint32_t>(0, n_tiles, 1), [&](const tbb::blocked_range<uint32_t>& r) {
    for (uint32_t t = r.begin(); t != r.end(); ++t) {
      if (cancelled()) return;
      TileThreadScratch& s = scratch.local();
      TileFragments& buf = wide ? s.wide : s.narrow;
      if (buf.capacity() == 0 || buf.capacity() > cap) buf.reserve(std::min(TileScratch::kFirstFragments, cap), wide);
      const Clock::time_point t0 = Clock::now();
      bool fits = rasterize_tile_into(raster, t, buf);
      while (!fits && buf.capacity() < cap) {  // a denser tile than any before: grow, up to the cap
        buf.reserve(std::min(cap, buf.capacity() * 4), wide);
        fits = rasterize_tile_into(raster, t, buf);
      }
      const int tx0 = int(t % uint32_t(raster.tiles_x())) * kTileSize;
      const int ty0 = int(t / uint32_t(raster.tiles_x())) * kTileSize;
      const int tx1 = std::min(tx0 + kTileSize, raster.width()), ty1 = std::min(ty0 + kTileSize, raster.height());
      if (fits) {
        fragments[t] = buf.count;
        largest[t] = uint32_t(buf.count);
        whole[t] = 1;
        TileContext ctx(raster, t, s, buf, tx0, ty0, tx1, ty1, times, t0);
        ctx.lap(raster_stage);
        work.run(ctx);
      } else {
        times.add(raster_stage, std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count());
        run_band(raster, t, s, buf, tx0, ty0, tx1, ty1, times, raster_stage, work, fragments[t]);
      }
    }
  });
  if (cancelled()) fail(Status::Cancelled, "visibility build cancelled");
  TilePhaseResult res;
  res.fragments = std::accumulate(fragments.begin(), fragments.end(), uint64_t(0));
  for (uint32_t t = 0; t < n_tiles; ++t) {
    (whole[t] ? res.kept_tiles : res.fallback_tiles) += 1;
    res.largest_tile = std::max<size_t>(res.largest_tile, largest[t]);
  }
  return res;
}

}  // namespace hs::cpu
