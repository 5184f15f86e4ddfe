"""The whole frame: walks depsgraph.object_instances (real objects and instances alike) into a
core SceneData.

What is honoured, and how (the library has one scene and no per-object ray flags):
- hide_render / viewport visibility, collection exclusion: the depsgraph leaves those out.
- "Show Emitter" (show_instancer_for_render / _for_viewport): DepsgraphObjectInstance.show_self.
- A particle system's modifier Render / Viewport toggle: checked per system.
- Cycles' visible_camera / visible_shadow: both off skips the object; otherwise they become the
  object's native flags (drawn in the camera view, a caster in the light views).
"""
import numpy as np

from .. import compat
from ..core.scene import SceneData
from . import camera as camera_export, curves, lights, meshes, particles


def world_background(scene):
    """The film's background: None for a transparent film, else the world's viewport colour."""
    if scene.render.film_transparent:
        return None
    world = scene.world
    return tuple(float(c) for c in world.color[:3]) if world is not None else (0.05, 0.05, 0.05)


def scene_instances(depsgraph, lights_out, warnings):
    """The depsgraph's instances that may carry hair or meshes and are visible to camera or shadow
    rays, as (instance, object, type, visible_camera, visible_shadow); lights go to `lights_out`.
    `instance.object` is valid only until the next instance: the caller copies what it needs."""
    for instance in depsgraph.object_instances:
        obj = instance.object
        kind = obj.type
        if kind == 'LIGHT':
            light = lights.export_light(obj, np.array(instance.matrix_world), warnings)
            if light is not None:
                lights_out.append(light)
            continue
        if kind not in meshes.MESH_TYPES and kind != 'CURVES':
            continue
        visible_camera, visible_shadow = compat.ray_visibility(obj)
        if visible_camera or visible_shadow:
            yield instance, obj, kind, visible_camera, visible_shadow


def export_scene(depsgraph, camera_object=None, size=None):
    """SceneData for an evaluated depsgraph. camera_object: the evaluated camera (default: the
    scene's); size: (width, height) in pixels (default: the scene's render size)."""
    scene = depsgraph.scene_eval
    render = depsgraph.mode == 'RENDER'
    width, height = size or camera_export.render_size(scene.render)
    data = SceneData(width=width, height=height, background=world_background(scene))
    if camera_object is None and scene.camera is not None:
        camera_object = scene.camera.evaluated_get(depsgraph)
    data.camera = camera_export.export_camera(camera_object, scene.render, data.warnings)

    geometry_cache = {}
    for instance, obj, kind, visible_camera, visible_shadow in scene_instances(depsgraph, data.lights, data.warnings):
        first_hair, first_mesh = len(data.hair), len(data.meshes)
        matrix_world = np.array(instance.matrix_world, dtype=np.float64)
        if instance.show_particles and kind == 'MESH' and len(obj.particle_systems):
            emitter_matrix = np.array(obj.matrix_world, dtype=np.float64)
            for psys in obj.particle_systems:
                hair = particles.export_particle_system(obj, psys, matrix_world, emitter_matrix, render)
                if hair is not None and hair.strand_count:
                    data.hair.append(hair)
        if not instance.show_self:
            continue
        if kind == 'CURVES':
            hair = curves.export_curves(obj, matrix_world)
            if hair is not None:
                data.hair.append(hair)
        else:
            data.meshes.extend(meshes.export_mesh(obj, matrix_world, geometry_cache))
        for item in data.hair[first_hair:] + data.meshes[first_mesh:]:
            item.visible_camera, item.casts_shadow = visible_camera, visible_shadow
    return data


def instance_key(instance, obj):
    """A key that stays the same for an object (or one instance of it) from one update to the next."""
    if instance.is_instance:
        return (obj.name, tuple(instance.persistent_id), instance.random_id)
    return (obj.name,)


def export_snapshot(depsgraph, previous=None, dirty=None):
    """The viewport's SceneSnapshot (core.viewport): hair, meshes and lights by stable key.

    previous: the last snapshot; dirty: the names of objects whose data changed (from
    depsgraph.updates), or None to export everything. An object not in `dirty` whose world matrix
    is unchanged keeps its previous HairData / MeshData objects (the same Python objects, which the
    viewport worker takes for "unchanged"). Objects gone from the depsgraph drop out; new ones are
    exported. Lights are cheap and always exported."""
    from ..core.viewport import SceneSnapshot
    render = depsgraph.mode == 'RENDER'
    snap = SceneSnapshot()
    snap.matrices = {}
    old_matrices = getattr(previous, "matrices", {}) if previous is not None else {}
    old_by_base = getattr(previous, "items_by_base", {}) if previous is not None else {}
    snap.items_by_base = {}
    geometry_cache = {}
    for instance, obj, kind, visible_camera, visible_shadow in scene_instances(depsgraph, snap.lights, snap.warnings):
        base = instance_key(instance, obj)
        matrix_world = np.array(instance.matrix_world, dtype=np.float64)
        flags = (visible_camera, visible_shadow, bool(instance.show_particles), bool(instance.show_self))
        state = (matrix_world.tobytes(), flags)
        if (previous is not None and dirty is not None and obj.name not in dirty
                and old_matrices.get(base) == state):
            for key, item in old_by_base.get(base, ()):
                snap.objects[key] = item
            snap.items_by_base[base] = old_by_base.get(base, [])
            snap.matrices[base] = state
            continue
        snap.matrices[base] = state
        items = []
        if instance.show_particles and kind == 'MESH' and len(obj.particle_systems):
            emitter_matrix = np.array(obj.matrix_world, dtype=np.float64)
            for index, psys in enumerate(obj.particle_systems):
                hair = particles.export_particle_system(obj, psys, matrix_world, emitter_matrix, render)
                if hair is not None and hair.strand_count:
                    items.append((("psys", index), hair))
        if instance.show_self:
            if kind == 'CURVES':
                hair = curves.export_curves(obj, matrix_world)
                if hair is not None:
                    items.append((("curves",), hair))
            else:
                for index, mesh in enumerate(meshes.export_mesh(obj, matrix_world, geometry_cache)):
                    items.append((("mesh", index), mesh))
        snap.items_by_base[base] = []
        for suffix, item in items:
            item.visible_camera, item.casts_shadow = visible_camera, visible_shadow
            snap.objects[base + suffix] = item
            snap.items_by_base[base].append((base + suffix, item))
    return snap
