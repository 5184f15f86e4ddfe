"""Session safety (issue 11): the add-on never takes the Blender session down. Enable / disable /
reload it 20 times, cancel renders at every stage, start a final render while another render runs
on a worker thread, reload the .blend while renders run, and the viewport-style worker thread of
the crash report: no crash, no leaked thread, no growth in memory."""
import gc
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import unittest
from pathlib import Path

import addon_utils
import bpy
import numpy as np

import helpers

# Resident-set growth allowed over 20 enable/disable/reload cycles (each with a render): the
# add-on's Python modules and a frame's buffers are ~2 MB; a leak of a frame or of a module copy
# per cycle would add > 40 MB. The bound leaves room for Blender's allocator and Python's caches.
CYCLE_RSS_BOUND_KB = 16 * 1024


def os_threads():
    """Threads of this process as the kernel counts them (Python's and native ones, TBB's too),
    less jemalloc's: Blender's allocator starts a background thread per arena on demand and keeps
    it ("jemalloc_bg_thd"); a file load or a burst of allocations starts one. Not ours."""
    return len([n for n in thread_names() if n != "jemalloc_bg_thd"])


def thread_names():
    """The kernel's name of each thread of this process, sorted (for a report of what changed)."""
    names = []
    for task in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{task}/comm") as f:
                names.append(f.read().strip())
        except OSError:  # ended meanwhile
            pass
    return sorted(names)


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


class ReloadBlendDuringRenderTest(unittest.TestCase):
    """Loading a .blend (bpy.ops.wm.open_mainfile) while renders run.

    In Blender's UI a final render is a job: loading a file first kills every job (the render's
    test_break() turns True, and Blender waits for the job to end), so the engine sees a cancel,
    which CancelAtEveryStageTest and test_session's SIGINT test cover. In background mode a final
    render is synchronous, so the only way to load a file during one is from a handler that runs
    inside it (render_stats, called by every update_stats); the second test does that. Renders on
    the add-on's worker threads (the viewport's, render_job's) do run while the main thread loads a
    file; the first test does that."""

    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="hairshadow-reload-"))

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_reload_while_a_worker_renders(self):
        """A worker thread renders frames (as the viewport's worker does, on its own context) while
        the main thread loads the .blend 5 times: every load finishes, the worker's frames are
        bit-identical to one rendered alone, no thread is left, and a final render in the loaded
        file succeeds."""
        from hair_shadow.core import render_job
        from hair_shadow.core.settings import RenderSettings
        small_scene()
        blend = self.tmp / "scene.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
        settings = RenderSettings(backend="cpu", shadow_resolution=256)
        reference = render_job.render_frame(core_scene(), settings)
        helpers.render()
        gc.collect()
        threads_before = os_threads()
        outcome, loads, frame_ends = {}, [], []
        stop = threading.Event()

        def worker():
            frames = []
            try:
                while not stop.is_set() or len(frames) < 3:
                    frames.append(render_job.render_frame(core_scene(), settings))
                    frame_ends.append(time.perf_counter())
            except Exception as e:  # noqa: BLE001
                outcome["error"] = e
            outcome["frames"] = frames

        t = threading.Thread(target=worker)
        t.start()
        loads_started = time.perf_counter()
        for _ in range(5):
            loads.append(bpy.ops.wm.open_mainfile(filepath=str(blend)))
        loads_ended = time.perf_counter()
        stop.set()
        t.join(120)
        self.assertFalse(t.is_alive())
        self.assertNotIn("error", outcome)
        self.assertEqual(loads, [{'FINISHED'}] * 5)
        # The worker renders back to back from before the first load: a frame ending after the
        # first load began was being rendered while the file loaded.
        self.assertGreater(frame_ends[0], loads_started)
        for frame in outcome["frames"]:
            np.testing.assert_array_equal(frame.rgba, reference.rgba)
        self.assertEqual(bpy.context.scene.render.engine, helpers.ENGINE)
        helpers.render()
        self.assertIsNone(helpers.last_frame()["error"])
        gc.collect()
        time.sleep(0.2)  # the worker's threads have returned; let the OS reap them
        print(f"MEASURE reload x5 ({(loads_ended - loads_started) * 1000:.0f} ms) while a worker rendered "
              f"{len(outcome['frames'])} frames (first done {(frame_ends[0] - loads_started) * 1000:.0f} ms after the "
              f"first load began): "
              f"threads {threads_before} -> {os_threads()} (jemalloc's not counted; all now: {thread_names()})")
        self.assertEqual(os_threads(), threads_before)

    def test_reload_from_a_handler_inside_a_background_final_render(self):
        """A render_stats handler loads the .blend while our engine's native render runs. Blender
        3.4.1 then frees the render engine under render() (its Python object reports "StructRNA ...
        has been removed"): the add-on must notice, touch nothing of it, release its context (which
        cancels the worker's render) and return. What Blender does after render() returns is not
        the add-on's to decide: 3.4.1 then dies with SIGSEGV in its own render pipeline, with or
        without this add-on's engine code on the stack (docs/RELIABILITY.md section 7), so the test
        accepts that exit status and checks everything the add-on does before it."""
        scene = helpers.new_scene()
        helpers.add_camera(location=(0, -8, 0))
        helpers.add_hair_emitter(parents=2000, children=10, render_children=10, hair_length=1.0, render_step=3)
        helpers.add_light('SUN')
        scene.hair_shadow.shadow_resolution = 1024
        scene.hair_shadow.kernel_width = 12.0  # seconds of native render: update_stats runs meanwhile
        blend = self.tmp / "heavy.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
        probe = self.tmp / "probe.py"
        probe.write_text("""
import bpy
from hair_shadow import final_render
state = {"loaded": False}

@bpy.app.handlers.persistent
def on_stats(*args):
    # Once the scene is exported (last_frame has its counts) the native render runs on its worker.
    if not state["loaded"] and final_render.last_frame.get("strands") is not None:
        state["loaded"] = True
        print("PROBE loading the .blend during the render", flush=True)
        print("PROBE open_mainfile:", bpy.ops.wm.open_mainfile(filepath=bpy.data.filepath), flush=True)

bpy.app.handlers.render_stats.append(on_stats)
bpy.ops.render.render()
print("PROBE render returned:", final_render.last_frame.get("error"), flush=True)
""")
        folders = helpers.UserFolders()
        try:
            result = helpers.run_blender([str(blend), "--factory-startup", "--addons", helpers.ADDON,
                                          "--python", str(probe)], folders, timeout=300)
        finally:
            folders.cleanup()
        out = result.stdout
        self.assertIn("PROBE open_mainfile: {'FINISHED'}", out, out[-3000:])
        self.assertIn("Hair Shadow: render abandoned: Blender freed the render engine during the render", out,
                      out[-3000:])
        self.assertNotIn("Traceback", out, out[-3000:])  # nothing of ours raised
        # 0 if Blender survives its own render pipeline afterwards; -11 (SIGSEGV) is 3.4.1's.
        print(f"MEASURE reload inside a background final render: the engine returned cleanly; Blender's exit "
              f"status afterwards {result.returncode}")
        self.assertIn(result.returncode, (0, -11), out[-3000:])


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
