"""core.materials and core.settings: colour conversions, mix opacity, settings names and ranges."""
import math
import unittest

from hair_shadow import native
from hair_shadow.core import materials, settings


def sigma_from_color(color, radial_roughness):
    """Cycles' colour -> absorption (principled_hair sigma_from_reflectance), for the round trip."""
    x = radial_roughness
    f = (((((0.245 * x) + 5.574) * x - 10.73) * x + 2.532) * x - 0.215) * x + 5.969
    return [(math.log(c) / f) ** 2 for c in color]


class MaterialsTest(unittest.TestCase):
    def test_absorption_round_trip(self):
        for color in ((0.2, 0.4, 0.6), (0.05, 0.03, 0.01), (0.9, 0.8, 0.7)):
            for rr in (0.1, 0.3, 0.8):
                back = materials.color_from_absorption(sigma_from_color(color, rr), rr)
                for a, b in zip(back, color):
                    self.assertAlmostEqual(a, b, places=6)

    def test_principled_hair_parametrizations(self):
        m = materials.principled_hair(materials.MELANIN, melanin=0.4, melanin_redness=0.6)
        self.assertTrue(m.use_melanin)
        self.assertEqual((m.melanin, m.melanin_redness), (0.4, 0.6))
        m = materials.principled_hair(materials.COLOR, color=(0.1, 0.2, 0.3, 1.0))
        self.assertFalse(m.use_melanin)
        self.assertEqual(m.base_color, (0.1, 0.2, 0.3))

    def test_mix_opacity(self):
        self.assertAlmostEqual(materials.opacity_from_mix(0.3, transparent_input=1), 0.3)
        self.assertAlmostEqual(materials.opacity_from_mix(0.3, transparent_input=2), 0.7)
        self.assertEqual(materials.opacity_from_mix(7.0, transparent_input=1), 1.0)

    def test_fields_are_in_range_for_the_library(self):
        fields = materials.HairMaterial(base_color=(-1.0, float("nan"), 2.0), roughness=3.0,
                                        radius_scale=0.0).fields()
        self.assertEqual(fields["base_color"], (0.0, 0.0, 2.0))
        self.assertEqual(fields["roughness"], 1.0)
        self.assertGreater(fields["radius_scale"], 0.0)
        desc = native.HairDesc()
        for key, value in fields.items():  # every key is an HSHairDesc field
            self.assertTrue(hasattr(desc, key), key)


class SettingsTest(unittest.TestCase):
    def test_names_match_the_library(self):
        self.assertEqual(settings.METHOD_NAMES, ("dc", "dc-fused", "exact", "uniform", "osm", "dom", "depth"))
        with native.Context("cpu") as ctx:
            s = settings.RenderSettings(shadow_resolution=512, clusters=3, kernel_width=2.0, opacity_scale=0.5)
            s.apply(ctx)
            self.assertEqual(ctx.get_int("shadow_resolution"), 512)
            self.assertEqual(ctx.get_int("clusters"), 3)
            self.assertAlmostEqual(ctx.get_float("kernel_width"), 2.0)
            self.assertAlmostEqual(ctx.get_float("opacity_scale"), 0.5)

    def test_validate(self):
        settings.RenderSettings().validate()
        for bad in (dict(method="magic"), dict(backend="metal"), dict(oit="random")):
            with self.assertRaises(ValueError):
                settings.RenderSettings(**bad).validate()
