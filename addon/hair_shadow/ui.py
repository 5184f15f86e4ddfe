"""Panels: the engine's settings in Render Properties, per-light and per-material settings, the
passes in View Layer Properties; plus Blender's own panels that suit the engine."""
import bpy

from . import compat, native
from .core import settings as core_settings
from .engine import HairShadowRenderEngine

ENGINE = HairShadowRenderEngine.bl_idname


class HairShadowPanel:
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class RENDER_PT_hair_shadow(HairShadowPanel, bpy.types.Panel):
    bl_label = "Hair Shadow"
    bl_context = "render"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hair_shadow
        layout.prop(s, "backend")
        if s.backend == 'vulkan':
            available, message = native.backend_available('vulkan')
            if not available:
                layout.label(text=message or "Vulkan is not available", icon='ERROR')
        col = layout.column(heading="Shadows")
        col.prop(s, "method")
        col.prop(s, "shadow_resolution")
        if s.method in {'dc', 'dc-fused'}:
            col.prop(s, "clusters")
        elif s.method == 'uniform':
            col.prop(s, "uniform_bins")
        elif s.method == 'osm':
            col.prop(s, "osm_slices")
        elif s.method == 'dom':
            col.prop(s, "dom_layers")
        elif s.method == 'dc-plus':
            for name in core_settings.DCPLUS_PARAMS:
                col.prop(s, name)
        col.prop(s, "kernel_width")
        col.prop(s, "opacity_scale")
        col = layout.column(heading="Camera View")
        col.prop(s, "oit")
        if s.oit == 'clustered':
            col.prop(s, "oit_clusters")
        col.prop(s, "ambient")


class RENDER_PT_hair_shadow_advanced(HairShadowPanel, bpy.types.Panel):
    bl_label = "Advanced"
    bl_context = "render"
    bl_parent_id = "RENDER_PT_hair_shadow"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hair_shadow
        layout.prop(s, "camera_filter")
        layout.prop(s, "receiver_bias")
        layout.prop(s, "threads")
        layout.prop(s, "memory_limit_mb")


class RENDER_PT_hair_shadow_viewport(HairShadowPanel, bpy.types.Panel):
    """The viewport preview: Rendered shading and the overlay over Solid / Material Preview."""
    bl_label = "Viewport"
    bl_context = "render"
    bl_parent_id = "RENDER_PT_hair_shadow"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.hair_shadow
        layout.prop(s, "viewport_shadow_resolution", text="Shadow Resolution")
        layout.prop(s, "viewport_scale", text="Resolution")
        layout.prop(s, "viewport_overlay", text="Overlay")
        col = layout.column()
        col.active = s.viewport_overlay
        col.prop(s, "overlay_hide_blender_hair")
        col.prop(s, "overlay_depth_bias", text="Depth Bias")


class VIEWLAYER_PT_hair_shadow_passes(HairShadowPanel, bpy.types.Panel):
    bl_label = "Passes"
    bl_context = "view_layer"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        view_layer = context.view_layer
        layout.prop(view_layer, "use_pass_combined")
        layout.prop(view_layer, "use_pass_z")
        layout.label(text="Always written: HairVisibility, HairAlpha")


class DATA_PT_hair_shadow_light(HairShadowPanel, bpy.types.Panel):
    bl_label = "Hair Shadow"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return context.light is not None and super().poll(context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        light = context.light
        layout.prop(light, "type", expand=True)
        layout.prop(light, "color")
        layout.prop(light, "energy")
        if light.type == 'SUN':
            layout.prop(light, "angle")
        elif light.type == 'AREA':
            layout.prop(light, "shape")
            layout.prop(light, "size")
            if light.shape in {'RECTANGLE', 'ELLIPSE'}:
                layout.prop(light, "size_y")
        else:
            layout.prop(light, "shadow_soft_size", text="Radius")
            if light.type == 'SPOT':
                layout.prop(light, "spot_size")
                layout.prop(light, "spot_blend")
        layout.prop(light.hair_shadow, "shadow_resolution")
        layout.prop(light.hair_shadow, "softness")


class MATERIAL_PT_hair_shadow(HairShadowPanel, bpy.types.Panel):
    bl_label = "Hair Shadow"
    bl_context = "material"

    @classmethod
    def poll(cls, context):
        return context.material is not None and super().poll(context)

    def draw(self, context):
        from .export.materials import hair_material
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        material = context.material
        layout.prop(material.hair_shadow, "opacity")
        layout.prop(material.hair_shadow, "override_mix")
        _, opacity, sources = hair_material(material)
        col = layout.column(align=True)
        col.label(text=f"Hair colour from: {sources['color']}")
        col.label(text=f"Strand opacity {opacity:.3f} from: {sources['opacity']}")
        layout.prop(material, "diffuse_color", text="Viewport Colour")


classes = (RENDER_PT_hair_shadow, RENDER_PT_hair_shadow_advanced, RENDER_PT_hair_shadow_viewport,
           VIEWLAYER_PT_hair_shadow_passes,
           DATA_PT_hair_shadow_light, MATERIAL_PT_hair_shadow)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    for panel in compat.compatible_panels():
        panel.COMPAT_ENGINES.add(ENGINE)


def unregister():
    for panel in compat.compatible_panels():
        panel.COMPAT_ENGINES.discard(ENGINE)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
