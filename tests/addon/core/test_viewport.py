"""core.viewport: the viewport session's worker under plain Python: coarse then full frames, maps
kept across a camera change, object and light updates by key, cancellation by a newer request,
bad states reported in the status (never raised), and the worker ending on close()."""
import threading
import time
import unittest

import numpy as np

from hair_shadow import native
from hair_shadow.core import scene as core_scene, viewport
from hair_shadow.core.settings import RenderSettings

from test_render_job import CAMERA, curtain, wall

WAIT_S = 60.0  # generous: the machine is shared by several builds; a hang still fails


def snapshot(hair=None, lights=None, mesh=True):
    snap = viewport.SceneSnapshot()
    if hair is not False:
        snap.objects[("curtain", "psys", 0)] = hair or curtain()
    if mesh:
        snap.objects[("wall", "mesh", 0)] = wall()
    snap.lights = lights if lights is not None else [
        core_scene.LightData("sun", native.LightType.SUN, direction=(0.0, 1.0, 0.0), power=3.0)]
    return snap


def request(camera=CAMERA, width=64, height=48):
    return viewport.ViewRequest(camera=core_scene.CameraData(camera_to_world=camera), width=width, height=height)


def orbit(angle):
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    return rot @ CAMERA


class Recorder:
    def __init__(self):
        self.calls = 0
        self.lock = threading.Lock()

    def __call__(self):
        with self.lock:
            self.calls += 1


def wait_full(session, after_serial=0, generation=None):
    deadline = time.perf_counter() + WAIT_S
    while time.perf_counter() < deadline:
        frame = session.latest()
        if frame is not None and frame.serial > after_serial and frame.full and \
                (generation is None or frame.generation == generation):
            return frame
        text, error = session.status()
        if error:
            raise AssertionError(f"session error: {error}")
        time.sleep(0.01)
    raise AssertionError("no full frame in time")


def wait_status(session, predicate):
    deadline = time.perf_counter() + WAIT_S
    while time.perf_counter() < deadline:
        text, error = session.status()
        if predicate(text, error):
            return text, error
        time.sleep(0.01)
    raise AssertionError(f"status never matched; last {session.status()}")


class ViewportCameraTest(unittest.TestCase):
    def test_perspective_matrix_round_trip(self):
        # A Blender-style window matrix for lens 50 on a 36 mm horizontal sensor, 200x100 px, with
        # shift: P[0][0] = 2 lens / sensor, P[1][1] = P[0][0] * w / h, P[0][2] = 2 shift_x.
        w, h = 200, 100
        P = np.zeros((4, 4))
        P[0, 0] = 2 * 50 / 36
        P[1, 1] = P[0, 0] * w / h
        P[0, 2], P[1, 2] = 0.2, 0.1
        P[2, 2], P[2, 3], P[3, 2] = -1.0002, -0.20002, -1.0
        cam = viewport.view_camera(P, np.linalg.inv(CAMERA), True, w, h, 0.1, 1000)
        self.assertAlmostEqual(cam.lens_mm, 50.0, places=4)
        self.assertAlmostEqual(cam.shift_x, 0.1, places=6)
        self.assertAlmostEqual(cam.shift_y, 0.05 * h / w, places=6)
        np.testing.assert_allclose(cam.camera_to_world, CAMERA, atol=1e-12)

    def test_ortho_moves_back_by_the_negative_near_plane(self):
        w, h = 100, 100
        P = np.eye(4)
        P[0, 0] = P[1, 1] = 2 / 8.0            # ortho_scale 8
        near, far = -50.0, 50.0
        P[2, 2], P[2, 3] = -2 / (far - near), -(far + near) / (far - near)
        cam = viewport.view_camera(P, np.linalg.inv(CAMERA), False, w, h, 0.1, 100)
        self.assertAlmostEqual(cam.ortho_scale, 8.0, places=5)
        self.assertAlmostEqual(cam.clip_end - cam.clip_start, 100.0, delta=0.01)
        # The camera's +Z column is (0, -1, 0): the origin moved 50 m back along it.
        np.testing.assert_allclose(cam.camera_to_world[:3, 3], CAMERA[:3, 3] + CAMERA[:3, 2] * 50.0, atol=1e-9)


