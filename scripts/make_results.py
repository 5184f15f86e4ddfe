#!/usr/bin/env python3
"""Regenerates docs/RESULTS.md and docs/error_vs_resolution.svg from `hairshadow eval` and
`hairshadow bench` on the Sintel groom. Standard library only.

    python3 scripts/make_results.py [--build build] [--sintel ../shared/data/sintel] [--quick]
        [--base-cli PATH]

--base-cli names a `hairshadow` built from an earlier commit (scripts/build_base.sh builds the one
before the tile restructuring): the "Speed" section then times both in one run, alternating.
"""
import argparse
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys

METHODS = ["dc", "dc-fused", "uniform", "osm", "dom", "depth"]
LIGHTS = [
    ("sun, above front", ["--light-dir", "0.4,0.3,-1"]),
    ("sun, from the side", ["--light-dir", "-1,0.2,-0.3"]),
    ("point light, 1.5 m front-left", ["--light-pos", "-0.8,-1.2,2.2"]),
]


def run(cli, args):
    out = subprocess.run([cli] + args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def svg_lines(series, xs, title, ylabel, path):
    """A small line plot: series = {name: [y per x]}, log2 x axis."""
    w, h, ml, mr, mt, mb = 640, 400, 70, 150, 40, 50
    ymax = max(max(v) for v in series.values()) * 1.1
    colours = ["#d62728", "#ff7f0e", "#2ca02c", "#1f77b4", "#9467bd", "#8c564b", "#17becf", "#7f7f7f"]
    def px(i):
        return ml + (w - ml - mr) * (i / max(1, len(xs) - 1))
    def py(y):
        return mt + (h - mt - mb) * (1 - y / ymax)
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
             f'<rect width="{w}" height="{h}" fill="white"/>',
             f'<text x="{w/2}" y="20" text-anchor="middle" font-size="14">{title}</text>',
             f'<line x1="{ml}" y1="{h-mb}" x2="{w-mr}" y2="{h-mb}" stroke="black"/>',
             f'<line x1="{ml}" y1="{mt}" x2="{ml}" y2="{h-mb}" stroke="black"/>',
             f'<text x="15" y="{h/2}" transform="rotate(-90 15 {h/2})" text-anchor="middle">{ylabel}</text>']
    for i, x in enumerate(xs):
        parts.append(f'<text x="{px(i)}" y="{h-mb+18}" text-anchor="middle">{x}</text>')
    for k in range(5):
        y = ymax * k / 4
        parts.append(f'<text x="{ml-6}" y="{py(y)+4}" text-anchor="end">{y:.3f}</text>')
        parts.append(f'<line x1="{ml}" y1="{py(y)}" x2="{w-mr}" y2="{py(y)}" stroke="#ddd"/>')
    for j, (name, ys) in enumerate(series.items()):
        c = colours[j % len(colours)]
        pts = " ".join(f"{px(i)},{py(y)}" for i, y in enumerate(ys))
        parts.append(f'<polyline points="{pts}" fill="none" stroke="{c}" stroke-width="2"/>')
        parts.append(f'<text x="{w-mr+10}" y="{mt+18*j+10}" fill="{c}">{name}</text>')
    parts.append(f'<text x="{(ml + w - mr)/2}" y="{h-10}" text-anchor="middle">shadow resolution (texels per side)</text>')
    parts.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")


def best_of_two(cli, args):
    """The faster of two runs of a `render --json` command (by its last frame)."""
    return min((run(cli, args) for _ in range(2)), key=lambda r: r["frame_ms"])


def bench_json(cli, args):
    return run(cli, ["bench"] + args + ["--json"])


def knows_method(cli, method, hair_light):
    """Whether `cli` has `method` (a tiny bench; an older binary rejects a newer method by name)."""
    r = subprocess.run([cli, "bench"] + hair_light + ["--shadow-res", "16", "--methods", method, "--repeats", "1",
                                                      "--json"], capture_output=True, text=True)
    return r.returncode == 0 and "unknown shadow method" not in r.stderr


