"""Strand arrays for the library: from co_hair blocks and from CSR curves, plus Cycles' radius
profile for particle hair. No bpy; everything is vectorised over points.

Layout everywhere: points (n, 3) float32 and offsets (strands + 1) uint32, strand s owning points
[offsets[s], offsets[s + 1]) — the library's HSHairDesc and Blender's curve_offset_data alike.
"""
from dataclasses import dataclass, field

import numpy as np

# Cycles' radius for Curves without a `radius` attribute (intern/cycles/blender/curves.cpp).
DEFAULT_CURVES_RADIUS = 0.005


@dataclass
class HairData:
    """One hair object ready for hsContextAddHair."""
    name: str
    points: np.ndarray                   # (n, 3) float32, object space (world space when transform is None)
    offsets: np.ndarray                  # (strands + 1,) uint32
    radius: np.ndarray = None            # (n,) float32 per point, in the points' space; None = default_radius
    default_radius: float = DEFAULT_CURVES_RADIUS  # radii scale with `transform` (hairshadow.h)
    opacity: float = 1.0                 # per strand opacity of the material
    transform: np.ndarray = None         # (4, 4) row-major object -> world; None = identity
    material: dict = field(default_factory=dict)  # HSHairDesc material fields (materials.HairMaterial.fields())
    visible_camera: bool = True          # Cycles' ray visibility
    casts_shadow: bool = True

    @property
    def strand_count(self):
        return len(self.offsets) - 1

    @property
    def segment_count(self):
        return int(len(self.points) - self.strand_count) if self.strand_count else 0


def empty_strands():
    return np.zeros((0, 3), np.float32), np.zeros(1, np.uint32)


def strands_from_blocks(blocks, points_per_strand):
    """Strands from co_hair output: `blocks` holds points_per_strand points per strand, flat (n * P, 3).

    co_hair writes (0, 0, 0) for every step it has no path cache for: whole strands that
    display_percentage hides (interleaved among parents, or the uncached tail of the children) and
    the tail of paths shorter than the step count. Trailing all-zero points are cut and strands left
    with fewer than two points are dropped. A point exactly at the world origin in the middle of a
    strand is kept; one at its tail is taken for "no data" (the only ambiguity, and a measure-zero one).
    """
    if points_per_strand < 1 or len(blocks) == 0:
        return empty_strands()
    p = np.asarray(blocks, dtype=np.float32).reshape(-1, points_per_strand, 3)
    valid = np.any(p != 0.0, axis=2)                                        # (n, P)
    if points_per_strand >= 2 and valid[:, -1].all():
        # Every strand reaches its last step (the usual case): all kept, whole (no gather).
        offsets = np.arange(len(p) + 1, dtype=np.uint32) * np.uint32(points_per_strand)
        return np.ascontiguousarray(p.reshape(-1, 3)), offsets
    # Length = index of the last valid point + 1 (0 for an all-zero strand).
    last = points_per_strand - np.argmax(valid[:, ::-1], axis=1)
    length = np.where(valid.any(axis=1), last, 0)
    keep_strand = length >= 2
    length = length[keep_strand]
    p = p[keep_strand]
    mask = np.arange(points_per_strand)[None, :] < length[:, None]
    offsets = np.zeros(len(length) + 1, np.uint32)
    np.cumsum(length, out=offsets[1:])
    return np.ascontiguousarray(p[mask]), offsets


