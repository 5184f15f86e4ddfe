"""Driving Blender's real UI (under Xvfb) from a script: a generator of steps run by a
bpy.app.timers callback, screenshots of the 3D view, waits on what the add-on published.

Why a generator in a timer: in a UI session the script given to --python runs before the window
exists; only timers run inside the event loop, where regions draw. Each `yield seconds` returns to
Blender for that long (draws happen then). An exception in a timer only unregisters it, so every
step runs inside run_steps()'s try, and a deadline ends a hung run (os._exit with status 2).

Used by test_viewport_ui.py (the tests in `make test`) and scripts/bench_viewport.py.
"""
import json
import os
import sys
import threading
import time
import traceback

import bpy
import numpy as np
from bpy_extras import view3d_utils
from mathutils import Euler, Quaternion, Vector


def view3d():
    """(window, area, region, space, rv3d) of the first 3D view."""
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == 'VIEW_3D':
                region = next(r for r in area.regions if r.type == 'WINDOW')
                return window, area, region, area.spaces.active, area.spaces.active.region_3d
    raise RuntimeError("no 3D view")


def clean_view(space):
    """Nothing of Blender's UI over the pixels we sample."""
    space.overlay.show_overlays = False
    space.show_gizmo = False
    space.show_region_toolbar = False
    space.show_region_ui = False
    if hasattr(space, "show_region_tool_header"):
        space.show_region_tool_header = False
    space.show_region_header = True


def maximize(window, area):
    """The 3D view alone in the window (screen_full_area), so the region is large and fixed."""
    region = next(r for r in area.regions if r.type == 'WINDOW')
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.screen.screen_full_area(use_hide_panels=True)


def set_view(rv3d, rotation_euler=(np.radians(75.0), 0.0, 0.0), location=(0.0, 0.0, 0.4), distance=6.0):
    rv3d.view_perspective = 'PERSP'
    rv3d.view_rotation = Euler(rotation_euler).to_quaternion()
    rv3d.view_location = Vector(location)
    rv3d.view_distance = distance


def orbit(rv3d, degrees):
    """Turns the view about the world Z axis (as orbiting with the mouse does)."""
    rv3d.view_rotation = Quaternion((0.0, 0.0, 1.0), np.radians(degrees)) @ rv3d.view_rotation


def screenshot(path):
    """The whole window as (h, w, 4) float RGBA, rows bottom-up (Blender's image order)."""
    window, area, region, space, rv3d = view3d()
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.screen.screenshot(filepath=path)
    image = bpy.data.images.load(path, check_existing=False)
    try:
        w, h = image.size
        pixels = np.empty(w * h * 4, np.float32)
        image.pixels.foreach_get(pixels)
        return pixels.reshape(h, w, 4)
    finally:
        bpy.data.images.remove(image)


def region_pixels(shot, region):
    """The 3D view region's pixels out of a window screenshot, (h, w, 3) in [0, 1], bottom-up."""
    return shot[region.y:region.y + region.height, region.x:region.x + region.width, :3]


def project(region, rv3d, point):
    """Region pixel (x, y), bottom-up, of a world point."""
    p = view3d_utils.location_3d_to_region_2d(region, rv3d, Vector(point))
    if p is None:
        raise AssertionError(f"{point} is behind the view")
    return int(round(p.x)), int(round(p.y))


def box_mean(pixels, center, half=8):
    x, y = center
    patch = pixels[max(0, y - half):y + half + 1, max(0, x - half):x + half + 1]
    if patch.size == 0:
        raise AssertionError(f"box at {center} is outside the region")
    return float(patch.mean())


def luminance(pixels):
    return pixels[..., 0] * 0.2126 + pixels[..., 1] * 0.7152 + pixels[..., 2] * 0.0722


def viewport_threads():
    return [t for t in threading.enumerate() if t.name.startswith(("hairshadow-viewport", "hairshadow-overlay"))]


def rss_kb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


class Results:
    def __init__(self, out_dir):
        self.out_dir = out_dir
        self.checks = []
        self.figures = {}
        os.makedirs(out_dir, exist_ok=True)

    def check(self, name, ok, detail=""):
        self.checks.append({"name": name, "ok": bool(ok), "detail": str(detail)})
        print(f"{'ok  ' if ok else 'FAIL'}  {name}  {detail}", flush=True)

    def write(self):
        with open(os.path.join(self.out_dir, "result.json"), "w") as f:
            json.dump({"checks": self.checks, "figures": self.figures}, f, indent=2)
        failed = sum(1 for c in self.checks if not c["ok"])
        print(f"{len(self.checks) - failed} passed, {failed} failed", flush=True)
        return failed


def run_steps(steps, results, deadline_s, persistent=False):
    """Runs the generator `steps` in a timer; exits Blender with 0 (all checks passed), 1 (a check
    failed or a step raised) or 2 (the deadline passed). Steps that load files need
    persistent=True: every file load removes the timers that are not."""
    started = time.perf_counter()

    def tick():
        if time.perf_counter() - started > deadline_s:
            results.check("deadline", False, f"the run took over {deadline_s} s")
            results.write()
            sys.stdout.flush()
            os._exit(2)
        try:
            delay = next(steps)
            return max(0.0, float(delay if delay is not None else 0.0))
        except StopIteration:
            failed = results.write()
            sys.stdout.flush()
            os._exit(1 if failed else 0)
        except Exception:
            traceback.print_exc()
            results.check("step raised", False, traceback.format_exc().splitlines()[-1])
            results.write()
            sys.stdout.flush()
            os._exit(1)

    bpy.app.timers.register(tick, first_interval=1.0, persistent=persistent)


def wait_until(predicate, timeout, poll=0.02):
    """A sub-generator: `yield from wait_until(...)` returns the elapsed seconds, or None on timeout."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        if predicate():
            return time.perf_counter() - t0
        yield poll
    return None


def test_main(build_scene, steps, default_out, default_deadline_s):
    """The command line of a UI test script: `--build PATH` writes its scene and returns (background);
    otherwise `steps(args, results)` runs in a persistent timer (files may be loaded) under a
    deadline, and a hang inside Blender, where no timer runs, dumps every thread's Python stack
    on stderr and exits."""
    import argparse
    import faulthandler
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser()
    p.add_argument("--build", help="write the scene .blend and quit (background)")
    p.add_argument("--out", default=default_out)
    p.add_argument("--deadline", type=float, default=default_deadline_s)
    args = p.parse_args(argv)
    if args.build:
        build_scene(args.build)
        return
    faulthandler.dump_traceback_later(args.deadline + 15.0, exit=True)
    results = Results(args.out)
    run_steps(steps(args, results), results, args.deadline, persistent=True)
