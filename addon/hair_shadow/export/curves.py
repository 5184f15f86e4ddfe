"""Curves objects (the hair curves of 3.3+), evaluated: after geometry nodes, in bulk.

Positions and curve_offset_data are already the library's CSR layout, so they are passed as they
come: two foreach_get calls (~60 M points/s measured), no per-curve loop.
"""
import numpy as np

from .. import compat
from ..core import hair as core_hair
from . import materials


def radius_attribute(curves, n_points):
    """Per-point `radius` (POINT, FLOAT) if the evaluated curves carry it, else None."""
    attribute = curves.attributes.get("radius")
    if attribute is None or attribute.domain != 'POINT' or attribute.data_type != 'FLOAT':
        return None
    radius = np.empty(n_points, dtype=np.float32)
    attribute.data.foreach_get("value", radius)
    return radius


def export_curves(obj, matrix_world):
    """A core HairData for an evaluated Curves object, or None when it has no points."""
    curves = obj.data
    n_points, n_curves = len(curves.points), len(curves.curves)
    if n_points == 0 or n_curves == 0:
        return None
    points = np.empty(n_points * 3, dtype=np.float32)
    compat.curves_positions(curves, points)
    offsets = np.empty(n_curves + 1, dtype=np.int32)
    compat.curves_offsets(curves, offsets)
    points = points.reshape(-1, 3)
    core_hair.check_csr(points, offsets)
    # Radius stays in object space: the library scales it with the transform (hairshadow.h).
    radius = radius_attribute(curves, n_points)
    points, offsets, radius = core_hair.drop_zero_length(points, offsets, radius)
    if len(offsets) < 2:
        return None
    material = materials.slot_material(obj, 0)
    hair_material, opacity, _ = materials.hair_material(material)
    return core_hair.HairData(name=obj.name, points=points, offsets=offsets, radius=radius,
                              default_radius=core_hair.DEFAULT_CURVES_RADIUS, opacity=opacity,
                              transform=np.asarray(matrix_world, dtype=np.float64), material=hair_material.fields())
