"""A long session: 100 renders without memory growth, and a render cancelled mid-frame."""
import gc
import shutil
import signal
import subprocess
import tempfile
import time
import unittest
from pathlib import Path

import bpy

import helpers

RENDERS = 100
WARMUP = 10
# Resident-set growth allowed over 100 renders after the warm-up. The frame's own buffers (hair
# arrays, the native scene and image) are ~2 MB; a leak of even one of them per frame would add
# ~200 MB. Measured on 3.4.1: a few hundred kB, from Blender's allocator.
RSS_BOUND_KB = 8 * 1024


class MemoryTest(unittest.TestCase):
    def test_no_growth_over_100_renders(self):
        helpers.new_scene()
        helpers.add_camera()
        helpers.add_hair_emitter(parents=300, children=3)
        helpers.add_light('SUN')
        for _ in range(WARMUP):
            helpers.render()
        gc.collect()
        before = helpers.rss_kb()
        started = time.perf_counter()
        for _ in range(RENDERS):
            helpers.render()
            self.assertIsNone(helpers.last_frame()["error"])
        gc.collect()
        after = helpers.rss_kb()
        print(f"MEASURE memory: VmRSS {before} kB -> {after} kB over {RENDERS} renders "
              f"({after - before:+d} kB, bound {RSS_BOUND_KB} kB), {(time.perf_counter() - started) / RENDERS * 1000:.0f} ms "
              f"per render of {helpers.last_frame()['segments']} segments")
        self.assertLess(after - before, RSS_BOUND_KB)


class CancelTest(unittest.TestCase):
    """A batch render that would take minutes (1 s of warning, then SIGINT, which is how Blender's
    background mode sets the break flag test_break() reads) must stop within seconds."""

    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="hairshadow-cancel-"))
        self.folders = helpers.UserFolders()

    def tearDown(self):
        self.folders.cleanup()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_sigint_cancels_within_the_frame(self):
        scene = helpers.new_scene()
        helpers.add_camera(location=(0, -8, 0))
        helpers.add_hair_emitter(parents=2000, children=10, render_children=10, hair_length=1.0, render_step=3)
        helpers.add_light('SUN')
        # Wide strand kernels make every segment touch many texels: minutes per frame, little memory.
        scene.hair_shadow.shadow_resolution = 1024
        scene.hair_shadow.kernel_width = 12.0
        blend = self.tmp / "heavy.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
        cmd = [bpy.app.binary_path, "-b", str(blend), "--factory-startup", "--addons", helpers.ADDON,
               "-E", helpers.ENGINE, "-o", str(self.tmp / "out_####"), "-F", "PNG", "-f", "1"]
        process = subprocess.Popen(cmd, env=self.folders.env(PYTHONUNBUFFERED=1), stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        lines = []
        try:
            for line in process.stdout:
                lines.append(line)
                if "Hair Shadow: frame 1: exported" in line:
                    break
            time.sleep(1.0)  # the native render is under way
            signalled = time.perf_counter()
            process.send_signal(signal.SIGINT)
            rest, _ = process.communicate(timeout=60)
            stopped = time.perf_counter() - signalled
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
        output = "".join(lines) + rest
        self.assertIn("Hair Shadow: render cancelled", output, output[-2000:])
        self.assertNotIn("Hair Shadow: frame 1: 160x120", output)  # the frame did not finish
        print(f"MEASURE cancel: process gone {stopped:.2f} s after SIGINT")
        self.assertLess(stopped, 10.0)
