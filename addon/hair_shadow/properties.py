"""The add-on's settings as PropertyGroups: Scene.hair_shadow (engine), Light.hair_shadow
(per-light shadow resolution and softness) and Material.hair_shadow (strand opacity).

Numeric properties are made at registration from the library's parameter table (defaults, hard
ranges, descriptions), so the UI offers exactly what the library accepts; only their labels and
soft (slider) limits are chosen here. register() runs after native.load() has succeeded
(__init__.register), so a missing library stops registration with its message before any class
exists."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from . import native
from .core import settings as core_settings
from .core.materials import DEFAULT_STRAND_OPACITY

# Presentation only, per library parameter: the label and slider hints.
UI = {
    "shadow_resolution": dict(name="Shadow Resolution", soft_max=4096),
    "clusters": dict(name="Clusters (K)"),
    "uniform_bins": dict(name="Bins"),
    "osm_slices": dict(name="Slices"),
    "dom_layers": dict(name="Layers"),
    "dcplus_clusters": dict(name="Clusters (K)"),
    "dcplus_init": dict(name="Initial Centres"),
    "dcplus_init_slices": dict(name="Quantile Slices"),
    "dcplus_lloyd_steps": dict(name="Lloyd Steps"),
    "dcplus_reconstruction": dict(name="Reconstruction"),
    "dcplus_storage": dict(name="Storage"),
    "dcplus_occupancy": dict(name="Occupancy"),
    "kernel_width": dict(name="Softness", soft_min=0.01, soft_max=8.0),
    "opacity_scale": dict(name="Opacity Scale", soft_max=4.0),
    "receiver_bias": dict(name="Receiver Bias", precision=4, step=0.01),
    "oit_clusters": dict(name="Blending Clusters"),
    "ambient": dict(name="Ambient", soft_max=1.0),
    "camera_filter": dict(name="Strand Filter", soft_min=0.05),
    "threads": dict(name="Threads"),
    "memory_limit_mb": dict(name="Memory Limit (MB)"),
}


def library_property(row, **overrides):
    """An Int/FloatProperty for a native.Parameter: its default, its range as closed bounds (an
    open end moved to the nearest value inside) and its description; `overrides` win. A parameter
    with named values (row.choices) becomes an EnumProperty of those names."""
    if row.choices:
        items = [(choice, choice, f"{row.description} ({choice} = {row.choice_value(choice)})") for choice in row.choices]
        kwargs = dict(items=items, default=row.choice_name(row.default), description=row.description)
        kwargs.update({k: v for k, v in overrides.items() if k == "name"})
        return EnumProperty(**kwargs)
    lo, hi = row.inclusive_bounds()
    kwargs = dict(default=row.default, min=lo, max=hi, description=row.description)
    kwargs.update(overrides)
    if row.type == native.ParameterType.INT:
        return IntProperty(**kwargs)
    return FloatProperty(**kwargs)


class HairShadowSceneSettings(bpy.types.PropertyGroup):
    # The numeric properties are added by register() from the library's table.
    method: EnumProperty(name="Shadow Method", items=core_settings.METHODS, default="dc",
                         description="How each light's visibility function through the hair is stored")
    backend: EnumProperty(name="Backend", items=core_settings.BACKENDS, default="auto",
                          description="Where the library computes")
    oit: EnumProperty(name="Blending", items=core_settings.OIT_MODES, default="clustered",
                      description="How overlapping hair is blended in the camera view")

    # The viewport preview (viewport.py): Rendered shading and the overlay over Solid / Material Preview.
    viewport_shadow_resolution: IntProperty(
        name="Viewport Shadow Resolution", default=512, min=0, max=16384, soft_max=4096,
        description="Shadow map size of the viewport's full-quality frames (0 = the render's Shadow Resolution)")
    viewport_scale: FloatProperty(
        name="Viewport Resolution", default=1.0, min=0.1, max=1.0, subtype='FACTOR',
        description="The viewport renders at this fraction of the view's size (then magnified)")
    viewport_overlay: BoolProperty(
        name="Hair Shadow Overlay", default=False,
        description="Draw Hair Shadow's self-shadowed hair over Solid and Material Preview shading, "
                    "depth-tested against the scene")
    overlay_hide_blender_hair: BoolProperty(
        name="Hide Blender's Hair", default=True,
        description="While the overlay is on, hide Blender's own display of Curves hair objects in that view "
                    "(particle hair cannot be hidden without losing it from the viewport: ours is drawn "
                    "slightly in front of it instead)")

    overlay_depth_bias: FloatProperty(
        name="Overlay Depth Bias", default=0.06, min=0.0, max=0.5, subtype='FACTOR',
        description="The overlay's hair is drawn this fraction of its distance nearer the camera, so it wins "
                    "over Blender's own display of the same strands; too much lets it show through meshes "
                    "just in front of the hair")

    def to_core(self):
        """core.settings.RenderSettings with these values."""
        return core_settings.RenderSettings(**{name: getattr(self, name)
                                               for name in core_settings.RenderSettings.__dataclass_fields__})

    def to_core_viewport(self):
        """RenderSettings for the viewport: the viewport's shadow resolution where set."""
        settings = self.to_core()
        if self.viewport_shadow_resolution > 0:
            settings.shadow_resolution = self.viewport_shadow_resolution
        return settings


