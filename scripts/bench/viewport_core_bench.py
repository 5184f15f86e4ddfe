#!/usr/bin/env python3
"""The viewport session (core/viewport.py) on the real Sintel groom, without Blender: what the
worker delivers after an orbit and after a light move, at 1280x720.

    /usr/bin/python3 scripts/bench/viewport_core_bench.py --library build/libhairshadow.so

Reads ../shared/data/sintel (TFX groom, OBJ head; Y up, turned to Blender's Z up). Times are from
the request (update_view / update_scene on the calling thread) to the published frame.

For each case it prints where the first pixels' time went: the wait before the worker began
(queue: a frame in flight being cancelled), the session's Python work (scene sync, camera set,
copies out of the image), the library call (its shadow builds and camera view, with the stage
timings of hsImageGetTimings where the library has it), and the coarse frame's size. The case
"orbit during full" orbits again while the full frame of the previous orbit renders, as dragging
the view does, and reports how long the cancelled frame took to return.

    --addon /work/main/addon   measures another checkout's session (main's, for before/after)
"""
import argparse
import math
import os
import statistics
import struct
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
SINTEL = REPO.parent / "shared" / "data" / "sintel"
Y_UP_TO_Z_UP = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], np.float64)


def read_tfx(path):
    data = path.read_bytes()
    version, strands, per, off_pos = struct.unpack_from("<fIII", data, 0)
    if off_pos + strands * per * 16 > len(data):
        raise ValueError("truncated tfx")
    pts = np.frombuffer(data, np.float32, strands * per * 4, off_pos).reshape(-1, 4)[:, :3]
    return np.ascontiguousarray(pts), np.arange(0, strands * per + 1, per, dtype=np.uint32)


def read_obj(path):
    v, f = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            v.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
            for k in range(1, len(idx) - 1):
                f += [idx[0], idx[k], idx[k + 1]]
    return np.array(v, np.float32), np.array(f, np.uint32)


