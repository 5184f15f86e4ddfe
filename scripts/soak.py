#!/usr/bin/env python3
"""A soak run of the library as the viewport drives it, with a memory curve. Standard library,
NumPy and the add-on's bpy-free binding (addon/hair_shadow/native.py) only.

    /usr/bin/python3 scripts/soak.py --library build/libhairshadow.so --minutes 20 \
        [--csv out/soak/soak.csv] [--svg docs/soak_memory.svg] [--max-growth-mib M]

Each cycle creates a context (backend --backend, default cpu), adds a synthetic groom, a floor and
two lights, and renders --frames viewport-style frames on it: each frame moves the camera, every
2nd also moves a light (hsContextUpdateLight), every 3rd replaces the groom with swayed strands
(hsContextUpdateHair), and every 4th is cancelled from another thread part-way through (as the UI
cancels a stale frame); a frame is a coarse render then a full one, as core/viewport.py renders
progressively. Then the context is released and the next cycle creates a new one. A sampler
thread writes VmRSS and the thread count (/proc/self/status) every --sample-seconds into the CSV.

Growth is the mean RSS of the last --window-seconds of samples minus the mean of the first
--window-seconds after --warmup-seconds (by then the allocator's pools and the first maps are in
place): means over a window, so whether one sample lands mid-frame, between frames or between
contexts does not decide it. With --max-growth-mib the run fails (exit 1) if the growth is larger
or the thread count after the run (every context released) exceeds the count after the warm-up.
"""
import argparse
import csv
import os
import random
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def proc_status():
    """(VmRSS in KiB, thread count) of this process."""
    rss = threads = 0
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1])
            elif line.startswith("Threads:"):
                threads = int(line.split()[1])
    return rss, threads


def groom(strands, per, sway):
    """Strands on the upper half of a unit sphere, each bent by `sway` (a hair update's motion)."""
    s = np.arange(strands, dtype=np.float32)
    z = (s + 0.5) / strands
    r = np.sqrt(1.0 - z * z)
    a = 2.399963 * s
    root = np.stack([r * np.cos(a), r * np.sin(a), z], axis=1) * 0.5
    t = np.linspace(0.0, 0.35, per, dtype=np.float32)
    bend = np.array([sway, 0.0, -0.5], dtype=np.float32)
    points = root[:, None, :] * (1.0 + t[None, :, None]) + (t * t)[None, :, None] * bend
    return (np.ascontiguousarray(points.reshape(-1, 3), dtype=np.float32),
            np.arange(0, strands * per + 1, per, dtype=np.uint32))


