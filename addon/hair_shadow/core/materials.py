"""Hair material values as the library takes them (HSHairDesc's material fields). No bpy.

export/materials.py reads the node values out of Blender; the arithmetic lives here.
"""
import math
from dataclasses import dataclass

# Principled Hair BSDF's parametrizations (ShaderNodeBsdfHairPrincipled.parametrization).
COLOR, MELANIN, ABSORPTION = "COLOR", "MELANIN", "ABSORPTION"

# Strand opacity of a material without the add-on's setting (and that setting's default).
DEFAULT_STRAND_OPACITY = 0.5


@dataclass
class HairMaterial:
    use_melanin: bool = False
    base_color: tuple = (0.6, 0.4, 0.25)   # linear RGB (colour parametrization)
    melanin: float = 0.8
    melanin_redness: float = 1.0
    tint: tuple = (1.0, 1.0, 1.0)
    roughness: float = 0.3
    radial_roughness: float = 0.3
    opacity_scale: float = 1.0
    radius_scale: float = 1.0

    def fields(self):
        """The HSHairDesc material fields, clamped to the ranges the library accepts."""
        unit = lambda v: min(1.0, max(0.0, float(v)))
        nonneg3 = lambda c: tuple(max(0.0, float(x)) if math.isfinite(x) else 0.0 for x in c[:3])
        return {"use_melanin": 1 if self.use_melanin else 0, "base_color": nonneg3(self.base_color),
                "melanin": unit(self.melanin), "melanin_redness": unit(self.melanin_redness),
                "tint": nonneg3(self.tint), "roughness": unit(self.roughness),
                "radial_roughness": unit(self.radial_roughness), "opacity_scale": unit(self.opacity_scale),
                "radius_scale": max(1e-6, float(self.radius_scale))}


def _roughness_factor(x):
    # Cycles' polynomial in the radial roughness (principled_hair sigma_from_reflectance).
    return (((((0.245 * x) + 5.574) * x - 10.73) * x + 2.532) * x - 0.215) * x + 5.969


def color_from_absorption(sigma, radial_roughness):
    """The colour whose Cycles absorption coefficient is `sigma` (the inverse of Cycles' colour ->
    sigma mapping), so an ABSORPTION parametrization renders with the colour it stands for."""
    f = _roughness_factor(radial_roughness)
    return tuple(math.exp(-math.sqrt(max(float(s), 0.0)) * f) for s in sigma[:3])


def principled_hair(parametrization, color=(0.6, 0.4, 0.25), melanin=0.8, melanin_redness=1.0,
                    tint=(1.0, 1.0, 1.0), absorption=(0.245531, 0.52, 1.365), roughness=0.3,
                    radial_roughness=0.3):
    """A HairMaterial from a Principled Hair BSDF's parametrization and input values."""
    m = HairMaterial(roughness=roughness, radial_roughness=radial_roughness, melanin=melanin,
                     melanin_redness=melanin_redness, tint=tuple(tint[:3]))
    if parametrization == MELANIN:
        m.use_melanin = True
    elif parametrization == ABSORPTION:
        m.base_color = color_from_absorption(absorption, radial_roughness)
    else:
        m.base_color = tuple(color[:3])
    return m


def opacity_from_mix(factor, transparent_input):
    """Strand opacity of Mix Shader(fac, A, B) where input `transparent_input` (1 = A, 2 = B) is a
    Transparent BSDF: the mix gives B a weight of fac, so the other shader's weight is the opacity."""
    fac = min(1.0, max(0.0, float(factor)))
    return fac if transparent_input == 1 else 1.0 - fac