def look_at(eye, target):
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross([0, 0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, back, eye
    return m


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--library", required=True)
    p.add_argument("--shadow-resolution", type=int, default=512)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--addon", default=str(REPO / "addon"), help="the add-on folder whose session is measured")
    p.add_argument("--into-full-ms", type=float, default=300.0,
                   help="orbit during full: how long into the full frame the next orbit comes")
    args = p.parse_args()
    os.environ["HAIRSHADOW_LIBRARY"] = str(Path(args.library).resolve())
    sys.path.insert(0, str(Path(args.addon).resolve()))
    from hair_shadow import native
    from hair_shadow.core import scene as core_scene, viewport
    from hair_shadow.core.hair import HairData
    from hair_shadow.core.settings import RenderSettings

    points, offsets = read_tfx(SINTEL / "sintel_hair.tfx")
    positions, indices = read_obj(SINTEL / "sintel_head.obj")
    hair = HairData("sintel", points, offsets, default_radius=0.0004, opacity=0.6, transform=Y_UP_TO_Z_UP)
    head = core_scene.MeshData("head", positions, indices, transform=Y_UP_TO_Z_UP)
    pz = (Y_UP_TO_Z_UP[:3, :3] @ points.T).T
    center = (pz.min(0) + pz.max(0)) / 2
    radius = float(np.linalg.norm(pz.max(0) - pz.min(0))) / 2

    def sun(angle):
        return core_scene.LightData("sun", native.LightType.SUN, power=4.0,
                                    direction=(math.cos(angle), math.sin(angle), -0.8))

    def view(angle):
        eye = center + 2.6 * radius * np.array([math.sin(angle), -math.cos(angle), 0.15])
        cam = core_scene.CameraData(camera_to_world=look_at(eye, center), lens_mm=50.0)
        return viewport.ViewRequest(camera=cam, width=1280, height=720)

    session = viewport.ViewportSession(RenderSettings(backend="cpu", shadow_resolution=args.shadow_resolution))

    def wait(generation, t0=None, full=True):
        """(ms to the first frame, ms to the full frame, full frame stats, first frame stats) of
        `generation`; with full=False it returns at the first frame (full ms None)."""
        t0 = t0 or time.perf_counter()
        first = first_stats = None
        while True:
            f = session.latest()
            if f is not None and f.generation == generation:
                if first is None:
                    first, first_stats = (f.finished - t0) * 1000.0, f.stats
                if f.full or not full:
                    return first, ((f.finished - t0) * 1000.0 if f.full else None), f.stats, first_stats
            text, error = session.status()
            if error:
                raise SystemExit(f"error: {error}")
            time.sleep(0.001)

    def breakdown(name, runs):
        """The first frames' medians, split into where the time went."""
        firsts = [r[3] for r in runs]
        keys = ["queue_ms", "sync_ms", "camera_set_ms", "render_ms", "shadow_ms", "camera_ms", "copy_ms"]
        parts = []
        for k in keys:
            vals = [f[k] for f in firsts if k in f]
            if vals:
                parts.append(f"{k[:-3]} {statistics.median(vals):.0f}")
        sizes = [f.get("size") for f in firsts]
        shadow = [f.get("shadow_resolution") for f in firsts]
        steps = [f.get("strand_step", 1) for f in firsts]
        shadow_steps = [f.get("shadow_strand_step", 1) for f in firsts]
        print(f"  {name} first frame: " + ", ".join(parts) + f" ms; size {sizes}, strand step {steps}, "
              f"shadow res {shadow}, shadow strand step {shadow_steps}")
        fulls = [r[2] for r in runs]
        if all("copy_ms" in f for f in fulls):
            print(f"  {name} full frame: copies out of the image {statistics.median([f['copy_ms'] for f in fulls]):.0f} ms, "
                  f"session sync {statistics.median([f['sync_ms'] for f in fulls]):.1f} ms")
        for label, st in (("first", firsts[-1]), ("full", runs[-1][2])):
            timings = st.get("timings")
            if timings:
                print(f"    stages of the last {label} frame: " + ", ".join(f"{n} {ms:.1f}" for n, ms in timings))

    snap = viewport.SceneSnapshot(objects={("hair",): hair, ("head",): head}, lights=[sun(0.3)])
    session.update_scene(snap)
    session.update_view(view(0.0))
    first, full, stats, _ = wait(session.generation)
    print(f"enter: first {first:.0f} ms, full {full:.0f} ms ({hair.segment_count} segments)")
    orbit, light, dragged, cancel_waits = [], [], [], []
    angle = 0.0
    for i in range(args.repeats):
        angle += 0.25
        session.update_view(view(angle))
        orbit.append(wait(session.generation))
    for i in range(args.repeats):
        session.update_scene(viewport.SceneSnapshot(objects=snap.objects, lights=[sun(0.3 + 0.4 * (i + 1))]))
        light.append(wait(session.generation))
    for i in range(args.repeats):
        # An orbit, its first frame, then args.into_full_ms into its full frame another orbit.
        angle += 0.25
        session.update_view(view(angle))
        wait(session.generation, full=False)
        time.sleep(args.into_full_ms / 1000.0)
        waits_before = len(getattr(session, "cancel_waits_ms", []))
        angle += 0.1
        session.update_view(view(angle))
        dragged.append(wait(session.generation))
        cancel_waits += getattr(session, "cancel_waits_ms", [])[waits_before:]
    session.close()
    session.join(30)
    med = lambda xs: statistics.median(xs)  # noqa: E731
    fmt = lambda xs: "[" + ", ".join(f"{x:.0f}" for x in xs) + "]"  # noqa: E731
    print(f"orbit: first pixels {med([o[0] for o in orbit]):.0f} ms, full {med([o[1] for o in orbit]):.0f} ms "
          f"(maps reused {orbit[-1][2]['maps_reused']}, camera {orbit[-1][2]['camera_ms']:.0f} ms); "
          f"first {fmt([o[0] for o in orbit])}, full {fmt([o[1] for o in orbit])}")
    breakdown("orbit", orbit)
    print(f"light move: first pixels {med([o[0] for o in light]):.0f} ms, full {med([o[1] for o in light]):.0f} ms "
          f"(shadows {light[-1][2]['shadow_ms']:.0f} ms, camera {light[-1][2]['camera_ms']:.0f} ms); "
          f"first {fmt([o[0] for o in light])}, full {fmt([o[1] for o in light])}")
    breakdown("light move", light)
    print(f"orbit during full ({args.into_full_ms:.0f} ms into it): first pixels {med([o[0] for o in dragged]):.0f} ms, "
          f"full {med([o[1] for o in dragged]):.0f} ms; first {fmt([o[0] for o in dragged])}; cancelled frame "
          f"returned after {fmt(cancel_waits) if cancel_waits else 'n/a (this session does not record it)'} ms")
    breakdown("orbit during full", dragged)


if __name__ == "__main__":
    main()