def look_at(eye, target=(0.0, 0.0, 0.4)):
    """4x4 row-major camera_to_world looking from eye at target (camera -Z forward, +Y up)."""
    eye, target = np.asarray(eye, np.float64), np.asarray(target, np.float64)
    back = eye - target
    back /= np.linalg.norm(back)
    right = np.cross((0.0, 0.0, 1.0), back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, back, eye
    return m


class Sampler(threading.Thread):
    def __init__(self, path, every, counters):
        super().__init__(daemon=True)
        self.path, self.every, self.counters = path, every, counters
        self.rows, self.stop = [], threading.Event()
        self.started = time.monotonic()

    def sample(self):
        rss, threads = proc_status()
        row = [round(time.monotonic() - self.started, 1), rss, threads] + [self.counters[k] for k in COUNTERS]
        self.rows.append(row)
        with open(self.path, "a", newline="") as f:
            csv.writer(f).writerow(row)

    def run(self):
        with open(self.path, "w", newline="") as f:
            csv.writer(f).writerow(["seconds", "rss_kib", "threads"] + COUNTERS)
        while not self.stop.wait(self.every):
            self.sample()


COUNTERS = ["frames", "cancelled", "hair_updates", "light_updates", "contexts"]


def soak(native, args, counters, deadline):
    rng = random.Random(11)
    strands, per = args.strands, 8
    floor_positions = np.array([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]], dtype=np.float32)
    floor_indices = np.array([0, 1, 2, 0, 2, 3], dtype=np.uint32)
    while time.monotonic() < deadline:
        with native.Context(args.backend) as ctx:
            counters["contexts"] += 1
            ctx.set_int("shadow_resolution", args.shadow_resolution)
            points, offsets = groom(strands, per, 0.0)
            hair = ctx.add_hair(points, offsets, default_radius=0.003, default_opacity=0.5)
            ctx.add_mesh(floor_positions, floor_indices, color=(0.5, 0.5, 0.5))
            ctx.add_light(native.LightType.SUN, direction=(0.3, 0.2, -1.0), power=3.0)
            ctx.add_light(native.LightType.POINT, position=(1.5, -1.0, 2.0), power=200.0)
            for frame in range(args.frames):
                if time.monotonic() >= deadline:
                    break
                angle = 0.1 * (counters["frames"] % 63)
                ctx.set_camera(look_at((3.0 * np.cos(angle), 3.0 * np.sin(angle), 1.2)))
                if frame % 2 == 1:
                    ctx.update_light(0, native.LightType.SUN, direction=(np.cos(angle), 0.3, -1.0), power=3.0)
                    counters["light_updates"] += 1
                if frame % 3 == 2:
                    points, offsets = groom(strands, per, 0.2 * np.sin(angle))
                    ctx.update_hair(hair, points, offsets, default_radius=0.003, default_opacity=0.5)
                    counters["hair_updates"] += 1
                # The UI's cancel of a stale frame lands at a random moment of the frame.
                timer = threading.Timer(rng.uniform(0.0, 0.05), ctx.cancel) if frame % 4 == 3 else None
                if timer:
                    timer.start()
                try:
                    for scale in (4, 1):
                        with ctx.render(args.width // scale, args.height // scale) as image:
                            image.channel("rgba")
                except native.HSError as e:
                    if e.status != native.Status.CANCELLED:
                        raise
                    counters["cancelled"] += 1
                finally:
                    if timer:
                        timer.join()
                counters["frames"] += 1


def svg_curve(rows, path, title):
    """RSS (MiB, left axis) and thread count (right axis) against minutes."""
    w, h, ml, mr, mt, mb = 640, 360, 70, 60, 40, 50
    xs = [r[0] / 60.0 for r in rows]
    rss = [r[1] / 1024.0 for r in rows]
    thr = [r[2] for r in rows]
    xmax = max(xs) or 1.0
    ylo, yhi = 0.0, max(rss) * 1.15
    tmax = max(thr) * 1.5 or 1
    px = lambda x: ml + (w - ml - mr) * x / xmax
    py = lambda y: mt + (h - mt - mb) * (1 - (y - ylo) / (yhi - ylo))
    pt = lambda t: mt + (h - mt - mb) * (1 - t / tmax)
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
             f'<rect width="{w}" height="{h}" fill="white"/>',
             f'<text x="{w / 2}" y="20" text-anchor="middle" font-size="14">{title}</text>',
             f'<line x1="{ml}" y1="{h - mb}" x2="{w - mr}" y2="{h - mb}" stroke="black"/>',
             f'<line x1="{ml}" y1="{mt}" x2="{ml}" y2="{h - mb}" stroke="black"/>',
             f'<line x1="{w - mr}" y1="{mt}" x2="{w - mr}" y2="{h - mb}" stroke="black"/>',
             f'<text x="{w / 2}" y="{h - 12}" text-anchor="middle">minutes</text>',
             f'<text x="15" y="{h / 2}" transform="rotate(-90 15 {h / 2})" text-anchor="middle" fill="#1f77b4">RSS (MiB)</text>',
             f'<text x="{w - 15}" y="{h / 2}" transform="rotate(90 {w - 15} {h / 2})" text-anchor="middle" fill="#d62728">threads</text>']
    for i in range(6):
        x = xmax * i / 5
        parts.append(f'<text x="{px(x):.1f}" y="{h - mb + 18}" text-anchor="middle">{x:.0f}</text>')
        y = ylo + (yhi - ylo) * i / 5
        parts.append(f'<text x="{ml - 6}" y="{py(y) + 4:.1f}" text-anchor="end">{y:.0f}</text>')
        t = tmax * i / 5
        parts.append(f'<text x="{w - mr + 6}" y="{pt(t) + 4:.1f}">{t:.0f}</text>')
    for ys, f, colour in ((rss, py, "#1f77b4"), (thr, pt, "#d62728")):
        line = " ".join(f"{px(x):.1f},{f(y):.1f}" for x, y in zip(xs, ys))
        parts.append(f'<polyline points="{line}" fill="none" stroke="{colour}" stroke-width="1.5"/>')
    parts.append("</svg>")
    Path(path).write_text("\n".join(parts) + "\n")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--library", default=os.environ.get("HAIRSHADOW_LIBRARY", str(ROOT / "build/libhairshadow.so")))
    p.add_argument("--minutes", type=float, default=20.0)
    p.add_argument("--backend", default="cpu")
    p.add_argument("--frames", type=int, default=20, help="frames per context before it is released")
    p.add_argument("--strands", type=int, default=3000)
    p.add_argument("--width", type=int, default=240)
    p.add_argument("--height", type=int, default=160)
    p.add_argument("--shadow-resolution", type=int, default=512)
    p.add_argument("--sample-seconds", type=float, default=5.0)
    p.add_argument("--warmup-seconds", type=float, default=60.0)
    p.add_argument("--window-seconds", type=float, default=60.0)
    p.add_argument("--csv", default=str(ROOT / "out/soak/soak.csv"))
    p.add_argument("--svg")
    p.add_argument("--max-growth-mib", type=float)
    args = p.parse_args()
    os.environ["HAIRSHADOW_LIBRARY"] = str(Path(args.library).resolve())
    sys.path.insert(0, str(ROOT / "addon"))
    from hair_shadow import native

    Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
    counters = {k: 0 for k in COUNTERS}
    sampler = Sampler(args.csv, args.sample_seconds, counters)
    sampler.start()
    sampler.sample()
    soak(native, args, counters, time.monotonic() + args.minutes * 60.0)
    sampler.stop.set()
    sampler.join()
    sampler.sample()
    rows = sampler.rows
    running = rows[:-1]  # the last sample is taken after the last release
    end_t = running[-1][0]
    warm_rows = [r for r in running if args.warmup_seconds <= r[0] <= args.warmup_seconds + args.window_seconds]
    end_rows = [r for r in running if r[0] >= end_t - args.window_seconds and r[0] > args.warmup_seconds]
    if not warm_rows or not end_rows or end_rows[0][0] < warm_rows[-1][0]:
        sys.exit("soak: the run is too short for --warmup-seconds and two --window-seconds windows")
    warm = warm_rows[0]
    warm_rss = sum(r[1] for r in warm_rows) / len(warm_rows)
    end_rss = sum(r[1] for r in end_rows) / len(end_rows)
    growth_mib = (end_rss - warm_rss) / 1024.0
    print(f"soak: {rows[-1][0] / 60:.1f} min, {counters['frames']} frames ({counters['cancelled']} cancelled), "
          f"{counters['hair_updates']} hair updates, {counters['light_updates']} light updates, "
          f"{counters['contexts']} contexts")
    print(f"soak: RSS start {rows[0][1] / 1024:.1f} MiB, after warm-up ({warm[0]:.0f} s) {warm[1] / 1024:.1f} MiB, "
          f"(mean of {args.window_seconds:.0f} s {warm_rss / 1024:.1f}), last {args.window_seconds:.0f} s "
          f"{end_rss / 1024:.1f} MiB, peak {max(r[1] for r in rows) / 1024:.1f} MiB, after the last release "
          f"{rows[-1][1] / 1024:.1f} MiB: growth {growth_mib:+.2f} MiB; threads {rows[0][2]} -> {warm[2]} -> {rows[-1][2]} (max {max(r[2] for r in rows)})")
    if args.svg:
        svg_curve(rows, args.svg, f"Soak: {rows[-1][0] / 60:.0f} min, {counters['frames']} frames, "
                                  f"{counters['contexts']} contexts ({args.backend})")
    if args.max_growth_mib is not None:
        if growth_mib > args.max_growth_mib or rows[-1][2] > warm[2]:
            print(f"soak: FAILED: growth {growth_mib:+.2f} MiB (bound {args.max_growth_mib}) or threads "
                  f"{warm[2]} -> {rows[-1][2]}")
            sys.exit(1)
        print("soak: OK")


if __name__ == "__main__":
    main()
