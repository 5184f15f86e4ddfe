"""core.render_job and core.passes: a synthetic scene through the library on the worker thread,
every method, cancellation from the calling thread, empty scenes, pass rectangles."""
import time
import unittest

import numpy as np

from hair_shadow import native
from hair_shadow.core import passes, render_job, scene as core_scene
from hair_shadow.core.hair import HairData
from hair_shadow.core.settings import METHOD_NAMES, RenderSettings

# A camera 4 m in front (-Y) of the origin looking at it along +Y, Z up (Blender's convention:
# the camera looks down its local -Z, so local Z points back towards -Y).
CAMERA = np.array([[1.0, 0.0, 0.0, 0.0],
                   [0.0, 0.0, -1.0, -4.0],
                   [0.0, 1.0, 0.0, 0.0],
                   [0.0, 0.0, 0.0, 1.0]])


def curtain(strands=120, per=16, y=0.0):
    """Vertical strands in the plane y, x in [-0.6, 0.6], z in [-0.5, 0.5]."""
    x = np.repeat(np.linspace(-0.6, 0.6, strands, dtype=np.float32), per)
    z = np.tile(np.linspace(-0.5, 0.5, per, dtype=np.float32), strands)
    points = np.ascontiguousarray(np.stack([x, np.full_like(x, y), z], axis=1))
    return HairData("curtain", points, np.arange(0, strands * per + 1, per, dtype=np.uint32),
                    default_radius=0.004, opacity=0.7)


def wall(y=0.5):
    """A square facing the camera behind the curtain: it receives the curtain's shadow."""
    positions = np.array([[-2, y, -2], [2, y, -2], [2, y, 2], [-2, y, 2]], np.float32)  # fills the frame
    return core_scene.MeshData("wall", positions, np.array([0, 1, 2, 0, 2, 3], np.uint32))


def scene(width=64, height=48, hair=True):
    s = core_scene.SceneData(width, height, camera=core_scene.CameraData(camera_to_world=CAMERA))
    if hair:
        s.hair.append(curtain())
    s.meshes.append(wall())
    # A sun travelling along +Y, from the camera's side: the curtain shadows the wall's middle.
    s.lights.append(core_scene.LightData("sun", native.LightType.SUN, direction=(0.0, 1.0, 0.0), power=3.0))
    return s


