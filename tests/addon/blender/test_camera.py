"""Camera framing: known points land where Blender's own projection (bpy_extras world_to_camera_view,
the camera's view_frame) and Cycles put them, for perspective and orthographic cameras, both
sensor fits, portrait and landscape frames, and lens shift."""
import shutil
import tempfile
import unittest
from pathlib import Path

import bpy
import numpy as np

import helpers

MARKERS = {  # world centre -> the colour channel identifying it
    (0.0, 0.0, 0.0): 0,
    (0.8, 0.3, 0.5): 1,
    (-0.7, -0.4, -0.45): 2,
}
RADIUS = 0.15
TOLERANCE_PX = 0.25  # measured agreement: within 0.15 px of both references

CAMERAS = {
    "perspective landscape": dict(size=(160, 120)),
    "perspective portrait": dict(size=(120, 160)),
    "sensor fit vertical": dict(size=(160, 120), sensor_fit='VERTICAL', sensor_height=18.0),
    "sensor fit horizontal portrait": dict(size=(120, 160), sensor_fit='HORIZONTAL', sensor_width=30.0),
    "lens shift": dict(size=(160, 120), shift_x=0.12, shift_y=-0.08, lens=40.0),
    "orthographic shifted": dict(size=(160, 120), type='ORTHO', ortho_scale=3.2, shift_x=-0.05, shift_y=0.06),
}


def build(config):
    scene = helpers.new_scene(*config["size"])
    scene.hair_shadow.ambient = 1.0  # no lights: each marker shows its own colour
    for centre, channel in MARKERS.items():
        bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=3, radius=RADIUS, location=centre)
        marker = bpy.context.object
        color = [0.0, 0.0, 0.0, 1.0]
        color[channel] = 1.0
        material = bpy.data.materials.new(f"Marker{channel}")
        material.diffuse_color = color
        material.use_nodes = True  # for Cycles: an emission of the same colour
        tree = material.node_tree
        emission = tree.nodes.new("ShaderNodeEmission")
        emission.inputs["Color"].default_value = color
        tree.links.new(emission.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
        tree.nodes.remove(tree.nodes["Principled BSDF"])
        marker.data.materials.append(material)
    settings = {k: v for k, v in config.items() if k != "size"}
    camera = helpers.add_camera(location=(0.6, -5.0, 0.8), target=(0.0, 0.0, 0.0), **settings)
    return scene, camera


def centroids(passes):
    """Per marker colour channel, the intensity-weighted centroid (x, y) in pixels, y down."""
    out = {}
    for channel, name in enumerate("RGB"):
        w = np.clip(passes[f"ViewLayer.Combined.{name}"], 0.0, None)
        h, wd = w.shape
        ys, xs = np.mgrid[0:h, 0:wd] + 0.5
        total = w.sum()
        out[channel] = ((w * xs).sum() / total, (w * ys).sum() / total) if total > 0 else None
    return out


class CameraFramingTest(unittest.TestCase):
    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="hairshadow-camera-"))

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_known_points_against_world_to_camera_view(self):
        for label, config in CAMERAS.items():
            with self.subTest(camera=label):
                scene, camera = build(config)
                passes = helpers.render_passes(self.tmp)
                self.assertIsNone(helpers.last_frame()["error"])
                got = centroids(passes)
                world_to_camera = np.linalg.inv(np.array(camera.matrix_world.normalized()))
                for centre, channel in MARKERS.items():
                    expected = helpers.pixel_of(centre)
                    self.assertIsNotNone(got[channel], f"marker {channel} missing")
                    np.testing.assert_allclose(got[channel], expected, atol=TOLERANCE_PX,
                                               err_msg=f"{label}: marker at {centre}")
                    # Depth at the marker's centre pixel: its front surface, the z distance.
                    z = -(world_to_camera @ np.array([*centre, 1.0]))[2]
                    depth = passes["ViewLayer.Depth.Z"][int(expected[1]), int(expected[0])]
                    self.assertAlmostEqual(float(depth), z - RADIUS, delta=0.3 * RADIUS)

    def test_framing_matches_cycles(self):
        for label in ("lens shift", "sensor fit horizontal portrait", "orthographic shifted"):
            with self.subTest(camera=label):
                scene, _ = build(CAMERAS[label])
                ours = centroids(helpers.render_passes(self.tmp))
                scene.render.engine = 'CYCLES'
                scene.cycles.samples = 16
                scene.cycles.device = 'CPU'
                scene.render.filter_size = 0.01  # a box of one pixel, as our meshes are point sampled
                scene.cycles.use_denoising = False
                cycles = centroids(helpers.render_passes(self.tmp))
                for channel in MARKERS.values():
                    np.testing.assert_allclose(ours[channel], cycles[channel], atol=TOLERANCE_PX,
                                               err_msg=f"{label}: marker {channel}")
