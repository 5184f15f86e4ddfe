"""core.materials and core.settings: colour conversions, mix opacity, settings names and ranges."""
import math
import unittest

import numpy as np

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
        self.assertEqual(settings.METHOD_NAMES, ("dc", "dc-fused", "exact", "uniform", "osm", "dom", "depth",
                                                 "dc-plus", "occ", "avsm", "moments", "fom"))
        self.assertEqual(settings.METHOD_NAMES[-4:], settings.BASELINE_METHODS)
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


class ParameterTableTest(unittest.TestCase):
    """The add-on's defaults and UI bounds are the library's table, and the library agrees."""

    def test_defaults_are_the_librarys(self):
        lib = native.load()
        defaults = settings.RenderSettings()
        with native.Context("cpu") as ctx:
            for name in settings.CONTEXT_PARAMS:
                row = settings.parameter(name)
                got = getattr(defaults, name)
                if name in settings.CHOICE_PARAMS:  # held by name: the name of the context's value
                    self.assertEqual(got, row.choice_name(ctx.get_int(name)), name)
                elif row.type == native.ParameterType.INT:
                    self.assertEqual(got, ctx.get_int(name), name)
                else:  # the table's float32 written shortest: equal once stored as float32
                    self.assertEqual(float(np.float32(got)), ctx.get_float(name), name)
        for name in settings.RENDER_PARAMS:
            self.assertEqual(getattr(defaults, name), lib.parameters(native.ParameterTable.RENDER)[name].default)
        self.assertEqual((defaults.ambient, defaults.camera_filter, defaults.oit_clusters), (0.05, 0.5, 4))

    def test_inclusive_bounds_are_accepted_and_their_outside_refused(self):
        with native.Context("cpu") as ctx:
            for name in settings.CONTEXT_PARAMS:
                row = settings.parameter(name)
                lo, hi = row.inclusive_bounds()
                setter = ctx.set_int if row.type == native.ParameterType.INT else ctx.set_float
                for value in (lo, hi):
                    self.assertTrue(row.contains(value), (name, value))
                    setter(name, value)  # raises HSError if the library disagrees
                if row.type == native.ParameterType.INT:
                    outside = (lo - 1, hi + 1)
                else:
                    outside = tuple(float(np.nextafter(np.float32(v), np.float32(d)))
                                    for v, d in ((lo, -np.inf), (hi, np.inf)))
                for value in outside:
                    self.assertFalse(row.contains(value), (name, value))
                    with self.assertRaises(native.HSError):
                        setter(name, value)

    def test_apply_sets_every_exposed_parameter(self):
        values = dict(shadow_resolution=300, clusters=5, uniform_bins=12, osm_slices=20, dom_layers=3,
                      kernel_width=1.25, opacity_scale=2.0, receiver_bias=0.01, threads=2, memory_limit_mb=1024,
                      dcplus_clusters=5, dcplus_init="uniform", dcplus_init_slices=32, dcplus_lloyd_steps=3,
                      dcplus_reconstruction="ramp", dcplus_storage="fp32", dcplus_occupancy="bits64_front")
        numbers = dict(dcplus_init=0, dcplus_reconstruction=0, dcplus_storage=0, dcplus_occupancy=2)
        self.assertEqual(set(values), set(settings.CONTEXT_PARAMS))
        with native.Context("cpu") as ctx:
            settings.RenderSettings(**values).apply(ctx)
            for name, value in values.items():
                value = numbers.get(name, value)  # the choices are set as the numbers of their names
                getter = ctx.get_int if isinstance(value, int) else ctx.get_float
                self.assertAlmostEqual(getter(name), value, places=6, msg=name)

    def test_choice_parameters_by_name(self):
        # CHOICE_PARAMS are exactly the exposed parameters the library names the values of, and
        # the defaults are the names of the library's defaults.
        lib = native.load()
        named = [name for name in settings.CONTEXT_PARAMS if settings.parameter(name, lib).choices]
        self.assertEqual(tuple(named), settings.CHOICE_PARAMS)
        s = settings.RenderSettings()
        for name in settings.CHOICE_PARAMS:
            row = settings.parameter(name, lib)
            self.assertEqual(len(row.choices), row.max - row.min + 1, name)
            self.assertEqual(row.choice_value(getattr(s, name)), row.default, name)
        self.assertEqual(settings.parameter("dcplus_init", lib).choices, ("uniform", "quantile"))
        self.assertEqual(settings.parameter("shadow_resolution", lib).choices, ())
        bad = settings.RenderSettings(dcplus_storage="fp16")
        with self.assertRaisesRegex(ValueError, "dcplus_storage 'fp16'.*fp32, q16"):
            bad.validate()
        with native.Context("cpu") as ctx, self.assertRaises(ValueError):
            bad.apply(ctx)