def _row_norms(d):
    """np.linalg.norm(d, axis=1) of (n, 3) rows, the same bits (its sum is x*x + y*y, then + z*z,
    in d's precision) without its (n, 3) temporaries: 2-3x faster on 200K rows."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    return np.sqrt(x * x + y * y + z * z)


def drop_zero_length(points, offsets, radius=None):
    """Removes strands of zero total length (hair_length 0, collapsed curves): they draw and cast
    nothing, and the library refuses a scene whose only hair is such strands. Returns (points,
    offsets, radius) with radius None when given None."""
    counts = np.diff(offsets.astype(np.int64))
    if len(points) == 0 or len(counts) == 0:
        return points, offsets, radius
    # A strand's length (a sum of non-negative segment lengths) is > 0 exactly when one of its
    # segments is, and NaN when one is NaN (then it is dropped): no float64 sum needed.
    seg = np.zeros(len(points), np.float32)
    seg[1:] = _row_norms(np.diff(points, axis=0))
    starts = offsets[:-1].astype(np.int64)
    nonempty = counts > 0
    seg[starts[nonempty]] = 0.0  # no segment into a root
    keep = np.zeros(len(counts), bool)
    keep[nonempty] = np.logical_or.reduceat(seg > 0.0, starts[nonempty])
    nan = np.isnan(seg)
    if nan.any():
        keep[nonempty] &= ~np.logical_or.reduceat(nan, starts[nonempty])
    if keep.all():
        return points, offsets, radius
    point_keep = np.repeat(keep, counts)
    new_offsets = np.zeros(int(keep.sum()) + 1, offsets.dtype)
    np.cumsum(counts[keep], out=new_offsets[1:])
    return (np.ascontiguousarray(points[point_keep]), new_offsets,
            None if radius is None else np.ascontiguousarray(radius[point_keep]))


def arc_length_time(points, offsets):
    """Per point, the fraction of its strand's length from the root (0 at the root, 1 at the tip; 0
    throughout a zero-length strand)."""
    n = len(points)
    if n == 0:
        return np.zeros(0, np.float32)
    starts = offsets[:-1].astype(np.int64)
    counts = np.diff(offsets).astype(np.int64)
    seg = np.zeros(n, np.float64)
    seg[1:] = _row_norms(np.diff(points.astype(np.float64), axis=0))
    seg[starts[counts > 0]] = 0.0                                           # no segment into a root
    cum = np.cumsum(seg)
    strand_of_point = np.repeat(np.arange(len(counts)), counts)
    base = cum[starts[counts > 0]]
    base_per_point = np.repeat(base, counts[counts > 0])
    along = cum - base_per_point
    total = np.zeros(len(counts), np.float64)
    ends = starts + counts - 1
    total[counts > 0] = along[ends[counts > 0]]
    total_pp = total[strand_of_point]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(total_pp > 0.0, along / total_pp, 0.0)
    return np.clip(t, 0.0, 1.0).astype(np.float32)


def particle_radius(points, offsets, root_radius, tip_radius, shape, radius_scale, close_tip, scale=1.0):
    """Per-point radius of legacy particle hair, as Cycles computes it (shaperadius() in
    intern/cycles/blender/curves.cpp): radius_scale / 2 times root and tip, blended by the arc-length
    time with the shape exponent, zero at the tip with close_tip. `scale` is the object's uniform
    scale (co_hair points are world space, the radius is object space)."""
    half = 0.5 * radius_scale * scale
    root, tip = half * root_radius, half * tip_radius
    r = 1.0 - arc_length_time(points, offsets).astype(np.float64)
    if shape < 0.0:
        r = np.power(r, 1.0 + shape)
    elif shape > 0.0:
        r = np.power(r, 1.0 / max(1.0 - shape, 1e-6))
    radius = r * (root - tip) + tip
    if close_tip and len(offsets) > 1:
        ends = offsets[1:].astype(np.int64) - 1
        radius[ends[np.diff(offsets) > 0]] = 0.0
    return radius.astype(np.float32)


def uniform_scale(matrix):
    """The uniform scale a 4x4 (row-major) applies: |det|^(1/3) of its 3x3 part."""
    m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
    return float(abs(np.linalg.det(m[:3, :3])) ** (1.0 / 3.0))


def check_csr(points, offsets):
    """Raises ValueError unless offsets are a CSR layout over points (the library checks again)."""
    if offsets.ndim != 1 or len(offsets) < 1 or offsets[0] != 0 or offsets[-1] != len(points):
        raise ValueError(f"curve offsets must start at 0 and end at the point count {len(points)}")
    if np.any(np.diff(offsets.astype(np.int64)) < 0):
        raise ValueError("curve offsets decrease")
