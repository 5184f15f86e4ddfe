"""Session safety (issue 11): the add-on never takes the Blender session down. Enable / disable /
reload it 20 times, cancel renders at every stage, start a final render while another render runs
on a worker thread, and the viewport-style worker thread of the crash report: no crash, no leaked
thread, no growth in memory."""
import gc
import importlib
import os
import sys
import threading
import time
import unittest

import addon_utils
import numpy as np

import helpers

# Resident-set growth allowed over 20 enable/disable/reload cycles (each with a render): the
# add-on's Python modules and a frame's buffers are ~2 MB; a leak of a frame or of a module copy
# per cycle would add > 40 MB. The bound leaves room for Blender's allocator and Python's caches.
CYCLE_RSS_BOUND_KB = 16 * 1024


def os_threads():
    """Threads of this process as the kernel counts them (Python's and native ones, TBB's too)."""
    return len(os.listdir("/proc/self/task"))


def small_scene():
    helpers.new_scene(width=64, height=48, shadow_resolution=128)
    helpers.add_camera()
    helpers.add_hair_emitter(parents=150)
    helpers.add_light('SUN')


def core_scene(strands=400):
    """A bpy-free scene for render_job on a worker thread: a curtain of strands before a wall."""
    from hair_shadow import native
    from hair_shadow.core import scene as cs
    from hair_shadow.core.hair import HairData
    per = 16
    x = np.repeat(np.linspace(-0.6, 0.6, strands, dtype=np.float32), per)
    z = np.tile(np.linspace(-0.5, 0.5, per, dtype=np.float32), strands)
    points = np.ascontiguousarray(np.stack([x, np.zeros_like(x), z], axis=1))
    camera = np.array([[1, 0, 0, 0], [0, 0, -1, -4], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
    s = cs.SceneData(64, 48, camera=cs.CameraData(camera_to_world=camera))
    s.hair.append(HairData("curtain", points, np.arange(0, strands * per + 1, per, dtype=np.uint32),
                           default_radius=0.004, opacity=0.7))
    s.lights.append(cs.LightData("sun", native.LightType.SUN, direction=(0.0, 1.0, 0.0), power=3.0))
    return s


class EnableDisableReloadTest(unittest.TestCase):
    def tearDown(self):
        addon_utils.enable(helpers.ADDON, default_set=True)

    def test_20_cycles_without_growth_or_leaked_threads(self):
        small_scene()
        for _ in range(3):  # warm-up: TBB's worker pool, Blender's render buffers
            helpers.render()
        gc.collect()
        threads_before, rss_before = os_threads(), helpers.rss_kb()
        for cycle in range(20):
            addon_utils.disable(helpers.ADDON, default_set=True)
            if cycle % 4 == 3:  # the modules reloaded between disable and enable, as "Reload Scripts" does
                for name in sorted(n for n in sys.modules if n.startswith("hair_shadow")):
                    importlib.reload(sys.modules[name])
            self.assertIsNotNone(addon_utils.enable(helpers.ADDON, default_set=True), f"cycle {cycle}")
            small_scene()
            helpers.render()
            self.assertIsNone(helpers.last_frame()["error"], f"cycle {cycle}")
        gc.collect()
        threads_after, rss_after = os_threads(), helpers.rss_kb()
        print(f"MEASURE enable/disable/reload x20: threads {threads_before} -> {threads_after}, "
              f"VmRSS {rss_before} kB -> {rss_after} kB ({rss_after - rss_before:+d} kB, bound {CYCLE_RSS_BOUND_KB} kB)")
        self.assertEqual(threads_after, threads_before)
        self.assertLess(rss_after - rss_before, CYCLE_RSS_BOUND_KB)


class ConcurrentRenderTest(unittest.TestCase):
    def test_final_render_while_a_worker_renders(self):
        """A render on a worker thread (as the viewport will run one) and a final render on the main
        thread at the same time: each has its own context, both finish, neither disturbs the other."""
        from hair_shadow.core import render_job
        from hair_shadow.core.settings import RenderSettings
        small_scene()
        reference = render_job.render_frame(core_scene(), RenderSettings(backend="cpu", shadow_resolution=256))
        outcome = {}

        def worker():
            try:
                frames = [render_job.render_frame(core_scene(), RenderSettings(backend="cpu", shadow_resolution=256))
                          for _ in range(5)]
                outcome["frames"] = frames
            except Exception as e:  # noqa: BLE001
                outcome["error"] = e

        t = threading.Thread(target=worker)
        t.start()
        for _ in range(3):
            helpers.render()
            self.assertIsNone(helpers.last_frame()["error"])
        t.join(120)
        self.assertNotIn("error", outcome)
        for frame in outcome["frames"]:
            np.testing.assert_array_equal(frame.rgba, reference.rgba)  # deterministic: bit-identical


class CancelAtEveryStageTest(unittest.TestCase):
    def test_cancel_after_n_polls(self):
        """should_stop turns True at the n-th poll: before the worker enters the library (n = 0),
        during the shadow pass, during the camera view. Each render ends cancelled or complete,
        no thread is left behind, and the next render succeeds."""
        from hair_shadow import native
        from hair_shadow.core import render_job
        from hair_shadow.core.settings import RenderSettings
        settings = RenderSettings(backend="cpu", shadow_resolution=2048, kernel_width=6.0)
        # Warm-up on the same path (a cancelled render on a worker thread): TBB starts its worker
        # threads on first use and keeps them for the process; those are not leaks.
        try:
            render_job.render_frame(core_scene(3000), settings, should_stop=lambda: True, poll_interval=0.005)
        except native.HSError:
            pass
        render_job.render_frame(core_scene(), RenderSettings(backend="cpu", shadow_resolution=128))
        time.sleep(0.2)
        threads_before = os_threads()
        outcomes = []
        for n in (0, 1, 2, 3, 5, 8, 13, 21):
            polls = [0]

            def should_stop(n=n):
                polls[0] += 1
                return polls[0] > n

            try:
                render_job.render_frame(core_scene(3000), settings, should_stop=should_stop, poll_interval=0.005)
                outcomes.append("complete")
            except native.HSError as e:
                self.assertEqual(e.status, native.Status.CANCELLED, str(e))
                outcomes.append("cancelled")
        frame = render_job.render_frame(core_scene(), RenderSettings(backend="cpu", shadow_resolution=128))
        self.assertGreater(float(frame.hair_alpha.max()), 0.1)
        time.sleep(0.2)  # daemon workers have returned; let the OS reap them
        print(f"MEASURE cancel at every stage: {outcomes}, threads {threads_before} -> {os_threads()}")
        self.assertIn("cancelled", outcomes)
        self.assertEqual(os_threads(), threads_before)


class WorkerThreadCrashTest(unittest.TestCase):
    def test_worker_creates_auto_context_and_applies_settings_while_main_releases(self):
        """The crash report of issue 11 in Blender: a viewport-style worker thread creates an "auto"
        context and applies the settings while the main thread releases it."""
        from hair_shadow import native
        from hair_shadow.core.settings import RenderSettings
        settings = RenderSettings()
        for round_ in range(10):
            holder, errors = {}, []
            ready = threading.Event()

            def worker():
                ctx = native.Context("auto")
                holder["ctx"] = ctx
                ready.set()
                try:
                    while True:
                        settings.apply(ctx)
                except native.HSError as e:
                    if e.status != native.Status.INVALID_ARGUMENT:
                        errors.append(e)

            t = threading.Thread(target=worker)
            t.start()
            ready.wait(30)
            time.sleep(0.003 * round_)
            holder["ctx"].release()
            t.join(30)
            self.assertFalse(t.is_alive())
            self.assertEqual(errors, [])


if __name__ == "__main__":
    unittest.main()
