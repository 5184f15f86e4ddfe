"""Evaluated meshes (and anything that converts to one: curves, surfaces, text, metaballs) as
triangles, in bulk with foreach_get. Geometry is cached per evaluated data-block within one
export, so instances share one read; each instance gets its own world matrix."""
import numpy as np

from .. import compat
from ..core.scene import MeshData
from . import materials

MESH_TYPES = {'MESH', 'CURVE', 'SURFACE', 'FONT', 'META'}


class MeshGeometry:
    """One evaluated mesh's arrays: positions, per-vertex normals (or None), and the triangle
    indices grouped by material slot."""

    def __init__(self, positions, normals, groups):
        self.positions, self.normals, self.groups = positions, normals, groups  # groups: {slot: indices}


def read_geometry(obj):
    """Triangulated arrays of an evaluated object, or None when it has no faces."""
    mesh = obj.to_mesh()  # a temporary copy of the evaluated geometry; freed below
    try:
        if mesh is None or len(mesh.polygons) == 0:
            return None
        triangles = compat.loop_triangles(mesh)
        n_vertices, n_triangles = len(mesh.vertices), len(triangles)
        positions = np.empty(n_vertices * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", positions)
        indices = np.empty(n_triangles * 3, dtype=np.int32)
        triangles.foreach_get("vertices", indices)
        slots = np.empty(n_triangles, dtype=np.int32)
        triangles.foreach_get("material_index", slots)
        normals = None
        if compat.any_smooth_face(mesh):
            normals = np.empty(n_vertices * 3, dtype=np.float32)
            compat.vertex_normals(mesh, normals)
            normals = normals.reshape(-1, 3)
        indices = indices.reshape(-1, 3)
        groups = {}
        for slot in np.unique(slots):
            groups[int(slot)] = np.ascontiguousarray(indices[slots == slot].ravel())
        return MeshGeometry(positions.reshape(-1, 3), normals, groups)
    finally:
        obj.to_mesh_clear()


def geometry_key(obj):
    """Instances of one mesh share its evaluated data; other types convert per object."""
    return ("data", obj.data.as_pointer()) if obj.type == 'MESH' and obj.data is not None else ("object", obj.as_pointer())


def export_mesh(obj, matrix_world, cache):
    """[core MeshData], one per material slot used, for an evaluated object at matrix_world."""
    key = geometry_key(obj)
    if key not in cache:
        cache[key] = read_geometry(obj)
    geometry = cache[key]
    if geometry is None:
        return []
    out = []
    for slot, indices in geometry.groups.items():
        color = materials.mesh_color(materials.slot_material(obj, slot))
        out.append(MeshData(name=f"{obj.name}[{slot}]", positions=geometry.positions, indices=indices,
                            normals=geometry.normals, transform=np.asarray(matrix_world, dtype=np.float64),
                            color=tuple(float(c) for c in color)))
    return out