class ViewportSessionTest(unittest.TestCase):
    def setUp(self):
        self.notify = Recorder()
        self.session = viewport.ViewportSession(RenderSettings(backend="cpu", shadow_resolution=128, threads=2),
                                                notify=self.notify)

    def tearDown(self):
        self.session.close()
        self.assertTrue(self.session.join(WAIT_S), "the worker ends after close()")

    def test_coarse_then_full_then_orbit_reuses_maps(self):
        s = self.session
        s.update_scene(snapshot())
        s.update_view(request())
        full = wait_full(s)
        self.assertEqual(full.rgba.shape, (48, 64, 4))
        self.assertEqual(full.rgba.dtype, np.float32)
        self.assertTrue(full.rgba.flags.c_contiguous)
        self.assertGreater(full.stats["maps_built"], 0)
        self.assertGreater(self.notify.calls, 0, "the worker notifies (tag_redraw) after frames")
        self.assertGreater(float(full.rgba[..., 3].max()), 0.9, "the wall and curtain drew")

        s.update_view(request(orbit(0.3)))
        coarse_seen = []
        deadline = time.perf_counter() + WAIT_S
        while time.perf_counter() < deadline:
            f = s.latest()
            if f.serial > full.serial and not f.full:
                coarse_seen.append(f)
            if f.serial > full.serial and f.full:
                break
            time.sleep(0.002)
        after = s.latest()
        self.assertTrue(after.full)
        self.assertEqual(after.stats["maps_reused"], after.stats["lights"], "an orbit rebuilds no map")
        self.assertEqual(after.stats["maps_built"], 0)
        self.assertFalse(np.array_equal(after.rgba, full.rgba), "the orbit changed the image")
        opts = viewport.ViewportOptions()
        for c in coarse_seen:
            h, w = c.rgba.shape[:2]
            self.assertEqual(c.rgba.shape[2], 4)
            self.assertTrue(64 / opts.max_coarse_divider - 1 <= w <= 64 / opts.min_coarse_divider + 1,
                            f"the coarse pass's side within its divider's bounds: {w}")
            self.assertEqual((w, h), c.stats["size"])
            self.assertEqual(c.stats["maps_reused"], c.stats["lights"],
                             "after an orbit even the coarse pass uses the full maps")

    def test_light_and_object_updates_rebuild_what_they_reach(self):
        s = self.session
        base = snapshot()
        s.update_scene(base)
        s.update_view(request())
        first = wait_full(s)
        # The same objects (identity) with a new light: only the light's map is rebuilt.
        moved = viewport.SceneSnapshot(objects=dict(base.objects), lights=[core_scene.LightData(
            "sun", native.LightType.SUN, direction=(0.3, 1.0, 0.0), power=3.0)])
        s.update_scene(moved)
        second = wait_full(s, first.serial, s.generation)
        self.assertEqual(second.stats["maps_built"], 1)
        self.assertFalse(np.array_equal(second.rgba, first.rgba), "the moved light changed the shadows")
        # A new HairData object under the same key: updated in place (a caster: the map rebuilds).
        changed = viewport.SceneSnapshot(objects=dict(moved.objects), lights=moved.lights)
        changed.objects[("curtain", "psys", 0)] = curtain(strands=60)
        s.update_scene(changed)
        third = wait_full(s, second.serial, s.generation)
        self.assertEqual(third.stats["maps_built"], 1)
        # The same snapshot again: nothing to rebuild.
        s.update_scene(viewport.SceneSnapshot(objects=dict(changed.objects), lights=list(changed.lights)))
        fourth = wait_full(s, third.serial, s.generation)
        self.assertEqual(fourth.stats["maps_reused"], 1)
        np.testing.assert_array_equal(fourth.rgba, third.rgba)
        # The curtain removed: the wall alone, unshadowed.
        s.update_scene(viewport.SceneSnapshot(objects={("wall", "mesh", 0): changed.objects[("wall", "mesh", 0)]},
                                              lights=list(changed.lights)))
        fifth = wait_full(s, fourth.serial, s.generation)
        self.assertGreater(float(fifth.rgba[24, 32, :3].mean()), float(fourth.rgba[24, 32, :3].mean()),
                           "without the curtain the wall's middle is lit")

    def test_newer_request_cancels_and_only_the_newest_is_published_full(self):
        s = self.session
        s.update_scene(snapshot())
        s.update_view(request(width=320, height=240))
        for k in range(6):  # a burst of orbits, each cancelling the one before
            s.update_view(request(orbit(0.05 * (k + 1)), width=320, height=240))
            time.sleep(0.01)
        final = wait_full(s, 0, s.generation)
        self.assertEqual(final.generation, s.generation)
        self.assertEqual(final.view.camera.camera_to_world.tolist(), orbit(0.05 * 6).tolist())

    def test_bad_states_show_in_the_status(self):
        s = self.session
        s.update_scene(snapshot(hair=False, mesh=False))
        s.update_view(request())
        text, error = wait_status(s, lambda t, e: t.startswith("Nothing to draw"))
        self.assertIn("no hair", text)
        self.assertIsNone(error, "an empty scene is a state, not an error")
        self.assertTrue(s.latest().stats.get("empty"))
        # No lights: hair still draws (ambient only); no error.
        s.update_scene(snapshot(lights=[]))
        frame = wait_full(s, 0, s.generation)
        self.assertIsNone(s.status()[1])
        self.assertEqual(frame.stats["lights"], 0)
        # A library error in the worker: a perspective light inside the hair is refused.
        inside = [core_scene.LightData("pt", native.LightType.POINT, position=(0.0, 0.0, 0.0), power=10.0)]
        s.update_scene(snapshot(lights=inside))
        text, error = wait_status(s, lambda t, e: e is not None)
        self.assertEqual(text, "Error")
        # ... and the session recovers on the next good request.
        s.update_scene(snapshot())
        wait_full(s, 0, s.generation)
        self.assertIsNone(s.status()[1])

    def test_unknown_backend_is_reported_not_raised(self):
        other = viewport.ViewportSession(RenderSettings(backend="cpu", method="dc"))
        try:
            bad = RenderSettings(backend="cpu", shadow_resolution=5)  # below the library's minimum
            other.update_scene(snapshot(), bad)
            other.update_view(request())
            text, error = wait_status(other, lambda t, e: e is not None)
            self.assertIn("shadow_resolution", error)
        finally:
            other.close()
            self.assertTrue(other.join(WAIT_S))


