"""Registration: the engine, its settings and panels come and go cleanly, twice."""
import unittest

import addon_utils
import bpy

import helpers


def engine_registered():
    """Registered engines can be chosen; an unknown identifier raises TypeError."""
    scene = bpy.context.scene
    previous = scene.render.engine
    try:
        scene.render.engine = helpers.ENGINE
        return True
    except TypeError:
        return False
    finally:
        if previous != helpers.ENGINE:
            scene.render.engine = previous


class RegistrationTest(unittest.TestCase):
    def tearDown(self):
        addon_utils.enable(helpers.ADDON, default_set=True)  # leave it enabled for the other tests

    def assert_registered(self):
        self.assertTrue(engine_registered())
        from hair_shadow.engine import HairShadowRenderEngine
        self.assertTrue(HairShadowRenderEngine.is_registered)
        self.assertEqual(HairShadowRenderEngine.bl_label, "Hair Shadow")
        for owner in (bpy.types.Scene, bpy.types.Light, bpy.types.Material):
            self.assertTrue(hasattr(owner, "hair_shadow"), owner)
        self.assertTrue(hasattr(bpy.types, "RENDER_PT_hair_shadow"))
        self.assertIn(helpers.ENGINE, bpy.types.RENDER_PT_format.COMPAT_ENGINES)  # Blender's own panels

    def assert_unregistered(self):
        self.assertFalse(engine_registered())
        from hair_shadow.engine import HairShadowRenderEngine
        self.assertFalse(HairShadowRenderEngine.is_registered)
        for owner in (bpy.types.Scene, bpy.types.Light, bpy.types.Material):
            self.assertFalse(hasattr(owner, "hair_shadow"), owner)
        self.assertFalse(hasattr(bpy.types, "RENDER_PT_hair_shadow"))
        self.assertNotIn(helpers.ENGINE, bpy.types.RENDER_PT_format.COMPAT_ENGINES)

    def test_register_unregister_twice(self):
        self.assert_registered()
        for _ in range(2):
            addon_utils.disable(helpers.ADDON, default_set=True)
            self.assert_unregistered()
            self.assertIsNotNone(addon_utils.enable(helpers.ADDON, default_set=True))
            self.assert_registered()

    def test_settings_survive_reregistration(self):
        scene = helpers.new_scene()
        scene.hair_shadow.method = 'dom'
        scene.hair_shadow.clusters = 6
        addon_utils.disable(helpers.ADDON, default_set=True)
        addon_utils.enable(helpers.ADDON, default_set=True)
        self.assertEqual(bpy.context.scene.hair_shadow.method, 'dom')
        self.assertEqual(bpy.context.scene.hair_shadow.clusters, 6)

    def test_defaults_match_core(self):
        from hair_shadow.core.settings import RenderSettings
        scene = helpers.new_scene()
        scene.hair_shadow.property_unset("shadow_resolution")
        got, expected = scene.hair_shadow.to_core(), RenderSettings()
        for name in RenderSettings.__dataclass_fields__:
            value = getattr(expected, name)
            if isinstance(value, float):
                self.assertAlmostEqual(getattr(got, name), value, places=6, msg=name)
            else:
                self.assertEqual(getattr(got, name), value, name)
        methods = [i.identifier for i in scene.hair_shadow.bl_rna.properties["method"].enum_items]
        self.assertEqual(methods, ["dc", "dc-fused", "exact", "uniform", "osm", "dom", "depth", "dc-plus",
                                   "occ", "avsm", "moments", "fom"])
        backends = [i.identifier for i in scene.hair_shadow.bl_rna.properties["backend"].enum_items]
        self.assertEqual(set(backends), {"auto", "cpu", "vulkan"})

    def test_engine_class_flags(self):
        from hair_shadow.engine import HairShadowRenderEngine
        self.assertEqual(HairShadowRenderEngine.bl_idname, "HAIR_SHADOW")
        self.assertTrue(HairShadowRenderEngine.bl_use_postprocess)
        self.assertFalse(HairShadowRenderEngine.bl_use_shading_nodes_custom)

    def test_reload_keeps_the_library(self):
        """"Reload Scripts" re-executes the package (the reload idiom); native stays loaded."""
        import importlib
        import sys
        from hair_shadow import native
        library = native.load()
        addon_utils.disable(helpers.ADDON, default_set=True)
        importlib.reload(sys.modules[helpers.ADDON])
        self.assertIsNotNone(addon_utils.enable(helpers.ADDON, default_set=True))
        self.assert_registered()
        self.assertIs(sys.modules["hair_shadow.native"].load(), library)
        helpers.new_scene()
        helpers.add_camera()
        helpers.add_hair_emitter(parents=20)
        helpers.render()
        self.assertIsNone(helpers.last_frame()["error"])