class RenderJobTest(unittest.TestCase):
    def test_frame_channels(self):
        frame = render_job.render_frame(scene(), RenderSettings(shadow_resolution=256))
        self.assertEqual(frame.rgba.shape, (48, 64, 4))
        for image in (frame.depth, frame.hair_alpha, frame.visibility):
            self.assertEqual(image.shape, (48, 64))
        self.assertGreater(frame.hair_alpha[24, 32], 0.1)            # the curtain, mid-frame
        self.assertEqual(frame.rgba[24, 32, 3], 1.0)                  # the wall behind it is opaque
        self.assertAlmostEqual(float(frame.depth[2, 2]), 4.5, delta=0.01)  # the wall's z distance
        self.assertFalse(frame.cancel_requested)
        self.assertGreater(frame.stats["lights"], 0)

    def test_wall_is_shadowed_behind_the_curtain(self):
        hair_frame = render_job.render_frame(scene(), RenderSettings(shadow_resolution=256))
        bare_frame = render_job.render_frame(scene(hair=False), RenderSettings(shadow_resolution=256))
        # Top rows: the wall above the curtain (z > 0.5 maps above row ~14 of 48) is unshadowed.
        self.assertAlmostEqual(float(hair_frame.visibility[3, 32]), 1.0, places=3)
        # Between two strands the camera sees the wall; its visibility there is the curtain's shadow.
        behind = hair_frame.visibility[20:28, 20:44]
        self.assertLess(float(behind.min()), 0.9)
        self.assertEqual(float(bare_frame.visibility.min()), 1.0)

    def test_every_method_renders(self):
        for method in METHOD_NAMES:
            with self.subTest(method=method):
                frame = render_job.render_frame(scene(32, 24), RenderSettings(method=method, shadow_resolution=64))
                self.assertGreater(float(frame.hair_alpha.max()), 0.1)
        for oit in ("clustered", "sorted"):
            frame = render_job.render_frame(scene(32, 24), RenderSettings(oit=oit, shadow_resolution=64))
            self.assertGreater(float(frame.hair_alpha.max()), 0.1)

    def test_cancel_from_the_calling_thread(self):
        big = scene(320, 240)
        big.hair = [curtain(strands=4000, per=64)]
        settings = RenderSettings(shadow_resolution=2048, kernel_width=8.0)
        started = time.perf_counter()
        stop_at = started + 0.3
        with self.assertRaises(native.HSError) as caught:
            render_job.render_frame(big, settings, should_stop=lambda: time.perf_counter() > stop_at)
        self.assertEqual(caught.exception.status, native.Status.CANCELLED)
        latency = time.perf_counter() - stop_at
        print(f"\nMEASURE core cancel latency {latency * 1000:.0f} ms")
        self.assertLess(latency, 5.0)

    def test_a_cancel_before_the_render_starts_still_lands(self):
        with self.assertRaises(native.HSError) as caught:
            big = scene(320, 240)
            big.hair = [curtain(strands=4000, per=64)]
            render_job.render_frame(big, RenderSettings(shadow_resolution=2048, kernel_width=8.0),
                                    should_stop=lambda: True, poll_interval=0.001)
        self.assertEqual(caught.exception.status, native.Status.CANCELLED)

    def test_errors_raise_on_the_calling_thread(self):
        bad = scene()
        bad.hair[0].points[5, 1] = np.nan
        with self.assertRaises(native.HSError) as caught:
            render_job.render_frame(bad, RenderSettings(shadow_resolution=64))
        self.assertEqual(caught.exception.status, native.Status.INVALID_ARGUMENT)

    def test_empty_scene_is_an_empty_frame(self):
        empty = core_scene.SceneData(16, 8, camera=core_scene.CameraData(camera_to_world=CAMERA))
        frame = render_job.render_frame(empty, RenderSettings())
        self.assertEqual(frame.rgba.max(), 0.0)
        self.assertEqual(frame.depth.min(), render_job.NO_DEPTH)
        self.assertEqual(frame.visibility.min(), 1.0)


class PassesTest(unittest.TestCase):
    def test_rows_flip_to_bottom_up(self):
        image = np.arange(12, dtype=np.float32).reshape(3, 4)  # row 0 at the top
        rect = passes.blender_rect(image)
        self.assertEqual(rect.shape, (12, 1))
        self.assertEqual(rect[:4, 0].tolist(), [8, 9, 10, 11])  # Blender's first row is the bottom one
        rgba = np.zeros((2, 2, 4), np.float32)
        rgba[0, :, 0] = 1.0
        rect = passes.blender_rect(rgba)
        self.assertEqual(rect.shape, (4, 4))
        self.assertEqual(rect[2:, 0].tolist(), [1.0, 1.0])

    def test_over_background(self):
        rgba = np.array([[[0.2, 0.0, 0.0, 0.5], [0.0, 0.0, 0.0, 0.0]]], np.float32)
        out = passes.over_background(rgba, (0.0, 0.4, 0.8))
        np.testing.assert_allclose(out[0, 0], (0.2, 0.2, 0.4, 1.0))
        np.testing.assert_allclose(out[0, 1], (0.0, 0.4, 0.8, 1.0))
        np.testing.assert_array_equal(passes.over_background(rgba, None), rgba)

    def test_pass_table(self):
        self.assertEqual(set(passes.PASSES), {"Combined", "Depth", "HairVisibility", "HairAlpha"})
        self.assertEqual(passes.PASSES["Combined"][1:3], (4, "RGBA"))