class HairShadowLightSettings(bpy.types.PropertyGroup):
    pass  # shadow_resolution and softness: register(), from the library's ranges


class HairShadowMaterialSettings(bpy.types.PropertyGroup):
    opacity: FloatProperty(name="Strand Opacity", default=DEFAULT_STRAND_OPACITY, min=0.0, max=1.0,
                           subtype='FACTOR', description="How much light one strand stops")
    override_mix: BoolProperty(name="Override Mix Factor", default=False,
                               description="Use Strand Opacity even when the surface is a Mix Shader of a "
                                           "Transparent BSDF (whose factor otherwise gives the opacity)")


classes = (HairShadowSceneSettings, HairShadowLightSettings, HairShadowMaterialSettings)


# The annotations written in the class bodies; register() adds the table-made ones to a copy and
# assigns the whole dict (robust to how each Python version stores class annotations).
_BODY_ANNOTATIONS = {cls: dict(cls.__annotations__) for cls in classes}  # Python >= 3.10: own only


def add_library_properties(lib):
    """Sets each class's annotations, the table-made ones included (before registration)."""
    scene = dict(_BODY_ANNOTATIONS[HairShadowSceneSettings])
    for name in core_settings.CONTEXT_PARAMS + core_settings.RENDER_PARAMS:
        scene[name] = library_property(core_settings.parameter(name, lib), **UI[name])
    HairShadowSceneSettings.__annotations__ = scene
    resolution = core_settings.parameter("shadow_resolution", lib)
    kernel = core_settings.parameter("kernel_width", lib)
    # Per light, 0 means "the scene's setting"; otherwise the library's range applies.
    light = dict(_BODY_ANNOTATIONS[HairShadowLightSettings])
    light["shadow_resolution"] = IntProperty(
        name="Shadow Resolution", default=0, min=0, max=resolution.inclusive_bounds()[1], soft_max=4096,
        description="This light's shadow map size (0 = the scene's setting)")
    light["softness"] = FloatProperty(
        name="Softness", default=0.0, min=0.0, max=kernel.inclusive_bounds()[1], soft_max=8.0,
        description="This light's shadow filter width in texels (0 = the scene's kernel width)")
    HairShadowLightSettings.__annotations__ = light


def register():
    add_library_properties(native.load())
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.hair_shadow = PointerProperty(type=HairShadowSceneSettings, name="Hair Shadow")
    bpy.types.Light.hair_shadow = PointerProperty(type=HairShadowLightSettings, name="Hair Shadow")
    bpy.types.Material.hair_shadow = PointerProperty(type=HairShadowMaterialSettings, name="Hair Shadow")


def unregister():
    del bpy.types.Material.hair_shadow
    del bpy.types.Light.hair_shadow
    del bpy.types.Scene.hair_shadow
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
