"""Rendering: passes in the result and in multilayer EXRs, values where the geometry says what they
must be (a region shadowed by hair is darker in HairVisibility), batch renders with -E."""
import math
import shutil
import tempfile
import unittest
from pathlib import Path

import bpy
import numpy as np

import helpers

CHANNELS = {"ViewLayer.Combined.R", "ViewLayer.Combined.G", "ViewLayer.Combined.B", "ViewLayer.Combined.A",
            "ViewLayer.Depth.Z", "ViewLayer.HairVisibility.X", "ViewLayer.HairAlpha.X"}
SHADOWED = (0.0, 0.3, 0.0)   # on the ground, under the layer of hair
LIT = (1.8, 0.3, 0.0)        # on the ground, in the open
HAIR = (0.0, -0.9, 1.0)      # on the layer's front edge


def build_shelf_scene(hair_count=1500):
    """A ground plane, and above it a horizontal layer of hair: strands grown along +X from a
    vertical emitter at x = -1 (the emitter itself hidden), lit by a sun from straight above."""
    scene = helpers.new_scene()
    bpy.ops.mesh.primitive_plane_add(size=8.0, location=(0.0, 0.0, 0.0))
    bpy.ops.mesh.primitive_plane_add(size=1.0, location=(-1.0, 0.0, 1.0), rotation=(0.0, math.radians(90.0), 0.0))
    emitter = bpy.context.object
    emitter.scale = (0.4, 2.0, 1.0)                   # 0.4 tall (z), 2 wide (y) once rotated
    emitter.rotation_euler = (0.0, math.radians(90.0), 0.0)  # normal along +X
    emitter.show_instancer_for_render = False
    emitter.modifiers.new("Hair", 'PARTICLE_SYSTEM')
    s = emitter.particle_systems[0].settings
    s.type = 'HAIR'
    s.count = hair_count
    s.hair_length = 2.0
    s.display_step = s.render_step = 2
    s.use_even_distribution = True
    helpers.hair_material(emitter, opacity=0.6)
    emitter.particle_systems[0].settings.material = 1
    helpers.add_light('SUN', location=(0.0, 0.0, 6.0), target=(0.0, 0.0, 0.0), energy=3.0)
    helpers.add_camera(location=(0.0, -6.0, 3.0), target=(0.0, 0.0, 0.0))
    return scene, emitter


class RenderPassesTest(unittest.TestCase):
    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="hairshadow-render-"))

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_passes_names_and_values(self):
        scene, _ = build_shelf_scene()
        passes = helpers.render_passes(self.tmp)
        self.assertIsNone(helpers.last_frame()["error"])
        self.assertEqual(set(passes), CHANNELS)
        visibility = passes["ViewLayer.HairVisibility.X"]
        alpha = passes["ViewLayer.HairAlpha.X"]
        combined = np.stack([passes[f"ViewLayer.Combined.{c}"] for c in "RGB"], axis=-1).mean(axis=-1)
        depth = passes["ViewLayer.Depth.Z"]
        shadowed, lit, hair = (helpers.pixel_of(p) for p in (SHADOWED, LIT, HAIR))
        # Geometry says: the ground under the hair is shadowed, the open ground is not.
        v_shadowed, v_lit = helpers.region_mean(visibility, shadowed), helpers.region_mean(visibility, lit)
        self.assertGreater(v_lit, 0.98)
        self.assertLess(v_shadowed, 0.8)
        self.assertLess(helpers.region_mean(combined, shadowed), 0.85 * helpers.region_mean(combined, lit))
        # No hair in front of either ground point; hair where the layer is.
        self.assertLess(helpers.region_mean(alpha, shadowed), 0.01)
        self.assertLess(helpers.region_mean(alpha, lit), 0.01)
        self.assertGreater(helpers.region_mean(alpha, hair, radius=1), 0.2)
        # Depth is the camera's z distance to the ground point (Blender's Z pass convention).
        world_to_camera = np.linalg.inv(np.array(scene.camera.matrix_world.normalized()))
        expected = -(world_to_camera @ np.array([*LIT, 1.0]))[2]
        self.assertAlmostEqual(helpers.region_mean(depth, lit, radius=0), expected, delta=0.02 * expected)
        # The sky has no depth (1e10, as Cycles writes) and no alpha with a transparent film.
        self.assertGreater(depth[0, 0], 1e9)
        self.assertEqual(passes["ViewLayer.Combined.A"][0, 0], 0.0)

    def test_result_rows_are_bottom_up(self):
        """A mesh only in the top half of the frame lands in the top rows of the saved image."""
        helpers.new_scene()
        helpers.add_camera(location=(0.0, -6.0, 0.0), target=(0.0, 0.0, 0.0))
        bpy.ops.mesh.primitive_cube_add(size=0.6, location=(0.0, 0.0, 1.0))
        helpers.add_light('SUN', location=(0.0, -5.0, 5.0))
        passes = helpers.render_passes(self.tmp)
        alpha = passes["ViewLayer.Combined.A"]
        top, bottom = alpha[:60].sum(), alpha[60:].sum()
        self.assertGreater(top, 100.0)
        self.assertEqual(bottom, 0.0)
        x, y = helpers.pixel_of((0.0, 0.0, 1.0))
        self.assertEqual(alpha[int(y), int(x)], 1.0)

    def test_render_region_is_the_full_frame_cropped(self):
        scene, _ = build_shelf_scene(hair_count=300)
        full = helpers.render_passes(self.tmp)["ViewLayer.HairAlpha.X"]
        render = scene.render
        render.use_border, render.use_crop_to_border = True, True
        # Exact pixel bounds (bottom-up), and ones whose float products fall just below them.
        for x0, x1, y0, y1 in ((32, 112, 36, 108), (13, 101, 7, 83)):
            render.border_min_x, render.border_max_x = x0 / 160, x1 / 160
            render.border_min_y, render.border_max_y = y0 / 120, y1 / 120
            region = helpers.render_passes(self.tmp)["ViewLayer.HairAlpha.X"]
            self.assertEqual(region.shape, (y1 - y0, x1 - x0))
            np.testing.assert_array_equal(region, full[120 - y1:120 - y0, x0:x1])
            self.assertGreater(region.max(), 0.2)

    def test_background_from_world_without_transparent_film(self):
        scene, _ = build_shelf_scene(hair_count=200)
        scene.render.film_transparent = False
        scene.world = bpy.data.worlds.new("W")
        scene.world.color = (0.25, 0.5, 0.75)
        passes = helpers.render_passes(self.tmp)
        np.testing.assert_allclose([passes[f"ViewLayer.Combined.{c}"][0, 0] for c in "RGBA"],
                                   (0.25, 0.5, 0.75, 1.0), atol=1e-3)

    def test_every_view_layer_gets_its_passes(self):
        scene, _ = build_shelf_scene(hair_count=200)
        second = scene.view_layers.new("Second")
        second.use_pass_z = False
        passes = helpers.render_passes(self.tmp)
        self.assertTrue(CHANNELS <= set(passes))
        self.assertIn("Second.HairVisibility.X", passes)
        self.assertIn("Second.Combined.A", passes)
        self.assertNotIn("Second.Depth.Z", passes)
        np.testing.assert_array_equal(passes["Second.HairAlpha.X"], passes["ViewLayer.HairAlpha.X"])

    def test_scene_without_depth_pass(self):
        scene, _ = build_shelf_scene(hair_count=200)
        scene.view_layers[0].use_pass_z = False
        passes = helpers.render_passes(self.tmp)
        self.assertEqual(set(passes), CHANNELS - {"ViewLayer.Depth.Z"})