def speed_section(cli, base_cli, hair_light, sintel, quick):
    """Wall times (allocation included) of every method and of whole frames, this build against
    `base_cli` in the same run, alternating; where the time goes per stage, in core ns per fragment."""
    lines = ["## Speed: rasterize once per tile (CPU backend, sun above front)", "",
             "Each tile task rasterizes its segments once into a per-thread buffer and runs every pass as a sweep "
             "over the tile's fragments, grouped by texel, vectorized across texels with Highway (docs/DESIGN.md, "
             "\"Tile programs\"). Times are the wall "
             "time of a build as the caller waits for it, allocation included (`bench`'s \"= wall\"), median over "
             "the repeats; the two binaries alternate, method by method, so that drift in machine load hits both "
             "alike. Maps are bit-identical between the two (tests: `ShadowMethods.KeptFragmentsMatchReRasterizing`, "
             "and evals and renders compared float for float).", ""]
    methods = ["dc", "dc-fused", "dc-plus", "exact", "uniform", "osm", "dom", "depth"]
    # The base binary may predate a method (899f7b8 has no dc-plus): its column shows "–" there.
    base_methods = [m for m in methods if base_cli and knows_method(base_cli, m, hair_light)]
    reps = "3" if quick else "5"
    for res in ((1024,) if quick else (1024, 2048)):
        args = hair_light + ["--shadow-res", str(res), "--repeats", reps, "--warmup", "1"]
        rounds = 1 if quick else 2
        new_runs, base_runs = [], []
        for _ in range(rounds):
            if base_cli:
                base_runs.append(bench_json(base_cli, args + ["--methods", ",".join(base_methods)]))
            new_runs.append(bench_json(cli, args + ["--methods", ",".join(methods)]))
        med = lambda rs, m, key="median_ms": sorted(r[m][key] for r in rs)[len(rs) // 2]
        new_depth = med(new_runs, "depth")
        head = "| method | before ms | after ms | speedup | after × depth | after × dom |" if base_cli else \
            "| method | ms | × depth | × dom |"
        lines += [f"### {res}²", "", head, "|" + "---|" * (head.count("|") - 1)]
        for m in methods:
            n = med(new_runs, m)
            if base_cli:
                b = med(base_runs, m) if m in base_methods else None
                before = f"{b:.1f} | {n:.1f} | {b / n:.2f}×" if b else f"– | {n:.1f} | –"
                lines.append(f"| `{m}` | {before} | {n / new_depth:.2f} | {n / med(new_runs, 'dom'):.2f} |")
            else:
                lines.append(f"| `{m}` | {n:.1f} | {n / new_depth:.2f} | {n / med(new_runs, 'dom'):.2f} |")
        lines.append("")
        last = new_runs[-1]
        lines += [f"Where the time goes at {res}² (this build; core ns per fragment = core time summed over threads "
                  f"/ fragments; {last['dc']['fragments']:,} fragments per rasterization):", "",
                  "| method | stage | ms (wall share) | core ns/fragment |", "|---|---|---|---|"]
        for m in ("dc", "dc-fused", "dc-plus", "dom", "depth", "exact"):
            for p in last[m]["passes"]:
                ns = f"{p['core_ns_per_fragment']:.2f}" if p.get("core_ms", 0) > 0 else "–"
                lines.append(f"| `{m}` | {p['name']} | {p['median_ms']:.1f} | {ns} |")
            lines.append(f"| `{m}` | **wall** | **{last[m]['median_ms']:.1f}** | |")
        lines += ["", f"Scratch held per build (every thread's tile buffers, reused by the next build): "
                  + ", ".join(f"`{m}` {last[m]['scratch_bytes'] / 2**20:.1f} MiB" for m in ("dc", "dc-plus", "depth", "exact"))
                  + f"; the largest working set (`peak_bytes`: map, tile lists, scratch) of `dc` "
                  f"{last['dc']['peak_bytes'] / 2**20:.0f} MiB.", ""]
    # Whole frames: the Sintel example (2 lights at 1024², eye-space clustering) at 720p and 1080p, with
    # `dc` and with the default method; the slowest stages of the camera view beside the totals.
    if os.path.exists(os.path.join(sintel, "sintel_head.obj")):
        lines += ["### Frames (Sintel example: 2 lights, maps at 1024², eye-space clustering)", "",
                  "| size | maps | before ms | after ms | after: shadow maps | after: camera view | of it: eye resolve "
                  "| after, setups kept |" if base_cli else
                  "| size | maps | frame ms | shadow maps | camera view | of it: eye resolve | setups kept |",
                  "|---|---|---|---|---|---|---|---|" if base_cli else "|---|---|---|---|---|---|---|"]
        for w, h in ((1280, 720), (1920, 1080)):
            for m in ("dc", "dc-plus"):
                args = ["render", "examples/sintel.json", "-o", f"out/speed_{w}.exr", "--width", str(w),
                        "--height", str(h), "--method", m, "--set", "shadow_resolution=1024", "--repeats", "3", "--json"]
                n = best_of_two(cli, args + ["--forget-kept"])
                kept = best_of_two(cli, args)
                after = (f"{n['frame_ms']:.0f} | {n['shadow_ms']:.0f} | {n['camera_ms']:.0f} | "
                         f"{n.get('timings_ms', {}).get('eye resolve', float('nan')):.0f} | {kept['frame_ms']:.0f} |")
                if base_cli:
                    b = best_of_two(base_cli, args)['frame_ms'] if m in base_methods else None
                    lines.append(f"| {w}×{h} | `{m}` | {f'{b:.0f}' if b else '–'} | {after}")
                else:
                    lines.append(f"| {w}×{h} | `{m}` | {after}")
        lines += ["", "A frame is the last of three rendered by one process (the first pays for fresh pages, "
                  "which reused storage then avoids), each started with `--forget-kept`, so it does all of a "
                  "frame's work; of two such processes, the faster (the machine is shared, and a burst of load "
                  "during one process shows as a slower frame in every stage). \"Setups kept\" is the same frame when the last one kept its light setups "
                  "(views, projected strands, tile lists, the head's light depth) because hair, head and lights "
                  "stood still (a still shot rendered again, or new map settings); when only the hair moves, the "
                  "head's light depth is still kept. Targets (issue 12): 1280×720 ≤ 700 ms and 1920×1080 ≤ 1.2 s.", ""]
    return lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--sintel", default="../shared/data/sintel")
    ap.add_argument("--quick", action="store_true", help="fewer resolutions and repeats")
    ap.add_argument("--base-cli", help="a hairshadow binary of an earlier commit, timed beside this one")
    a = ap.parse_args()
    os.makedirs("out", exist_ok=True)
    cli = os.path.join(a.build, "hairshadow")
    hair = ["--hair", os.path.join(a.sintel, "sintel_hair.tfx"), "--up", "y"]
    resolutions = [512, 1024] if a.quick else [256, 512, 1024, 2048]
    repeats = "3" if a.quick else "5"

    lines = ["# Results", "",
             "Generated by `scripts/make_results.py` on " + datetime.date.today().isoformat() +
             f" ({cpu_name()}, {os.cpu_count()} threads; the CPU backend unless a section says otherwise). Do not "
             "edit by hand.", "",
             "Data: the Sintel groom (11,400 strands, 171,000 segments), from the Blender Foundation's open movie",
             "*Sintel* (CC-BY), via Ben Dansie's \"Sintel Lite\"; see `../shared/data/sintel/README.md`.",
             "Strand radius 0.1 mm, opacity 0.5 (the file carries neither). Receivers are the 171,000 segment",
             "midpoints. Errors are in transmittance V against `exact` looked up with the same bilinear filter,",
             "so they measure the representation alone. Defaults: K = 4, uniform N = 8, OSM N = 64, DOM K = 4",
             "with Unreal's layer exponent 3.1, kernel sigma 0.75 texels.", ""]

    # ---- accuracy per light at 1024 ---------------------------------------------------------------
    lines += ["## Accuracy at 1024², per light", "",
              "| light | method | mae | rmse | max | bytes/texel | passes |", "|---|---|---|---|---|---|---|"]
    for label, light in LIGHTS:
        r = run(cli, ["eval"] + hair + light + ["--shadow-res", "1024", "--methods", ",".join(METHODS), "--json"])
        for m in METHODS:
            e = r[m]
            lines.append(f"| {label} | `{m}` | {e['mae']:.4f} | {e['rmse']:.4f} | {e['max']:.3f} | "
                         f"{e['bytes_per_texel']:.0f} | {e['passes']} |")
    lines.append("")

    lines += ["Reading the table: `dc` (48 B per texel, 4 passes) beats the paper's own comparison, `uniform` with",
              "N = 2K = 8, and deep opacity maps with 4 layers at every light, and `dc-fused` matches `dc` with one",
              "pass fewer. It does not beat opacity shadow maps at equal or larger memory: OSM-64 (256 B) is about",
              "as accurate or slightly better, and OSM-256 (1 KiB per texel) is clearly more accurate on this groom (see Variants),",
              "against the paper's claim of higher quality than OSM-256. Errors grow with resolution for every deep",
              "method once texels get smaller than the strand spacing, so fewer fragments share a texel.", ""]

    # ---- variants ----------------------------------------------------------------------------------
    lines += ["## Variants (sun above front, 1024²)", "", "| variant | mae | rmse | max | bytes/texel | passes |",
              "|---|---|---|---|---|---|"]
    variants = [("dc, K = 4", "dc", []), ("dc, K = 8", "dc", ["--set", "clusters=8"]),
                ("dc, centres 75% toward the light", "dc", ["--set", "init_scale=0.25"]),
                ("dc-fused, K = 8", "dc-fused", ["--set", "clusters=8"]),
                ("uniform, N = 16", "uniform", ["--set", "uniform_bins=16"])]
    variants += [(f"osm, N = {n}", "osm", ["--set", f"osm_slices={n}"]) for n in (8, 16, 64, 256)]
    for label, m, extra in variants:
        r = run(cli, ["eval"] + hair + LIGHTS[0][1] + ["--shadow-res", "1024", "--methods", m, "--json"] + extra)[m]
        lines.append(f"| {label} | {r['mae']:.4f} | {r['rmse']:.4f} | {r['max']:.3f} | {r['bytes_per_texel']:.0f} | "
                     f"{r['passes']} |")
    lines.append("")

    # ---- resolution sweep ----------------------------------------------------------------------------
    series = {m: [] for m in METHODS}
    for res in resolutions:
        r = run(cli, ["eval"] + hair + LIGHTS[0][1] + ["--shadow-res", str(res), "--methods", ",".join(METHODS), "--json"])
        for m in METHODS:
            series[m].append(r[m]["mae"])
    svg_lines(series, resolutions, "Sintel, sun above front: transmittance error against exact",
              "mean absolute error", "docs/error_vs_resolution.svg")
    lines += ["## Error against resolution (sun above front)", "", "![mae against resolution](error_vs_resolution.svg)", "",
              "| method | " + " | ".join(f"{r}²" for r in resolutions) + " |", "|---|" + "---|" * len(resolutions)]
    for m in METHODS:
        lines.append(f"| `{m}` | " + " | ".join(f"{v:.4f}" for v in series[m]) + " |")
    lines.append("")

    # ---- speed: before and after the tile restructuring --------------------------------------------
    lines += speed_section(cli, a.base_cli, hair + LIGHTS[0][1], a.sintel, a.quick)
    # ---- backends ------------------------------------------------------------------------------------
    probe = subprocess.run([cli, "bench"] + hair + ["--shadow-res", "64", "--methods", "depth", "--repeats", "1",
                                                     "--warmup", "0", "--backend", "vulkan"], capture_output=True, text=True)
    if probe.returncode == 0:
        res = "256"
        methods = ["dc", "dc-fused", "uniform", "osm", "dom", "depth"]
        rows = {}
        for backend in ("cpu", "vulkan"):
            rows[backend] = run(cli, ["bench"] + hair + LIGHTS[0][1] + ["--shadow-res", res, "--methods", ",".join(methods),
                                                                         "--repeats", "1", "--warmup", "0", "--backend",
                                                                         backend, "--json"])
        lines += [f"## Backends (Sintel, sun above front, {res}², one build each, same run)", "",
                  "No GPU was available to this project's machines, so the Vulkan backend ran on Mesa's lavapipe "
                  "(llvmpipe: Vulkan emulated on the CPU). Lavapipe executes both sides of every branch under a SIMD "
                  "mask, so every texel pays for every segment of its tile: these are CPU-emulated figures and say "
                  "nothing about GPU speed. Both backends give the same texels (parity tests: outliers below 0.5 %, "
                  "mean |ΔV| below 1e-4).", "",
                  "| method | CPU ms | × depth (CPU) | lavapipe ms | × depth (lavapipe) |", "|---|---|---|---|---|"]
        for m in methods:
            c, v = rows["cpu"][m], rows["vulkan"][m]
            lines.append(f"| `{m}` | {c['median_ms']:.1f} | {c['ratio_to_depth']:.2f} | {v['median_ms']:.1f} | "
                         f"{v['ratio_to_depth']:.2f} |")
        lines.append("")
        # A whole frame (shadows and camera view) on the device, against the CPU backend.
        if os.path.exists(os.path.join(a.sintel, "sintel_head.obj")):
            w, h, sres = 640, 360, 256
            f = run(cli, ["render", "examples/sintel.json", "-o", "out/results_vulkan.exr", "--width", str(w),
                          "--height", str(h), "--set", f"shadow_resolution={sres}", "--backend", "vulkan",
                          "--cpu-error", "--json"])
            e = f["cpu_error"]
            lines += [f"### A whole frame on both backends (Sintel example at {w}×{h}, 2 lights at {sres}², same run)", "",
                      f"`hairshadow render examples/sintel.json --backend vulkan --cpu-error`: the camera view ran on "
                      f"the **{f['camera_backend']}** backend. Lavapipe again, so CPU-emulated; the point is that the "
                      "whole frame runs on the device (setup passes included) and matches the CPU: over "
                      f"{e['values']:,} covered channel values of linear premultiplied RGBA the difference is "
                      f"mean {e['mae']:.2g}, max {e['max']:.2g}.", "",
                      "| stage | CPU ms | lavapipe ms |", "|---|---|---|"]
            cpu_t = e.get("cpu_timings_ms", {})
            names = list(dict.fromkeys(list(cpu_t) + list(f["timings_ms"])))
            for name in names:
                c = f"{cpu_t[name]:.1f}" if name in cpu_t else "–"
                v = f"{f['timings_ms'][name]:.1f}" if name in f["timings_ms"] else "–"
                lines.append(f"| {name} | {c} | {v} |")
            lines += [f"| **shadow maps** | **{e['cpu_shadow_ms']:.1f}** | **{f['shadow_ms']:.1f}** |",
                      f"| **camera view** | **{e['cpu_camera_ms']:.1f}** | **{f['camera_ms']:.1f}** |",
                      f"| **frame** | **{e['cpu_frame_ms']:.1f}** | **{f['frame_ms']:.1f}** |", "",
                      "Stages only the device has are its setup passes (projection, binning, mesh rasterization: "
                      "part of \"setup\", \"meshes\" and \"hair setup\" on the CPU), the uploads and the readbacks. "
                      "\"camera setup\" includes building the camera pipelines, once per process.", ""]

    # ---- the camera view ----------------------------------------------------------------------------
    scene = "examples/sintel.json"
    if os.path.exists(os.path.join(a.sintel, "sintel_head.obj")):
        r = run(cli, ["render", scene, "-o", "out/results_sintel.exr", "--png", "docs/sintel.png",
                      "--visibility-png", "docs/sintel_visibility.png", "--oit-error", "--json"])
        lines += ["## Rendering the Sintel example (CPU backend)", "",
                  f"`hairshadow render {scene}`: {r['width']}×{r['height']}, {r['lights']} lights (key sun and rim "
                  f"point light), `{r['method']}` shadows at {r['shadow_resolution']}², eye-space clustering (K = 4) "
                  "for blending; strands of radius 0.15 mm and opacity 0.8 as the scene sets them. One frame, timed "
                  "in one run:", "",
                  "| stage | ms |", "|---|---|"]
        for name, ms in r["timings_ms"].items():
            lines.append(f"| {name} | {ms:.1f} |")
        lines += [f"| **shadow maps** | **{r['shadow_ms']:.1f}** |", f"| **camera view** | **{r['camera_ms']:.1f}** |",
                  f"| **frame** | **{r['frame_ms']:.1f}** |", "",
                  f"Camera fragments per eye pass: {r['camera_fragments']:,}.", "",
                  "Order-independent blending against the fully sorted reference (`--oit sorted`: every pixel's "
                  "fragments sorted by depth and composited front to back), over the linear premultiplied RGBA of "
                  f"{r['oit_error']['values']:,} covered channel values: mean |error| {r['oit_error']['mae']:.5f}, "
                  f"RMS {r['oit_error']['rmse']:.5f}, max {r['oit_error']['max']:.4f}. The sorted reference's camera "
                  f"view took {r['oit_error']['sorted_camera_ms']:.1f} ms.", ""]
        hd = run(cli, ["render", scene, "-o", "out/results_sintel_1080.exr", "--width", "1920", "--height", "1080",
                       "--json"])
        lines += [f"At 1920×1080 (same scene, CPU backend, same run): shadow maps {hd['shadow_ms']:.1f} ms, camera "
                  f"view {hd['camera_ms']:.1f} ms, frame {hd['frame_ms']:.1f} ms, "
                  f"{hd['camera_fragments']:,} camera fragments per eye pass. The Vulkan backend's figures on a GPU "
                  "(targets: `dc` at 1024² within 1 ms, a frame at 200 fps or more) could not be measured: no GPU "
                  "was lent to this project.", "",
                  "![Sintel rendered by hairshadow](sintel.png)", "",
                  "![HairVisibility AOV (white = unshadowed)](sintel_visibility.png)", "",
                  "*Sintel* © Blender Foundation (CC-BY), via Ben Dansie's \"Sintel Lite\"; the groom resampled by "
                  "frostbitten-hair-webgpu.", ""]
    # ---- the Blender add-on ------------------------------------------------------------------------
    library = os.path.join(a.build, "libhairshadow.so")
    if shutil.which("blender") and not a.quick:
        env = dict(os.environ, PATH="/usr/bin:" + os.environ.get("PATH", ""))
        tests = subprocess.run(["/usr/bin/python3", "tests/addon/run.py", "--blender-only", "--library", library],
                               capture_output=True, text=True, env=env)
        measures = [l.split("MEASURE ", 1)[1] for l in tests.stdout.splitlines() if "MEASURE " in l]
        demo = subprocess.run(["/usr/bin/python3", "scripts/addon/demo.py", "--library", library, "--out", "out/demo"],
                              capture_output=True, text=True, env=env)
        frames = [l.strip() for l in demo.stdout.splitlines() if "Hair Shadow: frame" in l and "total" in l]
        lines += ["## The Blender add-on (Blender 3.4.1, background mode, CPU backend)", "",
                  "From the add-on's test suite (`tests/addon/run.py`), one run:", ""]
        lines += [f"- {m}" for m in measures] or ["- (the Blender suite printed no measurements)"]
        lines += ["", "The demo's frame (`scripts/addon/demo.py`: the example scene built by "
                  "`examples/blender/make_example_scene.py`, rendered with `blender -b -E HAIR_SHADOW`):", ""]
        lines += [f"- {f}" for f in frames[-1:]] or ["- (the demo printed no frame line)"]
        lines.append("")
    # ---- the viewport session (core/viewport.py without Blender) on the real groom -----------------
    bench = os.path.join("scripts", "bench", "viewport_core_bench.py")
    if os.path.exists(os.path.join(a.sintel, "sintel_head.obj")) and os.path.exists(library):
        vb = subprocess.run(["/usr/bin/python3", bench, "--library", library], capture_output=True, text=True)
        got = [l.strip() for l in vb.stdout.splitlines() if l.startswith(("enter:", "orbit:", "orbit during full", "light move:"))]
        lines += ["## Viewport", "",
                  "The viewport's session (`addon/hair_shadow/core/viewport.py`: a worker thread with one "
                  "persistent context, coarse frame then full) on the Sintel groom and head at 1280×720, one sun, "
                  "viewport shadow resolution 512, without Blender (`scripts/bench/viewport_core_bench.py`); times "
                  "from the request to the published frame. Targets (issue 9): first pixels after an orbit ≤ 100 ms, "
                  "full quality ≤ 1 s, first pixels after a light move ≤ 300 ms.", ""]
        lines += [f"- {g.split(';')[0] if 'all [' not in g else g.split('; all')[0]}" for g in got] or \
                 ["- (the session benchmark printed nothing)"]
        lines += ["", "The same measured in Blender's real UI under Xvfb, and the UI thread's longest blocks, are in "
                  "[VIEWPORT.md](VIEWPORT.md) (`scripts/bench_viewport.py`).", ""]
    with open("docs/RESULTS.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote docs/RESULTS.md and docs/error_vs_resolution.svg")


if __name__ == "__main__":
    sys.exit(main())
