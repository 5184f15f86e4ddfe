"""Legacy particle hair (ParticleSystem of type HAIR) from an evaluated emitter.

ParticleSystem.co_hair is the only supported path that includes children and the displayed
(stepped, kinked, clumped) strand shape, at one RNA call per point (~1.4 us: 300 ms for 200K
segments). particle_cache reads the same path cache in bulk (~10 ms for 200K), checked against
co_hair bit for bit on sampled strands; where it cannot read safely the export uses co_hair as
before. Everything after it (zero filtering, radius profile) is vectorised in core.hair.
ParticleHairKey.co is not used: on evaluated data it crashes 3.4.1.
"""
import itertools

import numpy as np

from ..core import hair as core_hair
from . import materials, particle_cache


def psys_modifier_enabled(obj, psys, render):
    """The particle system modifier's Render (or Viewport) toggle for this system."""
    for modifier in obj.modifiers:
        if modifier.type == 'PARTICLE_SYSTEM' and modifier.particle_system.name == psys.name:
            return bool(modifier.show_render if render else modifier.show_viewport)
    return True


def strand_range(psys, render):
    """(first co_hair index, strand count, points per strand) the depsgraph mode renders.

    Children replace their parents when there are any (Cycles and Blender's viewport both draw
    only the children). Children are counted on the evaluated system, never from settings: the
    viewport has child_nbr of them, a render rendered_child_count; the viewport caches only
    display_percentage of them (Cycles' rule), the rest would come back as zeros.
    """
    settings = psys.settings
    steps = settings.render_step if render else settings.display_step
    per_strand = 2 ** steps + 1
    parents, children = len(psys.particles), len(psys.child_particles)
    if settings.child_type != 'NONE' and children > 0:
        if not render:
            children = children * settings.display_percentage // 100
        return parents, children, per_strand
    return 0, parents, per_strand


def co_hair_points(obj, psys, first, count, per_strand):
    """co_hair for strands [first, first + count), all steps: (count * per_strand, 3) float32, world.
    From the path cache in bulk where that read checks out (particle_cache), else one call a point."""
    points = particle_cache.co_hair_bulk(obj, psys, first, count, per_strand, len(psys.particles),
                                         len(psys.child_particles))
    if points is not None:
        return points
    return co_hair_points_per_call(obj, psys, first, count, per_strand)


def co_hair_points_per_call(obj, psys, first, count, per_strand):
    """co_hair_points through ParticleSystem.co_hair, one RNA call per point (the reference)."""
    co_hair = psys.co_hair
    steps = tuple(range(per_strand))
    flat = np.fromiter(itertools.chain.from_iterable(co_hair(object=obj, particle_no=p, step=s)
                                                     for p in range(first, first + count) for s in steps),
                       dtype=np.float32, count=count * per_strand * 3)
    return flat.reshape(-1, 3)


def export_particle_system(obj, psys, matrix_world, emitter_matrix, render):
    """A core HairData for one hair system of an evaluated emitter, or None if it draws nothing.

    matrix_world: the instance's world matrix; emitter_matrix: the evaluated emitter's own. co_hair
    answers in the emitter's world space, so an instanced emitter gets instance @ emitter^-1.
    """
    settings = psys.settings
    if settings.type != 'HAIR' or settings.render_type != 'PATH':
        return None  # OBJECT / COLLECTION render types arrive as depsgraph instances instead
    if not psys_modifier_enabled(obj, psys, render):
        return None
    first, count, per_strand = strand_range(psys, render)
    if count == 0:
        return None
    blocks = co_hair_points(obj, psys, first, count, per_strand)
    points, offsets = core_hair.strands_from_blocks(blocks, per_strand)
    points, offsets, _ = core_hair.drop_zero_length(points, offsets)
    matrix_world = np.asarray(matrix_world, dtype=np.float64)
    emitter_matrix = np.asarray(emitter_matrix, dtype=np.float64)
    transform = None
    if not np.allclose(matrix_world, emitter_matrix, atol=1e-6):
        transform = matrix_world @ np.linalg.inv(emitter_matrix)
    # co_hair is in the emitter's world space, so the radius is too (the emitter's scale); the
    # library scales it further by `transform` for an instance.
    radius = core_hair.particle_radius(points, offsets, settings.root_radius, settings.tip_radius, settings.shape,
                                       settings.radius_scale, settings.use_close_tip,
                                       scale=core_hair.uniform_scale(emitter_matrix))
    material = materials.slot_material(obj, settings.material - 1)
    hair_material, opacity, _ = materials.hair_material(material)
    return core_hair.HairData(name=f"{obj.name}/{psys.name}", points=points, offsets=offsets, radius=radius,
                              opacity=opacity, transform=transform, material=hair_material.fields())
