"""Hair Shadow: a Blender render engine for self-shadowed hair (density clustering, Mertens et al. 2004).

Layout: a bpy-free core (native.py, the one ctypes module; core/, NumPy only) and thin Blender glue
(export/ reads the depsgraph, engine.py and final_render.py drive a render, properties.py and ui.py
hold settings and panels, compat.py every Blender-version difference). Outside Blender this package
imports without bpy, so the core's tests run under plain Python.
"""

bl_info = {
    "name": "Hair Shadow",
    "author": "Hairshadow developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),  # developed on 3.4.1; compat.py covers 3.6 to 5.x
    "location": "Render Properties > Render Engine > Hair Shadow",
    "description": "Render engine for self-shadowed hair (density clustering, Mertens et al. 2004)",
    "category": "Render",
    "support": "COMMUNITY",
}

# Reload idiom ("Reload Scripts"): this module is re-executed with its old globals, so "bpy" is in
# them on a reload. native is never reloaded: its library handle stays loaded for the process.
_reloading = "bpy" in locals()

try:
    import bpy
except ImportError:  # plain Python: only the bpy-free core is importable
    bpy = None

if bpy is not None:
    from .core import settings as _c_settings, hair as _c_hair, materials as _c_materials
    from .core import scene as _c_scene, render_job as _c_render_job, passes as _c_passes
    from .core import viewport as _c_viewport
    from . import compat
    from .export import particles as _e_particles, curves as _e_curves, meshes as _e_meshes
    from .export import lights as _e_lights, camera as _e_camera, materials as _e_materials
    from .export import scene as _e_scene
    from . import properties, final_render, viewport, engine, ui

    if _reloading:
        import importlib
        for _module in (_c_settings, _c_hair, _c_materials, _c_scene, _c_render_job, _c_passes, _c_viewport, compat,
                        _e_materials, _e_particles, _e_curves, _e_meshes, _e_lights, _e_camera, _e_scene,
                        properties, final_render, viewport, engine, ui):
            importlib.reload(_module)


def register():
    # Load the library before registering anything: if register() raises half way, Blender does not
    # call unregister(), so a failure here must leave nothing behind. The message says what to do.
    from . import native
    native.load()
    properties.register()
    engine.register()
    ui.register()
    viewport.register()


def unregister():
    viewport.unregister()
    ui.unregister()
    engine.unregister()
    properties.unregister()
