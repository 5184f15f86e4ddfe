"""Sun, point, spot and area lights as core LightData (HSLightDesc): colour, power, spot cone, sun
angle, area size, and the add-on's per-light shadow resolution."""
import math

import numpy as np

from .. import compat, native
from ..core.hair import uniform_scale
from ..core.scene import LightData

LIGHT_TYPES = {'SUN': native.LightType.SUN, 'POINT': native.LightType.POINT, 'SPOT': native.LightType.SPOT,
               'AREA': native.LightType.AREA}


def area_size(light, scale):
    """One size for an area light (the library takes one): the side, or the mean of both sides."""
    if light.shape in {'RECTANGLE', 'ELLIPSE'}:
        return 0.5 * (light.size + light.size_y) * scale
    return light.size * scale


def export_light(obj, matrix_world, warnings):
    """LightData for an evaluated light object, or None for one that adds nothing."""
    light = obj.data
    if light.type not in LIGHT_TYPES:
        warnings.append(f"light '{obj.name}': type {light.type} is not supported; skipped")
        return None
    power = compat.light_power(light)
    color = tuple(float(c) for c in light.color)
    if power <= 0.0 or max(color) <= 0.0:
        return None  # contributes nothing, and its shadow map would cost a build
    if not compat.light_casts_shadow(light):
        warnings.append(f"light '{obj.name}': Cast Shadow is off, but the library has no unshadowed lights; "
                        "it casts shadows here")
    m = np.asarray(matrix_world, dtype=np.float64)
    direction = m[:3, :3] @ np.array([0.0, 0.0, -1.0])  # lights shine down their local -Z
    length = np.linalg.norm(direction)
    direction = direction / length if length > 0.0 else np.array([0.0, 0.0, -1.0])
    scale = uniform_scale(m)
    data = LightData(name=obj.name, type=LIGHT_TYPES[light.type], position=tuple(m[:3, 3]),
                     direction=tuple(direction), color=color, power=power)
    settings = getattr(light, "hair_shadow", None)
    if settings is not None:
        data.shadow_resolution = int(settings.shadow_resolution)
        data.softness = float(getattr(settings, "softness", 0.0))
    if light.type == 'SUN':
        data.angle = float(light.angle)
    elif light.type == 'AREA':
        data.size = area_size(light, scale)
    else:
        data.size = float(light.shadow_soft_size) * scale
        if light.type == 'SPOT':
            data.spot_size = float(light.spot_size)
            data.spot_blend = float(light.spot_blend)
    if not all(math.isfinite(v) for v in (*data.position, *data.direction, data.power)):
        warnings.append(f"light '{obj.name}': non-finite transform or power; skipped")
        return None
    return data
