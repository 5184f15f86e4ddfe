"""Scenes at the edges (no hair, zero-length hair, nothing at all, 200K segments) and errors: a
native error becomes a report and an empty result, a missing library a clear message."""
import shutil
import tempfile
import time
import unittest
from pathlib import Path

import bpy

import helpers
from hair_shadow.export import scene as scene_export


def render_catching():
    """Renders; returns the RuntimeError text Blender raises when the engine set an error, or None."""
    try:
        helpers.render()
    except RuntimeError as e:
        return str(e)
    return None


class EdgeScenesTest(unittest.TestCase):
    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="hairshadow-edge-"))

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_no_hair(self):
        helpers.new_scene()
        helpers.add_camera()
        bpy.ops.mesh.primitive_monkey_add()
        helpers.add_light('SUN', location=(1, -3, 4))
        passes = helpers.render_passes(self.tmp)
        self.assertIsNone(helpers.last_frame()["error"])
        self.assertEqual(helpers.last_frame()["strands"], 0)
        self.assertEqual(passes["ViewLayer.HairAlpha.X"].max(), 0.0)
        self.assertGreater(passes["ViewLayer.Combined.A"].sum(), 100.0)
        self.assertEqual(passes["ViewLayer.HairVisibility.X"].min(), 1.0)  # nothing shadows

    def test_zero_length_hair(self):
        helpers.new_scene()
        helpers.add_camera()
        helpers.add_hair_emitter(parents=100, hair_length=0.0)
        helpers.add_light('SUN')
        passes = helpers.render_passes(self.tmp)
        self.assertIsNone(helpers.last_frame()["error"])
        self.assertEqual(helpers.last_frame()["strands"], 0)  # dropped: they draw and cast nothing
        self.assertEqual(passes["ViewLayer.HairAlpha.X"].max(), 0.0)
        self.assertGreater(passes["ViewLayer.Combined.A"].sum(), 100.0)  # the emitter still renders

    def test_nothing_to_render(self):
        helpers.new_scene()
        helpers.add_camera()
        helpers.add_light('SUN')
        passes = helpers.render_passes(self.tmp)
        self.assertIsNone(helpers.last_frame()["error"])
        self.assertTrue(any("nothing to render" in w for w in helpers.last_frame()["warnings"]))
        self.assertEqual(passes["ViewLayer.Combined.A"].max(), 0.0)
        self.assertGreater(passes["ViewLayer.Depth.Z"].min(), 1e9)

    def test_no_lights(self):
        helpers.new_scene()
        helpers.add_camera()
        helpers.add_hair_emitter(parents=100)
        passes = helpers.render_passes(self.tmp)
        self.assertIsNone(helpers.last_frame()["error"])
        self.assertGreater(passes["ViewLayer.HairAlpha.X"].max(), 0.1)

    def test_200k_segments_particle_hair_and_curves(self):
        """Scale: 1000 guides x 25 interpolated children x 8 segments = 200 000 segments."""
        helpers.new_scene()
        helpers.add_camera(location=(0, -7, 0))
        helpers.add_light('SUN', location=(2, -3, 5))
        emitter = helpers.add_hair_emitter(parents=1000, children=25, render_children=25, display_step=3,
                                           render_step=3, hair_length=0.4)
        depsgraph = bpy.context.evaluated_depsgraph_get()
        scene_export.export_scene(depsgraph)  # warm-up: the first evaluation builds the child cache
        # Wall time, and this thread's CPU time (what the export costs when the shared machine's
        # other jobs delay it; the figure the targets are compared with when the two differ).
        started, cpu_started = time.perf_counter(), time.thread_time()
        data = scene_export.export_scene(depsgraph)
        particle_ms = (time.perf_counter() - started) * 1000.0
        particle_cpu_ms = (time.thread_time() - cpu_started) * 1000.0
        self.assertEqual(data.segment_count, 200_000)
        started = time.perf_counter()
        helpers.render()
        render_s = time.perf_counter() - started
        info = helpers.last_frame()
        self.assertIsNone(info["error"])
        self.assertEqual(info["segments"], 200_000)
        # The same strands as a Curves object.
        bpy.context.view_layer.objects.active = emitter
        bpy.ops.curves.convert_from_particle_system()
        emitter.hide_viewport = True
        depsgraph = bpy.context.evaluated_depsgraph_get()
        started, cpu_started = time.perf_counter(), time.thread_time()
        data = scene_export.export_scene(depsgraph)
        curves_ms = (time.perf_counter() - started) * 1000.0
        curves_cpu_ms = (time.thread_time() - cpu_started) * 1000.0
        self.assertEqual(data.segment_count, 200_000)
        print(f"MEASURE 200K segments: particle hair export {particle_ms:.0f} ms (CPU {particle_cpu_ms:.0f} ms; "
              f"viewport, path cache), Curves export {curves_ms:.1f} ms (CPU {curves_cpu_ms:.1f} ms), render 160x120 shadow 256: {render_s:.2f} s "
              f"(export {info['export_ms']:.0f} ms, shadows {info['shadow_ms']:.0f} ms, "
              f"camera {info['camera_ms']:.0f} ms)")


