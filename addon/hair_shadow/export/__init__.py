"""Blender glue that reads the evaluated depsgraph into core.scene.SceneData, in bulk with NumPy.

    scene.py      walks depsgraph.object_instances and dispatches per object type
    particles.py  legacy particle hair (co_hair, children, steps, radius profile)
    particle_cache.py  the same points read in bulk from the path cache (checked against co_hair)
    curves.py     Curves objects (positions, curve offsets, radius attribute) after geometry nodes
    meshes.py     evaluated, triangulated meshes (loop_triangles), split by material
    lights.py     sun, point, spot and area lights
    camera.py     the render camera, framed as Cycles frames it
    materials.py  hair colour and opacity from the node tree; mesh colour

Runs on Blender's render thread (final render) or UI thread (viewport); never called from the
native worker thread.
"""
