"""The viewport benchmark inside Blender's UI under Xvfb (run by scripts/bench_viewport.py):

    --build FILE   background: writes the scene (the Sintel head, ../shared/data/sintel, grown with
                   a particle groom of the Sintel groom's size: 11,400 strands x 16 segments; Blender
                   3.4 cannot make a Curves object with given points from Python) and quits
    --out DIR      UI: Rendered shading in a maximised 3D view; measures first new pixels and full
                   quality after orbits and after light moves, and how long the UI thread is blocked
                   (a 10 ms main-thread timer's longest gap, and the longest call of our callbacks)

Figures go to DIR/result.json ("figures") and stdout ("figure ...").
"""
import argparse
import os
import statistics
import sys
import time

import bpy
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tests", "addon", "ui"))
import ui_driver as ui  # noqa: E402

SINTEL = os.path.join(REPO, "..", "shared", "data", "sintel")
TIMEOUT = 120.0


def build_scene(path, strands):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = 'HAIR_SHADOW'
    scene.view_settings.view_transform = 'Standard'
    obj_path = os.path.join(SINTEL, "sintel_head.obj")
    if hasattr(bpy.ops.wm, "obj_import"):
        bpy.ops.wm.obj_import(filepath=obj_path, forward_axis='NEGATIVE_Z', up_axis='Y')
    else:
        bpy.ops.import_scene.obj(filepath=obj_path)
    head = bpy.context.selected_objects[0]
    head.name = "Head"
    bpy.context.view_layer.objects.active = head
    head.modifiers.new("Hair", 'PARTICLE_SYSTEM')
    s = head.particle_systems[0].settings
    s.type = 'HAIR'
    s.count = strands
    s.hair_length = 0.12
    s.display_step = 4   # 2^4 + 1 = 17 points: 16 segments a strand, as the Sintel groom
    s.render_step = 4
    sun = bpy.data.lights.new("Sun", 'SUN')
    sun.energy = 4.0
    light = bpy.data.objects.new("Sun", sun)
    scene.collection.objects.link(light)
    light.rotation_euler = (np.radians(-30.0), np.radians(30.0), 0.0)
    bpy.ops.wm.save_as_mainfile(filepath=path)


def steps(args, results):
    from hair_shadow import viewport
    gaps = {"max": 0.0, "last": time.perf_counter(), "list": []}

    def heartbeat():
        now = time.perf_counter()
        gap = now - gaps["last"]
        gaps["last"] = now
        gaps["list"].append(gap)
        gaps["max"] = max(gaps["max"], gap)
        return 0.01
    window, area, region, space, rv3d = ui.view3d()
    ui.maximize(window, area)
    yield 0.5
    window, area, region, space, rv3d = ui.view3d()
    ui.clean_view(space)
    head = bpy.data.objects["Head"]
    center = head.matrix_world @ (sum((v.co for v in head.data.vertices), type(head.data.vertices[0].co)()) /
                                  len(head.data.vertices))
    ui.set_view(rv3d, rotation_euler=(np.radians(80.0), 0.0, 0.0), location=tuple(center), distance=1.2)
    results.figures["region"] = f"{region.width}x{region.height}"
    dg = bpy.context.evaluated_depsgraph_get()
    from hair_shadow.export.scene import export_snapshot
    t0 = time.perf_counter()
    snap = export_snapshot(dg)
    results.figures["export_full_ms"] = (time.perf_counter() - t0) * 1000.0
    results.figures["segments"] = sum(h.segment_count for h in snap.objects.values() if hasattr(h, "segment_count"))
    from hair_shadow.export import particle_cache
    results.figures["particle_systems_read"] = dict(particle_cache.counts)  # bulk path cache or co_hair
    space.shading.type = 'RENDERED'

    def engine():
        views = list(viewport.engine_views.values())
        return views[0] if views else None

    def wait_frame(generation_after, full):
        def ready():
            e = engine()
            if e is None:
                return False
            return any(g > generation_after and (f or not full) for _, _, g, f in viewport.draw_log["uploads"])
        return ui.wait_until(ready, TIMEOUT, poll=0.002)

    w = yield from ui.wait_until(lambda: engine() is not None and engine().session.generation > 0, TIMEOUT)
    w = yield from wait_frame(0, True)
    results.figures["enter_to_full_s"] = w
    yield 1.0
    gaps["last"] = time.perf_counter()
    bpy.app.timers.register(heartbeat, first_interval=0.01)
    viewport.draw_log["max_ms"].clear()
    first, full, first_light, full_light = [], [], [], []
    for i in range(args.repeats):
        e = engine()
        gen = e.session.generation
        n = len(viewport.draw_log["uploads"])
        t0 = time.perf_counter()
        ui.orbit(rv3d, 15.0)
        # The orbit's request starts in the next view_draw; then coarse and full frames arrive.
        yield from ui.wait_until(lambda: e.session.generation > gen, TIMEOUT, poll=0.002)
        yield from wait_frame(gen, True)
        ups = [u for u in viewport.draw_log["uploads"][n:] if u[2] > gen]
        first.append((ups[0][0] - t0) * 1000.0)
        full.append((next(u for u in ups if u[3])[0] - t0) * 1000.0)
        yield 0.5
    sun = bpy.data.objects["Sun"]
    for i in range(args.repeats):
        e = engine()
        gen = e.session.generation
        n = len(viewport.draw_log["uploads"])
        t0 = time.perf_counter()
        sun.rotation_euler.z += np.radians(20.0)
        yield from ui.wait_until(lambda: e.session.generation > gen, TIMEOUT, poll=0.002)
        yield from wait_frame(gen, True)
        ups = [u for u in viewport.draw_log["uploads"][n:] if u[2] > gen]
        first_light.append((ups[0][0] - t0) * 1000.0)
        full_light.append((next(u for u in ups if u[3])[0] - t0) * 1000.0)
        yield 0.5
    bpy.app.timers.unregister(heartbeat)
    last = engine().session.latest().stats
    results.figures.update({
        "orbit_first_pixels_ms": statistics.median(first), "orbit_full_ms": statistics.median(full),
        "light_first_pixels_ms": statistics.median(first_light), "light_full_ms": statistics.median(full_light),
        "orbit_first_all": first, "orbit_full_all": full, "light_first_all": first_light,
        "light_full_all": full_light,
        "main_thread_longest_gap_ms": gaps["max"] * 1000.0,
        "main_thread_gap_p95_ms": float(np.percentile(gaps["list"], 95)) * 1000.0,
        "our_callbacks_longest_ms": dict(viewport.draw_log["max_ms"]),
        "last_full_frame_stats": last,
    })
    for k, v in results.figures.items():
        print("figure", k, v, flush=True)
    results.check("benchmark ran", True)


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser()
    p.add_argument("--build")
    p.add_argument("--out", default="out/bench_viewport")
    p.add_argument("--strands", type=int, default=11400)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    if args.build:
        build_scene(args.build, args.strands)
        return
    results = ui.Results(args.out)
    ui.run_steps(steps(args, results), results, 900.0)


main()
