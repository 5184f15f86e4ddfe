"""A frame's scene as plain arrays and values, and submitting it to a native context. No bpy.

The exporter (export/) fills a SceneData from the depsgraph on Blender's thread; submit() hands it
to the library. Matrices are 4x4 row-major NumPy arrays (mathutils order); native.matrix16 turns
them into the library's column-major floats.
"""
from dataclasses import dataclass, field

import numpy as np

from .. import native

BLACK = (1e-6, 1e-6, 1e-6)  # the darkest colour the library does not take for "unset"


@dataclass
class MeshData:
    name: str
    positions: np.ndarray             # (n, 3) float32, object space
    indices: np.ndarray               # (3 t,) uint32
    normals: np.ndarray = None        # (n, 3) float32 per vertex, or None for flat shading
    transform: np.ndarray = None      # (4, 4) row-major object -> world
    color: tuple = (0.8, 0.8, 0.8)    # linear RGB
    visible_camera: bool = True       # Cycles' ray visibility
    casts_shadow: bool = True

    @property
    def triangle_count(self):
        return len(self.indices) // 3


@dataclass
class LightData:
    name: str
    type: int                         # native.LightType
    position: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (0.0, 0.0, -1.0)  # the way light travels
    color: tuple = (1.0, 1.0, 1.0)
    power: float = 10.0               # W (point, spot, area) or W/m^2 (sun)
    shadow_resolution: int = 0        # 0 = the context's
    softness: float = 0.0             # shadow filter width in texels; 0 = the context's kernel_width
    spot_size: float = 0.785398
    spot_blend: float = 0.15
    angle: float = 0.0
    size: float = 0.0


@dataclass
class CameraData:
    camera_to_world: np.ndarray       # (4, 4) row-major, scale removed (Blender renders that way)
    type: int = native.CameraType.PERSPECTIVE
    sensor_fit: int = native.SensorFit.AUTO
    lens_mm: float = 50.0
    sensor_width_mm: float = 36.0
    sensor_height_mm: float = 24.0
    ortho_scale: float = 7.3142
    shift_x: float = 0.0
    shift_y: float = 0.0
    clip_start: float = 0.1
    clip_end: float = 100.0


@dataclass
class SceneData:
    width: int
    height: int
    camera: CameraData = None
    hair: list = field(default_factory=list)      # [hair.HairData]
    meshes: list = field(default_factory=list)    # [MeshData]
    lights: list = field(default_factory=list)    # [LightData]
    background: tuple = None          # linear RGB behind everything, or None for a transparent film
    warnings: list = field(default_factory=list)  # what the exporter could not express

    @property
    def strand_count(self):
        return sum(h.strand_count for h in self.hair)

    @property
    def segment_count(self):
        return sum(h.segment_count for h in self.hair)

    @property
    def point_count(self):
        return sum(len(h.points) for h in self.hair)

    @property
    def triangle_count(self):
        return sum(m.triangle_count for m in self.meshes)

    @property
    def is_empty(self):
        """Nothing the library could draw (it refuses a scene with neither hair nor meshes)."""
        return not any(h.strand_count for h in self.hair) and not any(m.triangle_count for m in self.meshes)

    def summary(self):
        return (f"{self.strand_count} strands, {self.segment_count} segments, {self.triangle_count} triangles, "
                f"{len(self.lights)} lights")


def remove_scale(matrix):
    """The matrix with its 3x3 columns normalised: Blender renders a scaled camera unscaled."""
    m = np.array(matrix, dtype=np.float64).reshape(4, 4)
    lengths = np.linalg.norm(m[:3, :3], axis=0)
    m[:3, :3] /= np.where(lengths > 0.0, lengths, 1.0)
    return m


def submit(context, scene):
    """Adds the scene's hair, meshes, lights and camera to a native context."""
    for h in scene.hair:
        if h.strand_count == 0:
            continue
        hair_id = context.add_hair(h.points, h.offsets, radius=h.radius, default_radius=h.default_radius,
                                   default_opacity=h.opacity, transform=h.transform, material=h.material)
        if not (h.visible_camera and h.casts_shadow):
            context.set_object_visibility(native.ObjectKind.HAIR, hair_id, h.visible_camera, h.casts_shadow)
    for m in scene.meshes:
        if m.triangle_count == 0:
            continue
        # HSMeshDesc reads an all-zero colour as "default grey": keep black black.
        color = m.color if any(c > 0.0 for c in m.color) else BLACK
        mesh_id = context.add_mesh(m.positions, m.indices, normals=m.normals, transform=m.transform, color=color)
        if not (m.visible_camera and m.casts_shadow):
            context.set_object_visibility(native.ObjectKind.MESH, mesh_id, m.visible_camera, m.casts_shadow)
    for light in scene.lights:
        light_index = context.add_light(light.type, position=light.position, direction=light.direction, color=light.color,
                          power=light.power, shadow_resolution=light.shadow_resolution, spot_size=light.spot_size,
                          spot_blend=light.spot_blend, angle=light.angle, size=light.size)
        if light.softness > 0.0:
            context.set_light_float(light_index, "kernel_width", light.softness)
    if scene.camera is not None:
        c = scene.camera
        context.set_camera(c.camera_to_world, type=c.type, sensor_fit=c.sensor_fit, lens_mm=c.lens_mm,
                           sensor_width_mm=c.sensor_width_mm, sensor_height_mm=c.sensor_height_mm,
                           ortho_scale=c.ortho_scale, shift_x=c.shift_x, shift_y=c.shift_y,
                           clip_start=c.clip_start, clip_end=c.clip_end)
