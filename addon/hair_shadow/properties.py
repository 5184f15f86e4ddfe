"""The add-on's settings as PropertyGroups: Scene.hair_shadow (engine), Light.hair_shadow
(per-light shadow resolution and softness) and Material.hair_shadow (strand opacity). Names, ranges and
defaults come from core.settings, so the UI and the library agree."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from .core import settings as core_settings
from .core.materials import DEFAULT_STRAND_OPACITY

_defaults = core_settings.RenderSettings()
_res_min, _res_max = core_settings.SHADOW_RESOLUTION_RANGE


class HairShadowSceneSettings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Shadow Method", items=core_settings.METHODS, default=_defaults.method,
                         description="How each light's visibility function through the hair is stored")
    backend: EnumProperty(name="Backend", items=core_settings.BACKENDS, default=_defaults.backend,
                          description="Where the library computes")
    shadow_resolution: IntProperty(name="Shadow Resolution", default=_defaults.shadow_resolution, min=_res_min,
                                   max=_res_max, soft_max=4096,
                                   description="Texels per side of each light's shadow map (a light may override it)")
    clusters: IntProperty(name="Clusters (K)", default=_defaults.clusters, min=core_settings.CLUSTERS_RANGE[0],
                          max=core_settings.CLUSTERS_RANGE[1],
                          description="Depth clusters per shadow texel for density clustering")
    uniform_bins: IntProperty(name="Bins", default=_defaults.uniform_bins, min=1, max=256,
                              description="Depth bins per texel for the uniform method")
    osm_slices: IntProperty(name="Slices", default=_defaults.osm_slices, min=1, max=256,
                            description="Opacity shadow map slices")
    dom_layers: IntProperty(name="Layers", default=_defaults.dom_layers, min=1, max=8,
                            description="Deep opacity map layers")
    kernel_width: FloatProperty(name="Softness", default=_defaults.kernel_width, min=0.01, max=64.0, soft_max=8.0,
                                description="Shadow softness: the strand prefilter width in shadow texels "
                                            "(the library's kernel_width)")
    opacity_scale: FloatProperty(name="Opacity Scale", default=_defaults.opacity_scale, min=0.0, max=1000.0,
                                 soft_max=4.0, description="Multiplies every strand's opacity")
    receiver_bias: FloatProperty(name="Receiver Bias", default=_defaults.receiver_bias, min=0.0, max=0.999,
                                 precision=4, step=0.01,
                                 description="Pulls receivers toward the light (normalised depth) against acne")
    oit: EnumProperty(name="Blending", items=core_settings.OIT_MODES, default=_defaults.oit,
                      description="How overlapping hair is blended in the camera view")
    oit_clusters: IntProperty(name="Blending Clusters", default=_defaults.oit_clusters, min=1, max=8,
                              description="Eye-space clusters per pixel for clustered blending")
    ambient: FloatProperty(name="Ambient", default=_defaults.ambient, min=0.0, max=10.0, soft_max=1.0,
                           description="Fraction of the unshadowed colour added everywhere")
    camera_filter: FloatProperty(name="Strand Filter", default=_defaults.camera_filter, min=0.05, max=8.0,
                                 description="Strand prefilter width in image pixels (antialiasing)")
    threads: IntProperty(name="Threads", default=_defaults.threads, min=0, max=1024,
                         description="Worker threads (0 = all cores); results do not depend on it")
    memory_limit_mb: IntProperty(name="Memory Limit (MB)", default=_defaults.memory_limit_mb, min=16,
                                 max=2 ** 24, description="A frame that would need more is refused with an error")

    def to_core(self):
        """core.settings.RenderSettings with these values."""
        return core_settings.RenderSettings(**{name: getattr(self, name)
                                               for name in core_settings.RenderSettings.__dataclass_fields__})


class HairShadowLightSettings(bpy.types.PropertyGroup):
    shadow_resolution: IntProperty(name="Shadow Resolution", default=0, min=0, max=_res_max, soft_max=4096,
                                   description="This light's shadow map size (0 = the scene's setting)")
    softness: FloatProperty(name="Softness", default=0.0, min=0.0, max=64.0, soft_max=8.0,
                            description="This light's shadow filter width in texels (0 = the scene's kernel width)")


class HairShadowMaterialSettings(bpy.types.PropertyGroup):
    opacity: FloatProperty(name="Strand Opacity", default=DEFAULT_STRAND_OPACITY, min=0.0, max=1.0,
                           subtype='FACTOR', description="How much light one strand stops")
    override_mix: BoolProperty(name="Override Mix Factor", default=False,
                               description="Use Strand Opacity even when the surface is a Mix Shader of a "
                                           "Transparent BSDF (whose factor otherwise gives the opacity)")


classes = (HairShadowSceneSettings, HairShadowLightSettings, HairShadowMaterialSettings)


def register():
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