class FrameLog:
    """Every frame the session publishes, in order: notify() runs on the worker right after each
    publish (and status change), before the worker goes on, so latest() then is the new frame."""

    def __init__(self):
        self.session = None
        self.frames = []
        self.on_frame = None
        self.lock = threading.Lock()

    def __call__(self):
        frame = self.session.latest() if self.session is not None else None
        with self.lock:
            if frame is None or (self.frames and self.frames[-1].serial == frame.serial):
                return
            self.frames.append(frame)
        if self.on_frame is not None:
            self.on_frame(frame)

    def of(self, generation):
        with self.lock:
            return [f for f in self.frames if f.generation == generation]


class ViewportProgressTest(unittest.TestCase):
    """The coarse pass, its adaptive size, and cancellation, asserted on what is published (never
    on timings)."""

    def session(self, options=None, **settings):
        log = FrameLog()
        settings = dict(dict(backend="cpu", shadow_resolution=128, threads=2), **settings)
        s = viewport.ViewportSession(RenderSettings(**settings),
                                     notify=log, options=options)
        log.session = s
        self.addCleanup(lambda: (s.close(), self.assertTrue(s.join(WAIT_S), "the worker ends after close()")))
        return s, log

    def test_adapt_coarse_stays_within_bounds(self):
        o = viewport.ViewportOptions()
        div, step = o.coarse_divider, o.coarse_strand_step
        for _ in range(20):  # always 100x over budget: the step tops out first, then the divider
            div, step = viewport.adapt_coarse(div, step, 100.0 * o.coarse_budget_ms, o.coarse_budget_ms, o)
            self.assertTrue(1.0 <= step <= o.max_coarse_strand_step)
            self.assertTrue(o.min_coarse_divider <= div <= o.max_coarse_divider)
        self.assertEqual((div, step), (o.max_coarse_divider, o.max_coarse_strand_step))
        for _ in range(20):  # always 100x under: every strand, then the largest coarse image
            div, step = viewport.adapt_coarse(div, step, o.coarse_budget_ms / 100.0, o.coarse_budget_ms, o)
        self.assertEqual((div, step), (o.min_coarse_divider, 1.0))
        # On budget: nothing moves.
        self.assertEqual(viewport.adapt_coarse(4.0, 8.0, o.coarse_budget_ms, o.coarse_budget_ms, o), (4.0, 8.0))
        # One measurement moves the step by at most 4x (a noisy frame cannot swing it further).
        self.assertEqual(viewport.adapt_coarse(4.0, 2.0, 1e9, o.coarse_budget_ms, o)[1], 8.0)
        # No measurement (0 ms) leaves both.
        self.assertEqual(viewport.adapt_coarse(4.0, 8.0, 0.0, o.coarse_budget_ms, o), (4.0, 8.0))

    def orbit_frames(self, s, log, count, width=64, height=48):
        s.update_scene(snapshot())
        frames = []
        for k in range(count):
            s.update_view(request(orbit(0.1 * k), width=width, height=height))
            wait_full(s, 0, s.generation)
            frames.append(log.of(s.generation))
        return frames

    def test_coarse_frame_precedes_the_full_one(self):
        s, log = self.session()
        for frames in self.orbit_frames(s, log, 3, width=128, height=96):
            self.assertEqual([f.full for f in frames], [False, True], "one coarse frame, then the full one")
            coarse, full = frames
            self.assertLess(coarse.rgba.shape[1], full.rgba.shape[1])
            self.assertEqual(full.rgba.shape, (96, 128, 4))
            self.assertEqual(full.stats["strand_step"], 1, "the full frame draws every strand")
            self.assertGreaterEqual(coarse.stats["strand_step"], 1)
            self.assertLess(coarse.serial, full.serial)
            for f in frames:  # where the time went is in every frame's stats
                for key in ("render_ms", "copy_ms", "sync_ms", "queue_ms", "since_request_ms"):
                    self.assertGreaterEqual(f.stats[key], 0.0, key)
                names = [name for name, _ in f.stats["timings"]]
                self.assertIn("hair setup", names)
                self.assertIn("composite", names)

    def test_coarse_size_adapts_to_its_budget_within_bounds(self):
        # A budget no frame can meet: the coarse pass goes to its cheapest (every 32nd strand, an
        # eighth of each side) and stays there.
        o = viewport.ViewportOptions(coarse_budget_ms=1e-6)
        s, log = self.session(o)
        frames = self.orbit_frames(s, log, 6, width=256, height=192)
        last = frames[-1][0]
        self.assertFalse(last.full)
        self.assertEqual(last.stats["strand_step"], o.max_coarse_strand_step)
        self.assertEqual(last.stats["size"], (256 // 8, 192 // 8))
        # A budget every frame meets: every strand, half of each side.
        o = viewport.ViewportOptions(coarse_budget_ms=1e7)
        s, log = self.session(o)
        last = self.orbit_frames(s, log, 6, width=256, height=192)[-1][0]
        self.assertEqual(last.stats["strand_step"], 1)
        self.assertEqual(last.stats["size"], (128, 96))
        # Not adaptive: the fixed first choice.
        o = viewport.ViewportOptions(coarse_budget_ms=1e-6, adaptive=False)
        s, log = self.session(o)
        last = self.orbit_frames(s, log, 3, width=256, height=192)[-1][0]
        self.assertEqual(last.stats["size"], (64, 48))
        self.assertEqual(last.stats["strand_step"], int(o.coarse_strand_step))

    def test_a_light_move_builds_its_coarse_map_small(self):
        s, log = self.session()
        s.update_scene(snapshot())
        s.update_view(request())
        wait_full(s, 0, s.generation)
        base = snapshot()
        s.update_scene(viewport.SceneSnapshot(objects=base.objects, lights=[core_scene.LightData(
            "sun", native.LightType.SUN, direction=(0.4, 1.0, 0.0), power=3.0)]))
        wait_full(s, 0, s.generation)
        coarse, full = log.of(s.generation)
        self.assertEqual(coarse.stats["maps_built"], 1)
        self.assertLess(coarse.stats["shadow_resolution"], 128)
        self.assertGreaterEqual(coarse.stats["shadow_resolution"], viewport.ViewportOptions().min_coarse_shadow)
        self.assertEqual(coarse.stats["shadow_strand_step"], viewport.ViewportOptions().coarse_shadow_strand_step,
                         "the coarse map is cast by the thinned stand-in")
        self.assertEqual(full.stats["shadow_resolution"], 128)
        self.assertEqual(full.stats["shadow_strand_step"], 1)
        self.assertEqual(full.stats["maps_built"], 1)
        # The full frame is the one a fresh session renders: the stand-in cast nothing into it.
        fresh, fresh_log = self.session()
        fresh.update_scene(viewport.SceneSnapshot(objects=base.objects, lights=[core_scene.LightData(
            "sun", native.LightType.SUN, direction=(0.4, 1.0, 0.0), power=3.0)]))
        fresh.update_view(request())
        np.testing.assert_array_equal(wait_full(fresh, 0, fresh.generation).rgba, full.rgba)
        # An orbit after it: the coarse pass uses the full maps (the hair casts again, not the stand-in).
        s.update_view(request(orbit(0.3)))
        wait_full(s, 0, s.generation)
        coarse, full = log.of(s.generation)
        self.assertEqual((coarse.stats["maps_reused"], coarse.stats["maps_built"]), (1, 0))
        self.assertEqual(coarse.stats["shadow_strand_step"], 1)
        self.assertEqual(full.stats["maps_reused"], 1)

    def test_shadow_proxy_hair_keeps_opacity_times_width(self):
        from test_render_job import curtain as make
        hair = make(strands=40, per=4)
        proxy = viewport.shadow_proxy_hair(hair, 4)
        self.assertEqual(proxy.strand_count, 10)
        np.testing.assert_array_equal(proxy.points, hair.points.reshape(40, 4, 3)[::4].reshape(-1, 3))
        self.assertAlmostEqual(proxy.opacity * proxy.default_radius, 4 * hair.opacity * hair.default_radius, places=9)
        self.assertLessEqual(proxy.opacity, 1.0)
        self.assertEqual((proxy.visible_camera, proxy.casts_shadow), (False, True))
        self.assertIsNone(viewport.shadow_proxy_hair(hair, 1))
        self.assertIsNone(viewport.shadow_proxy_hair(make(strands=7, per=4), 4), "too few strands to thin")

    def test_a_newer_request_cancels_the_frame_in_flight_which_is_never_published(self):
        # A full frame of seconds (a large image on one thread); the next orbit comes 50 ms into it,
        # sent from the notify of the coarse frame before it, so it always lands in flight.
        s, log = self.session(threads=1)
        s.update_scene(snapshot(hair=curtain(strands=400)))
        s.update_view(request(width=64, height=48))
        wait_full(s, 0, s.generation)
        first = s.generation + 1
        timers = []

        def next_orbit(frame):
            if frame.generation == first and not frame.full:
                t = threading.Timer(0.05, lambda: s.update_view(request(orbit(0.4), width=64, height=48)))
                timers.append(t)
                t.start()
        log.on_frame = next_orbit
        s.update_view(request(orbit(0.2), width=2048, height=1536))
        self.assertEqual(s.generation, first)
        deadline = time.perf_counter() + WAIT_S
        while s.generation == first and time.perf_counter() < deadline:
            time.sleep(0.005)
        final = wait_full(s, 0, s.generation)
        for t in timers:
            t.join()
        self.assertEqual(final.generation, first + 1)
        self.assertEqual([f.full for f in log.of(first)], [False], "the cancelled frame's full pass never shows")
        self.assertTrue(s.cancel_waits_ms, "the cancel reached the frame in flight (and its wait was measured)")
        self.assertEqual(log.of(first + 1)[-1].stats["cancel_waits_ms"][-1:], s.cancel_waits_ms[-1:])


class ViewportLifetimeTest(unittest.TestCase):
    def test_fifty_sessions_leave_no_threads(self):
        before = threading.active_count()
        for _ in range(50):
            s = viewport.ViewportSession(RenderSettings(backend="cpu", shadow_resolution=64, threads=1))
            s.update_scene(snapshot())
            s.update_view(request(width=32, height=24))
            s.close()  # often while rendering: close cancels
        deadline = time.perf_counter() + WAIT_S
        while threading.active_count() > before and time.perf_counter() < deadline:
            time.sleep(0.02)
        self.assertEqual(threading.active_count(), before)


if __name__ == "__main__":
    unittest.main()
