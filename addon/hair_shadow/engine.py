"""The RenderEngine: thin on purpose. Callbacks forward to final_render (F12) and viewport (Rendered
shading); no state lives on the instance (Blender creates one per render and may keep it around):
viewport.py keeps its per-instance session in a registry keyed by id(engine)."""
import bpy

from . import final_render, viewport


class HairShadowRenderEngine(bpy.types.RenderEngine):
    bl_idname = "HAIR_SHADOW"
    bl_label = "Hair Shadow"
    bl_use_preview = False               # material previews would render a sphere without hair
    bl_use_postprocess = True            # compositor and sequencer run after our render
    bl_use_shading_nodes_custom = False  # Blender's shader nodes (Principled Hair BSDF) stay editable
    bl_use_eevee_viewport = True         # Material Preview shading uses EEVEE; Rendered shading is ours (viewport.py)

    def __init__(self, *args, **kwargs):
        # 4.4+ passes arguments and requires the base __init__; 3.x passes none (harmless there).
        super().__init__(*args, **kwargs)

    def view_update(self, context, depsgraph):
        viewport.view_update(self, context, depsgraph)

    def view_draw(self, context, depsgraph):
        viewport.view_draw(self, context, depsgraph)

    def __del__(self):
        # Blender frees the instance when Rendered shading ends or the engine changes; the instance
        # may already be invalid here (ReferenceError on any attribute), so only id() is used.
        try:
            viewport.release_engine(id(self))
        except Exception:
            pass

    def render(self, depsgraph):
        final_render.render(self, depsgraph)

    def update_render_passes(self, scene=None, renderlayer=None):
        final_render.register_passes(self, scene, renderlayer)


def register():
    bpy.utils.register_class(HairShadowRenderEngine)


def unregister():
    bpy.utils.unregister_class(HairShadowRenderEngine)