class ErrorsTest(unittest.TestCase):
    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="hairshadow-errors-"))
        helpers.new_scene()
        helpers.add_camera()
        helpers.add_hair_emitter(parents=50)
        helpers.add_light('SUN')

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def assert_reported_and_empty(self, needle):
        error = render_catching()
        message = helpers.last_frame()["error"]
        self.assertIsNotNone(message)
        self.assertIn(needle, message)
        if error is not None:  # Blender raises the engine's error_set text from the operator
            self.assertIn(needle, error)
        passes = helpers.save_exr(self.tmp / "error.exr")
        self.assertEqual(passes["ViewLayer.Combined.A"].max(), 0.0)  # a clean, empty result

    def test_vulkan_backend_renders_or_is_reported_unsupported(self):
        from hair_shadow import native
        bpy.context.scene.hair_shadow.backend = 'vulkan'
        if native.backend_available('vulkan')[0]:
            self.assertIsNone(render_catching())
            self.assertIsNone(helpers.last_frame()["error"])
            self.assertEqual(helpers.last_frame()["camera_backend"], "vulkan")  # the whole frame on the device
        else:
            self.assert_reported_and_empty("Vulkan")

    def test_native_error_becomes_report(self):
        settings = bpy.context.scene.hair_shadow
        settings.shadow_resolution = 4096
        settings.memory_limit_mb = 16
        self.assert_reported_and_empty("memory_limit_mb")
        settings.memory_limit_mb = 4096
        settings.shadow_resolution = 256
        self.assertIsNone(render_catching())  # the next render is fine again
        self.assertIsNone(helpers.last_frame()["error"])

    def test_light_inside_hair_is_a_clear_error(self):
        helpers.add_light('POINT', location=(0.0, 0.0, 0.0), name="Inside")
        self.assert_reported_and_empty("inside")


class MissingLibraryTest(unittest.TestCase):
    def setUp(self):
        self.folders = helpers.UserFolders()

    def tearDown(self):
        self.folders.cleanup()

    def enable_in_subprocess(self, **env):
        probe = ("import bpy\n"
                 "try:\n"
                 "    bpy.context.scene.render.engine = 'HAIR_SHADOW'\n"
                 "    print('ENGINE REGISTERED')\n"
                 "except TypeError:\n"
                 "    print('ENGINE NOT REGISTERED')\n")
        return helpers.run_blender(["--factory-startup", "--addons", helpers.ADDON, "--python-expr", probe],
                                   self.folders, timeout=120, **env).stdout

    def test_missing_library_from_environment(self):
        out = self.enable_in_subprocess(HAIRSHADOW_LIBRARY="/nonexistent/libhairshadow.so")
        self.assertIn("the native library libhairshadow.so was not found", out)
        self.assertIn("/nonexistent/libhairshadow.so", out)
        self.assertIn("ENGINE NOT REGISTERED", out)

    def test_missing_bundled_library(self):
        out = self.enable_in_subprocess(HAIRSHADOW_LIBRARY="")
        self.assertIn("the native library libhairshadow.so was not found", out)
        self.assertIn("hair_shadow/lib/libhairshadow.so", out)
        self.assertIn("HAIRSHADOW_LIBRARY", out)  # says how to fix it
        self.assertIn("ENGINE NOT REGISTERED", out)

    def test_present_library_registers(self):
        self.assertIn("ENGINE REGISTERED", self.enable_in_subprocess())
