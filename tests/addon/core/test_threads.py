"""The library's threading contract (hairshadow.h) from Python threads through ctypes, as the
add-on calls it: the worker-thread crash (a worker sets parameters on a context another thread
releases), a second call on a busy context refused, release and cancel during a render, and
independent contexts on several threads at once."""
import threading
import time
import unittest

import numpy as np

from hair_shadow import native
from hair_shadow.core import settings as core_settings


def ball(strands=3000, per=4):
    """Strands from radius 0.6 to 0.9 around the origin: a dense ball (as test_capi.cpp's)."""
    s = np.arange(strands, dtype=np.float32)
    z = 1.0 - 2.0 * (s + 0.5) / strands
    r = np.sqrt(1.0 - z * z)
    a = 2.399963 * s
    d = np.stack([r * np.cos(a), r * np.sin(a), z], axis=1)
    t = 0.6 + 0.1 * np.arange(per, dtype=np.float32)
    points = np.ascontiguousarray((d[:, None, :] * t[None, :, None]).reshape(-1, 3), dtype=np.float32)
    return points, np.arange(0, strands * per + 1, per, dtype=np.uint32)


def slow_context(resolution=4096):
    """A CPU context whose exact build takes seconds uncancelled."""
    ctx = native.Context("cpu")
    points, offsets = ball()
    ctx.add_hair(points, offsets, default_radius=0.004, default_opacity=0.6)
    ctx.add_light(native.LightType.SUN, direction=(0, 0, -1), power=3.0)
    ctx.set_int("shadow_resolution", resolution)
    return ctx


def build_past_the_probe(ctx, outcome):
    """An exact build whose status lands in outcome["status"]. The main thread probes the context
    with hsContextGetInt to see the build running; a probe in flight makes the build's own call
    refused as busy (one call at a time; the refusal names the probe, or "another call" when it
    lands as the probe takes or gives back the context), which says nothing about the build: it
    calls again (under load, 4 of 100 runs of the two tests below failed on it)."""
    while True:
        try:
            ctx.build_visibility(0, "exact").release()
            outcome["status"] = native.Status.OK
        except native.HSError as e:
            if e.status == native.Status.INVALID_OPERATION and "the context is busy" in str(e):
                continue
            outcome["status"], outcome["message"] = e.status, str(e)
        return


class WorkerThreadTest(unittest.TestCase):
    def test_worker_sets_parameters_while_the_ui_thread_releases(self):
        """The crash of issue 11: a viewport-style worker creates an "auto" context and applies the
        settings in a loop while another thread releases the context. Before the library held a
        reference per call, this was a use-after-free inside hsContextSetInt."""
        settings = core_settings.RenderSettings()
        for round_ in range(20):
            holder, errors, applied = {}, [], [0]
            ready = threading.Event()

            def worker():
                ctx = native.Context("auto")
                holder["ctx"] = ctx
                ready.set()
                try:
                    while True:
                        settings.apply(ctx)
                        applied[0] += 1
                except native.HSError as e:  # released: the library or the wrapper refuses
                    if e.status != native.Status.INVALID_ARGUMENT:
                        errors.append(e)
                except Exception as e:  # noqa: BLE001 (anything else fails the test)
                    errors.append(e)

            t = threading.Thread(target=worker)
            t.start()
            ready.wait(30)
            time.sleep(0.002 * (round_ % 5))
            holder["ctx"].release()
            t.join(30)
            self.assertFalse(t.is_alive())
            self.assertEqual(errors, [], f"round {round_}")

    def test_a_second_call_on_a_busy_context_is_refused(self):
        ctx = slow_context()
        outcome = {}

        t = threading.Thread(target=build_past_the_probe, args=(ctx, outcome))
        t.start()
        refusal = None
        deadline = time.monotonic() + 60
        while refusal is None and t.is_alive() and time.monotonic() < deadline:
            try:
                ctx.get_int("shadow_resolution")
            except native.HSError as e:
                refusal = e
        ctx.cancel()
        t.join(60)
        self.assertIsNotNone(refusal, f"the build was never seen busy {outcome}")
        self.assertEqual(refusal.status, native.Status.INVALID_OPERATION)
        self.assertIn("busy", str(refusal))
        self.assertIn("hsBuildVisibility", str(refusal))
        self.assertEqual(outcome["status"], native.Status.CANCELLED)
        self.assertEqual(ctx.get_int("shadow_resolution"), 4096)  # usable again
        ctx.release()

    def test_release_during_a_build_cancels_it(self):
        ctx = slow_context()
        raw = ctx.handle
        outcome = {}
        started = threading.Event()

        def build():
            started.set()
            build_past_the_probe(ctx, outcome)

        t = threading.Thread(target=build)
        t.start()
        started.wait(10)
        # Wait until the build is inside the library (a probe is refused as busy), then release.
        while t.is_alive():
            if ctx.lib.hsContextGetInt(raw, b"clusters", native.C.byref(native.C.c_int64())) \
                    == native.Status.INVALID_OPERATION:
                break
        ctx.lib.hsGetLastError(None)
        t0 = time.perf_counter()
        ctx.release()
        release_s = time.perf_counter() - t0
        t.join(60)
        self.assertEqual(outcome["status"], native.Status.CANCELLED, outcome.get("message"))
        self.assertLess(release_s, 1.0)  # returns at once; 1 s only catches a release that waits
        self.assertEqual(ctx.lib.hsContextCancel(raw), native.Status.INVALID_ARGUMENT)  # dead handle
        ctx.lib.hsGetLastError(None)

    def test_independent_contexts_on_four_threads(self):
        points, offsets = ball(400)
        probe = np.array([[0.01 * (i % 16) - 0.08, 0.01 * (i // 16) - 0.08, -0.7] for i in range(256)], np.float32)

        def run():
            with native.Context("cpu") as ctx:
                ctx.add_hair(points, offsets, default_radius=0.004, default_opacity=0.6)
                ctx.add_light(native.LightType.SUN, direction=(0, 0, -1), power=3.0)
                ctx.set_int("shadow_resolution", 128)
                with ctx.build_visibility(0, "dc") as vis:
                    return vis.evaluate(probe)

        alone = run()
        results = [None] * 4
        threads = [threading.Thread(target=lambda i=i: results.__setitem__(i, run())) for i in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        self.assertLess(alone.min(), 0.99)  # the probe lies in the ball's shadow
        for r in results:
            np.testing.assert_array_equal(r, alone)  # bit-identical: no tolerance


if __name__ == "__main__":
    unittest.main()