class BatchRenderTest(unittest.TestCase):
    """`blender -b scene.blend -E HAIR_SHADOW ...` in a subprocess, the add-on installed in a
    throwaway user scripts folder."""

    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="hairshadow-batch-"))
        self.folders = helpers.UserFolders()

    def tearDown(self):
        self.folders.cleanup()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def save_scene(self, animate=False):
        scene, emitter = build_shelf_scene(hair_count=400)
        scene.render.engine = 'CYCLES'  # -E must switch it
        scene.render.image_settings.exr_codec = 'ZIP'
        if animate:
            scene.frame_start, scene.frame_end = 1, 2
            emitter.location.z = 1.0
            emitter.keyframe_insert("location", frame=1)
            emitter.location.z = 1.5
            emitter.keyframe_insert("location", frame=2)
        path = self.tmp / "scene.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
        return path

    def batch(self, blend, *frame_args, fmt="OPEN_EXR_MULTILAYER"):
        result = helpers.run_blender([str(blend), "--factory-startup", "--addons", helpers.ADDON, "-E", helpers.ENGINE,
                                      "-o", "//out_####", "-F", fmt, *frame_args], self.folders)
        self.assertEqual(result.returncode, 0, result.stdout[-3000:])
        self.assertNotIn("Error", result.stdout.replace("Error: Not freed memory", ""), result.stdout[-3000:])
        return result

    def test_single_frame_exr_and_png(self):
        blend = self.save_scene()
        out = self.batch(blend, "-f", "1")
        self.assertIn("Hair Shadow: frame 1:", out.stdout)
        channels = helpers.exr.read(str(self.tmp / "out_0001.exr"))
        self.assertEqual(set(channels), CHANNELS)
        self.assertGreater(channels["ViewLayer.HairAlpha.X"].max(), 0.2)
        self.batch(blend, "-f", "1", fmt="PNG")
        self.assertTrue((self.tmp / "out_0001.png").stat().st_size > 1000)

    def test_animation_reexports_every_frame(self):
        blend = self.save_scene(animate=True)
        out = self.batch(blend, "-a")
        self.assertIn("Hair Shadow: frame 1:", out.stdout)
        self.assertIn("Hair Shadow: frame 2:", out.stdout)
        first = helpers.exr.read(str(self.tmp / "out_0001.exr"))["ViewLayer.HairAlpha.X"]
        second = helpers.exr.read(str(self.tmp / "out_0002.exr"))["ViewLayer.HairAlpha.X"]
        self.assertGreater(np.abs(first - second).max(), 0.1)  # the hair moved with its emitter
