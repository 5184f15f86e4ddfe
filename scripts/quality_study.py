#!/usr/bin/env python3
"""The quality study: regenerates docs/QUALITY.md and its figures (docs/quality_*.svg, *.png) from
`hairshadow eval` and `render` on the Sintel groom, and a Cycles render of a small groom
(issue 13, part 3). Needs NumPy (Debian's /usr/bin/python3); Blender for the Cycles section.

    /usr/bin/python3 scripts/quality_study.py [--build build] [--sintel ../shared/data/sintel]
        [--quick] [--fresh] [--no-cycles] [--blender blender]

Every evaluation is cached per configuration in out/quality/cache (one JSON per method variant,
light, resolution and receiver set), so a rerun after adding methods computes only what is new;
--fresh empties the cache first (do that when an existing method's code changes; a changed
parameter default changes every key by itself). --quick is a smoke
run: lower resolutions, fewer frames, a smaller Cycles render, its own cache and output folder
(out/quality-quick/, docs untouched unless --docs is given).

The method list is data (VARIANTS below); a variant the command line does not know (method or
parameter) is skipped with a printed note, so the study runs on any branch.
"""
import argparse
import hashlib
import json
import math
import os
import platform
import shutil
import struct
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from quality import svg  # noqa: E402

# ---- what is measured ------------------------------------------------------------------------------
# (label, CLI method, {parameter: value}, family). Families group variants in the plots. Variants of
# methods other branches add (dc-plus, occ, avsm, moments, fom) are listed too: skipped until the
# command line knows them. Adjust their parameters here if the merged names differ.
VARIANTS = [
    ("dc", "dc", {}, "dc"),
    ("dc-fused", "dc-fused", {}, "dc"),
    ("dc-plus", "dc-plus", {}, "dc-plus"),
    ("uniform-8", "uniform", {"uniform_bins": 8}, "uniform"),
    ("uniform-16", "uniform", {"uniform_bins": 16}, "uniform"),
    ("osm-64", "osm", {"osm_slices": 64}, "osm"),
    ("osm-256", "osm", {"osm_slices": 256}, "osm"),
    ("dom", "dom", {}, "dom"),
    ("depth", "depth", {}, "depth"),
    ("occ", "occ", {}, "occ"),
    ("avsm-8", "avsm", {}, "avsm"),
    ("moments-4", "moments", {"moment_pairs": 2}, "moments"),
    ("moments-8", "moments", {"moment_pairs": 4}, "moments"),
    ("fom", "fom", {}, "fom"),
]
DEFAULT = "dc-plus"  # the recommended default the "Done when" criteria are about
LIGHTS = [("L1", "sun (0.4, 0.3, −1)", ["--light-dir", "0.4,0.3,-1"]),
          ("L2", "sun (1, 0, −0.2)", ["--light-dir", "1,0,-0.2"]),
          ("L3", "point light at (0, −2, 1.5)", ["--light-pos", "0,-2,1.5"])]
# Error against K: (family label, CLI method, the parameter that is K).
K_SWEEP = [("dc", "dc", "clusters"), ("dc-fused", "dc-fused", "clusters"), ("dc-plus", "dc-plus", "dcplus_clusters")]
# Error against memory: the layer counts of the fixed-layout methods.
MEMORY_SWEEP = ([(f"uniform-{n}", "uniform", {"uniform_bins": n}, "uniform") for n in (4, 8, 16, 32)] +
                [(f"osm-{n}", "osm", {"osm_slices": n}, "osm") for n in (16, 32, 64, 128, 256)] +
                [(f"dom-{k}", "dom", {"dom_layers": k}, "dom") for k in (2, 8)])
# Temporal stability: these (where known) through every frame.
TEMPORAL = ["dc", "dc-fused", "dc-plus", "uniform-8", "osm-64", "osm-256", "dom", "occ", "avsm-8", "moments-4", "fom"]
CACHE_VERSION = 1
CREDIT = ("*Sintel* © Blender Foundation (CC-BY), via Ben Dansie's \"Sintel Lite\"; the groom resampled by "
          "frostbitten-hair-webgpu.")


def library_defaults(library):
    """{name: default} of the library's context parameters (what `eval --set` changes)."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "addon"))
    from hair_shadow import native
    lib = native.load(os.path.abspath(library))
    return {name: p.default for name, p in lib.parameters(native.ParameterTable.CONTEXT).items()}


class Study:
    def __init__(self, a):
        self.a = a
        self.cli = os.path.abspath(os.path.join(a.build, "hairshadow"))
        self.defaults = library_defaults(os.path.join(a.build, "libhairshadow.so"))
        self.out = os.path.abspath(a.out or ("out/quality-quick" if a.quick else "out/quality"))
        self.cache_dir = os.path.join(self.out, "cache")
        if a.fresh and os.path.isdir(self.cache_dir):
            shutil.rmtree(self.cache_dir)
        os.makedirs(self.cache_dir, exist_ok=True)
        self.own_groom = bool(a.hair)
        full = not (a.quick or a.hair or a.out)
        self.docs = os.path.abspath("docs" if (full or a.docs) else os.path.join(self.out, "docs"))
        os.makedirs(self.docs, exist_ok=True)
        self.hair = (["--hair", os.path.abspath(a.hair), "--up", a.up] if a.hair else
                     ["--hair", os.path.join(a.sintel, "sintel_hair.tfx"), "--up", "y"])
        self.notes = []          # printed and written into the doc
        self.computed = 0        # eval calls run (not from the cache)
        self.cached = 0          # results read from earlier runs' cache (this run's reuse not counted)
        self.t_start = time.time()
        self.timings = []        # (section, seconds)
        self.full_run = None     # the last run from an empty cache: {"seconds", "date", "variants", "sections"}
        self.known = {}          # label -> True / reason skipped

    # -- running the command line ---------------------------------------------------------------------
    def note(self, text):
        print("note: " + text, flush=True)
        if text not in self.notes:
            self.notes.append(text)

    def run_cli(self, args):
        r = subprocess.run([self.cli] + args, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"hairshadow {' '.join(args)}\n{r.stderr.strip()}")
        return r.stdout

    def probe(self, variants):
        """Which variants the command line knows: each built once on a tiny synthetic groom."""
        tiny = os.path.join(self.out, "probe.hair")
        if not os.path.exists(tiny):
            write_hair(tiny, synthetic_sheets(np.random.default_rng(1), 6, 3, 8), 0.004, 0.5)
        out = []
        for v in variants:
            label = v[0]
            if label not in self.known:
                r = subprocess.run([self.cli, "eval", "--hair", tiny, "--up", "z", "--shadow-res", "16", "--json",
                                    "--variant", variant_arg(v)], capture_output=True, text=True)
                self.known[label] = True if r.returncode == 0 else (r.stderr.strip().splitlines() or ["?"])[-1]
                if r.returncode != 0:  # the method list in the document says so too
                    print(f"note: `{label}` skipped: {self.known[label].replace('hairshadow: error: ', '')}", flush=True)
            if self.known[label] is True:
                out.append(v)
        return out

    def key(self, args, v, extra=""):
        # The defaults are in the key: a variant names only what it sets, and a result computed
        # under another default (say dc-plus's occupancy cells) must not be read back.
        text = json.dumps([CACHE_VERSION, args, list(v[:3]), extra, self.defaults], sort_keys=True)
        return hashlib.sha1(text.encode()).hexdigest()[:20]

    def evaluate(self, args, variants, what=""):
        """{label: eval result} for `variants` under `args` (hair, light, resolution, receiver options),
        from the cache where present; the rest in one eval call (one exact reference)."""
        variants = self.probe(variants)
        results, todo = {}, []
        for v in variants:
            path = os.path.join(self.cache_dir, self.key(args, v) + ".json")
            if os.path.exists(path):
                with open(path) as f:
                    results[v[0]] = json.load(f)["result"]
                self.cached += os.path.getmtime(path) < self.t_start
            else:
                todo.append(v)
        if todo:
            print(f"  eval {what}: {', '.join(v[0] for v in todo)}", flush=True)
            try:
                r = json.loads(self.run_cli(["eval"] + args + ["--json"] + [f"--variant={variant_arg(v)}" for v in todo]))
            except RuntimeError as e:
                if len(todo) == 1:
                    self.note(f"`{todo[0][0]}` failed for {what}: {str(e).splitlines()[-1]}")
                    return results
                for v in todo:  # one at a time, so one failure costs only its own variant
                    results.update(self.evaluate(args, [v], what))
                return results
            self.computed += 1
            for v in todo:
                res = dict(r[v[0]], _receivers=r["_receivers"], _view=r["_view"])
                with open(os.path.join(self.cache_dir, self.key(args, v) + ".json"), "w") as f:
                    json.dump({"args": args, "variant": list(v[:3]), "result": res}, f)
                results[v[0]] = res
        return results

    def section(self, name, fn, *args):
        t0 = time.time()
        print(f"== {name}", flush=True)
        r = fn(*args)
        self.timings.append((name, time.time() - t0))
        return r


def variant_arg(v):
    label, method, params = v[0], v[1], v[2]
    sets = ",".join(f"{k}={val}" for k, val in params.items())
    return f"{label}={method}" + (f":{sets}" if sets else "")


def write_hair(path, strands, thickness, transparency):
    """cyHair, every strand the same point count (the header's default segments)."""
    pts = np.asarray(strands, np.float32)
    n, m = pts.shape[:2]
    header = b"HAIR" + struct.pack("<4I5f", n, n * m, 2, m - 1, thickness, transparency, 1, 1, 1) + b"\0" * 88
    with open(path, "wb") as f:
        f.write(header + pts.tobytes())


def synthetic_sheets(rng, per_layer, layers, points):
    out = []
    for li in range(layers):
        for k in range(per_layer):
            y = -0.3 + 0.6 * k / max(1, per_layer - 1)
            xs = np.linspace(-0.4, 0.4, points)
            out.append(np.stack([xs, np.full(points, y), np.full(points, 0.2 + 0.05 * li)], 1))
    return out


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def fmt(v, digits=4):
    return "–" if v is None else f"{v:.{digits}f}"


def rotate_z(d, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return (c * d[0] - s * d[1], s * d[0] + c * d[1], d[2])


def view_x_axis(direction):
    """The light view's x axis for a sun (core/light_view.cpp: cross(f, helper), helper z unless the
    light is within 26° of vertical)."""
    f = np.asarray(direction, float) / np.linalg.norm(direction)
    helper = np.array([0, 0, 1.0]) if abs(f[2]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(f, helper)
    return x / np.linalg.norm(x)


# ---- sections ----------------------------------------------------------------------------------------
def main_table(st, resolutions):
    """MAE per light and resolution, both receiver sets."""
    tables = {}
    for split in (False, True):
        for lid, _, light in LIGHTS:
            for res in resolutions:
                args = st.hair + light + ["--shadow-res", str(res)] + (["--split-receivers"] if split else [])
                tables[(split, lid, res)] = st.evaluate(args, VARIANTS, f"{lid} {res}²{' split' if split else ''}")
    return tables


def resolution_sweep(st, resolutions):
    out = {}
    for split in (False, True):
        for res in resolutions:
            vs = [v for v in VARIANTS if not (v[0] == "osm-256" and res > 1024)]  # 4 GiB at 2048²
            args = st.hair + LIGHTS[0][2] + ["--shadow-res", str(res)] + (["--split-receivers"] if split else [])
            out[(split, res)] = st.evaluate(args, vs, f"L1 {res}²{' split' if split else ''}")
    if max(resolutions) > 1024:
        st.note("`osm-256` is left out at 2048²: its map alone is 4 GiB, over the default memory limit.")
    return out


def k_sweep(st, res, ks):
    variants = []
    for fam, method, param in K_SWEEP:
        variants += [(f"{fam}-K{k}", method, {param: k}, fam) for k in ks]
    return st.evaluate(st.hair + LIGHTS[0][2] + ["--shadow-res", str(res)], variants, f"K sweep {res}²")


def memory_sweep(st, res):
    return st.evaluate(st.hair + LIGHTS[0][2] + ["--shadow-res", str(res)], MEMORY_SWEEP, f"memory sweep {res}²")


def temporal(st, kind, res, frames):
    """Frame-to-frame change of V per method against exact's: `sun` turns L1 1° per frame about the
    world's up axis; `move` translates the hair 0.1 texel per frame across the light's view (L1, the
    view fixed by --view-fit-span over the whole path). Returns {label: stats}."""
    variants = st.probe([v for v in VARIANTS if v[0] in TEMPORAL])
    base = st.hair + ["--shadow-res", str(res)]
    l1 = (0.4, 0.3, -1.0)
    if kind == "move":
        ex = view_x_axis(l1)
        path_len = 1.0  # provisional: the texel size comes from a view fitted over the path
        for _ in range(2):
            span = ex * path_len
            span_arg = ",".join(f"{c:.7f}" for c in span)
            view = json.loads(st.run_cli(["eval"] + base + ["--light-dir", "0.4,0.3,-1", "--methods", "depth",
                                                           "--view-fit-span", span_arg, "--json"]))["_view"]
            texel = 1.0 / view["texels_per_unit"]
            path_len = 0.1 * texel * (frames - 1)
        step = ex * 0.1 * texel
    todo = []
    stats = {}
    for v in variants:
        path = os.path.join(st.cache_dir, st.key(base, v, f"temporal-{kind}-{frames}") + ".json")
        if os.path.exists(path):
            with open(path) as f:
                stats[v[0]] = json.load(f)
            st.cached += os.path.getmtime(path) < st.t_start
        else:
            todo.append(v)
    if not todo:
        return stats
    print(f"  {kind}: {frames} frames at {res}² for {', '.join(v[0] for v in todo)}", flush=True)
    acc = {v[0]: np.zeros(4) for v in todo}  # sum |dV_m - dV_e|, sum |dV_m|, sum |dV_e|, sum |V_m - V_e|
    prev = None
    count = 0
    npy = os.path.join(st.out, f"temporal_{kind}.npy")
    for f in range(frames):
        if kind == "sun":
            d = rotate_z(l1, float(f))
            args = base + ["--light-dir", ",".join(f"{c:.7f}" for c in d)]
        else:
            args = base + ["--light-dir", "0.4,0.3,-1", "--view-fit-span", span_arg,
                           "--hair-offset", ",".join(f"{c:.9f}" for c in step * f)]
        st.run_cli(["eval"] + args + ["--json", "--dump-v", npy] + [f"--variant={variant_arg(v)}" for v in todo])
        st.computed += 1
        V = np.load(npy).astype(np.float64)
        for i, v in enumerate(todo, 1):
            acc[v[0]][3] += np.abs(V[i] - V[0]).mean()
        if prev is not None:
            de = V[0] - prev[0]
            for i, v in enumerate(todo, 1):
                dm = V[i] - prev[i]
                acc[v[0]][:3] += (np.abs(dm - de).mean(), np.abs(dm).mean(), np.abs(de).mean())
            count += 1
        prev = V
    os.remove(npy)
    for v in todo:
        s = acc[v[0]]
        stats[v[0]] = {"frames": frames, "delta_error": s[0] / count, "mean_abs_delta": s[1] / count,
                       "mean_abs_delta_exact": s[2] / count, "flicker_ratio": s[1] / s[2], "mae": s[3] / frames}
        if kind == "move":
            stats[v[0]]["texels_per_frame"] = 0.1
        with open(os.path.join(st.cache_dir, st.key(base, v, f"temporal-{kind}-{frames}") + ".json"), "w") as fo:
            json.dump(stats[v[0]], fo)
    return stats


def figure5(st, res):
    """The paper's Figure 5: T(s) along one ray. Left: the Sintel texel with the most fragments (L1);
    middle and right: synthetic rays through 4 and 8 Gaussian layers of strands."""
    want = ["uniform-8", "dc", "dc-plus"]
    variants = st.probe([v for v in VARIANTS if v[0] in want])
    panels = []
    path = os.path.join(st.out, "fig5_sintel.json")
    st.run_cli(["eval"] + st.hair + LIGHTS[0][2] + ["--shadow-res", str(res), "--dump-texel", path, "--json"] +
               [f"--variant={variant_arg(v)}" for v in variants])
    with open(path) as f:
        panels.append(("Sintel, L1 " + f"{res}²", json.load(f)))
    for q in (4, 8):
        rng = np.random.default_rng(q)
        centres = np.sort(rng.uniform(0.25, 0.75, q))
        widths = rng.uniform(0.01, 0.04, q)
        weights = rng.uniform(0.5, 1.5, q)
        strands = []
        n = 160
        comp = rng.choice(q, n, p=weights / weights.sum())
        for c in comp:  # horizontal strands through a small patch at Gaussian depths, light straight down
            z = 1.0 - (centres[c] + widths[c] * rng.standard_normal())
            y = rng.uniform(-0.02, 0.02)
            xs = np.linspace(-0.5, 0.5, 8)
            strands.append(np.stack([xs, np.full(8, y), np.full(8, z)], 1))
        hair = os.path.join(st.out, f"fig5_gauss{q}.hair")
        write_hair(hair, strands, 0.004, 0.7)
        path = os.path.join(st.out, f"fig5_gauss{q}.json")
        st.run_cli(["eval", "--hair", hair, "--up", "z", "--light-dir", "0,0,-1", "--shadow-res", "64",
                    "--set", "kernel_width=2", "--dump-texel", path, "--texel", "32,32", "--json"] +
                   [f"--variant={variant_arg(v)}" for v in variants])
        with open(path) as f:
            panels.append((f"{q} Gaussian layers (synthetic)", json.load(f)))
    parts = svg.document(1140, 380)
    colours = {"exact": "#1f77b4", "dc": "#d62728", "uniform-8": "#2ca02c", "dc-plus": "#9467bd"}
    for i, (title, t) in enumerate(panels):
        box = (60 + i * 360, 40, 60 + i * 360 + 300, 320)
        s = np.array(t["s"])
        frags = np.array(t["fragments"])
        ax = svg.Axes(parts, box, (s[0], s[-1]), (0, 100), None, None, title, "normalised light depth s",
                      "absorbed, 100 (1 − V) %" if i == 0 else "")
        # Fragment density: optical weight per depth bin, scaled to the plot (grey bars).
        hist, edges = np.histogram(frags[:, 0], bins=60, range=(s[0], s[-1]), weights=frags[:, 1])
        if hist.max() > 0:
            ax.bars(0.5 * (edges[1:] + edges[:-1]), 40 * hist / hist.max(), edges[1] - edges[0], "#ddd")
        ex = [(s[0], 0.0)] + [(d, 100 * (1 - math.exp(-T))) for d, _, T in frags] + [(s[-1], 100 * (1 - math.exp(-frags[-1, 2])))]
        ax.line(ex, colours["exact"], step=True)
        for label in ("uniform-8", "dc", "dc-plus"):
            if label in t["methods"]:
                T = np.array(t["methods"][label]["T"])
                ax.line(list(zip(s, 100 * (1 - np.exp(-T)))), colours[label], width=1.6)
        dc = t["methods"].get("dc")
        if dc:
            K = dc["layers"]
            data = dc["texel_data"]
            for k in range(K):
                L, R, B = data[k], data[K + k], data[2 * K + k]
                if B > 0:
                    ax.marker(0.5 * (L + R), 2, colours["dc"], "star", 6)
        u = t["methods"].get("uniform-8")
        if u:
            zmin, zmax = u["texel_data"][0], u["texel_data"][1]
            N = u["layers"]
            for k in range(N + 1):
                ax.marker(zmin + (zmax - zmin) * k / N, 1.5, colours["exact"], "triangle", 4)
        legend = [("exact", colours["exact"])] + [(l, colours[l]) for l in ("uniform-8", "dc", "dc-plus") if l in t["methods"]]
        ax.legend(legend, box[0] + 8, box[1] + 14)
        t["title"] = title
    svg.save(parts, os.path.join(st.docs, "quality_figure5.svg"))
    return [(title, len(t["fragments"]), t["texel"]) for title, t in panels]


def render_images(st, width, height):
    """examples/sintel.json rendered with dc, the default and exact; |V - V_exact| heat maps."""
    scene = "examples/sintel.json"
    if not os.path.exists(os.path.join(st.a.sintel, "sintel_head.obj")):
        st.note("Sintel's head is missing: no renders.")
        return []
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "addon"))
    import exr  # noqa: E402  (the tests' minimal OpenEXR reader)
    methods = [m for m in ("dc", DEFAULT, "exact") if m == "exact" or any(v[1] == m for v in st.probe(
        [v for v in VARIANTS if v[1] == m]))]
    vis = {}
    rows = []
    for m in methods:
        path = os.path.join(st.out, f"render_{m}.exr")
        png = os.path.join(st.docs, f"quality_sintel_{m}.png")
        r = json.loads(st.run_cli(["render", scene, "-o", path, "--png", png, "--method", m, "--width", str(width),
                                   "--height", str(height), "--json"]))
        img = exr.read(path)
        vis[m] = (img["HairVisibility"], img["HairAlpha"])
        rows.append((m, r["shadow_ms"], r["frame_ms"]))
    errs = {}
    for m in methods:
        if m == "exact":
            continue
        v, a = vis[m]
        ve, ae = vis["exact"]
        cover = np.maximum(a, ae) > 0.05
        e = np.abs(v - ve) * cover
        errs[m] = (float(e[cover].mean()), float(np.percentile(e[cover], 99)))
        heat = heat_map(e, cover, 0.1)
        svg.write_png(os.path.join(st.docs, f"quality_sintel_{m}_error.png"), heat, e.shape[1], e.shape[0])
    return rows, errs


def heat_map(e, cover, vmax):
    """|error| as black -> red -> yellow -> white over [0, vmax]; dark blue where no hair."""
    t = np.clip(e / vmax, 0, 1)
    r = np.clip(3 * t, 0, 1)
    g = np.clip(3 * t - 1, 0, 1)
    b = np.clip(3 * t - 2, 0, 1)
    rgb = np.stack([r, g, b], -1)
    rgb[~cover] = (0.08, 0.08, 0.16)
    return (rgb * 255 + 0.5).astype(np.uint8).tobytes()


# ---- the Cycles comparison ------------------------------------------------------------------------------
def cycles_groom(path, strands, radius, opacity, seed=5):
    """A flat groom over a receiver plane: strands along x in a slab 0.15-0.35 above z = 0, wavy,
    their number per area rising along y so that the plane sees optical depths from 0 to about 3."""
    rng = np.random.default_rng(seed)
    pts = []
    m = 24
    for _ in range(strands):
        y0 = -0.4 + 0.8 * math.sqrt(rng.uniform())  # density rises linearly with y
        z0 = rng.uniform(0.15, 0.35)
        x = np.linspace(-0.45, 0.45, m)
        ph = rng.uniform(0, 2 * math.pi)
        y = y0 + 0.02 * np.sin(6 * x + ph) + 0.004 * rng.standard_normal(m).cumsum() / math.sqrt(m)
        z = z0 + 0.01 * np.sin(4 * x + ph * 1.3)
        pts.append(np.stack([x, y, z], 1))
    write_hair(path, pts, 2 * radius, 1 - opacity)
    return np.asarray(pts, np.float32)


def cycles_comparison(st, quick):
    blender = shutil.which(st.a.blender)
    if not blender or st.a.no_cycles:
        st.note("Cycles comparison skipped (" + ("--no-cycles" if st.a.no_cycles else "no blender") + ").")
        return None
    res = 128 if quick else 256
    samples = 16 if quick else 64
    strands = 1500
    radius, opacity = 0.001, 0.35
    light = (0.0, 0.0, -1.0)  # straight down
    # The receiver plane cuts through the hair's slab (0.15-0.35): below all of it at the left edge,
    # above it at the right, so receivers see every depth inside the hair.
    plane_z, slope = 0.25, 0.3
    work = os.path.join(st.out, "cycles")
    os.makedirs(work, exist_ok=True)
    hair = os.path.join(work, "groom.hair")
    cycles_groom(hair, strands, radius, opacity)
    key = hashlib.sha1(open(hair, "rb").read() + f"{res} {samples} {plane_z} {slope} v2".encode()).hexdigest()[:16]
    shadowed, unshadowed = (os.path.join(work, f"{n}_{key}.exr") for n in ("shadowed", "unshadowed"))
    t0 = time.time()
    if not (os.path.exists(shadowed) and os.path.exists(unshadowed)):
        script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "quality", "cycles_scene.py")
        r = subprocess.run([blender, "-b", "--factory-startup", "--python", script, "--", "--hair", hair,
                            "--res", str(res), "--samples", str(samples), "--out-shadowed", shadowed,
                            "--out-unshadowed", unshadowed, "--plane-z", str(plane_z), "--plane-slope", str(slope)],
                           capture_output=True, text=True)
        if r.returncode != 0 or not os.path.exists(shadowed):
            st.note("Cycles render failed: " + (r.stderr or r.stdout)[-400:])
            return None
    cycles_s = time.time() - t0
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "addon"))
    import exr  # noqa: E402
    lit, dark = exr.read(unshadowed), exr.read(shadowed)
    T_cycles = (dark["R"] + dark["G"] + dark["B"]) / np.maximum(lit["R"] + lit["G"] + lit["B"], 1e-9)
    # Pixel centres on the plane: an orthographic camera looking down, 1 m across, rows top to bottom.
    c = (np.arange(res) + 0.5) / res - 0.5
    X, Y = np.meshgrid(c, -c)
    pts = os.path.join(work, "plane_points.txt")
    np.savetxt(pts, np.stack([X.ravel(), Y.ravel(), plane_z + slope * X.ravel()], 1), fmt="%.6f")
    out = {"res": res, "samples": samples, "strands": strands, "radius": radius, "opacity": opacity,
           "cycles_s": cycles_s, "maps": {}, "plane": (plane_z, slope)}
    # Our maps with texels of two, one and half a render pixel over the hair (0.9 m plus margins).
    vs = st.probe([v for v in VARIANTS if v[0] in ("dc", "dc-plus", "uniform-8", "osm-256")])
    images = None
    for sres in (res // 2, res, 2 * res):
        npy = os.path.join(work, f"ours_{sres}.npy")
        r = json.loads(st.run_cli(["eval", "--hair", hair, "--up", "z", "--light-dir", ",".join(map(str, light)),
                                   "--shadow-res", str(sres), "--receivers", pts, "--dump-v", npy, "--json"] +
                                  [f"--variant={variant_arg(v)}" for v in vs]))
        V = np.load(npy).reshape(-1, res, res)
        rows = ["exact"] + [v[0] for v in vs]
        out["maps"][sres] = {name: compare(V[i], T_cycles) for i, name in enumerate(rows)}
        out["maps"][sres]["_texel_mm"] = 1000.0 / r["_view"]["texels_per_unit"]
        if sres == res:
            images = (V[0], T_cycles)
    # Images: Cycles' T, our exact, and the difference.
    ours, cyc = images
    for name, img in (("cycles", cyc), ("exact", ours)):
        g = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
        svg.write_png(os.path.join(st.docs, f"quality_cycles_{name}.png"), np.repeat(g[..., None], 3, -1).tobytes(),
                      res, res)
    d = ours - cyc
    rgb = np.stack([np.clip(0.5 + 2.5 * d, 0, 1), np.clip(0.5 - 2.5 * np.abs(d), 0, 1), np.clip(0.5 - 2.5 * d, 0, 1)], -1)
    svg.write_png(os.path.join(st.docs, "quality_cycles_difference.png"), (rgb * 255 + 0.5).astype(np.uint8).tobytes(),
                  res, res)
    series = [(f"{sres}² ({out['maps'][sres]['_texel_mm']:.1f} mm)",
               [(c_, r_) for c_, r_, _ in out["maps"][sres]["exact"]["tau_bins"]], None) for sres in out["maps"]]
    svg.line_plot(os.path.join(st.docs, "quality_cycles_tau_ratio.svg"), series,
                  "optical depth, exact over Cycles' (4×4-pixel blocks), by Cycles' T", "Cycles transmittance T",
                  "τ ours / τ Cycles", xlog=None, width=860)
    return out


def compare(ours, cycles):
    d = ours - cycles
    dark = cycles < 0.8
    # 4x4 blocks: the Monte Carlo noise of the render averages out (16 pixels, each of `samples`).
    b = lambda a: a[: a.shape[0] // 4 * 4, : a.shape[1] // 4 * 4].reshape(a.shape[0] // 4, 4, -1, 4).mean((1, 3))
    db, darkb = b(ours) - b(cycles), b(cycles) < 0.8
    tau_c, tau_o = -np.log(np.clip(cycles[dark], 1e-4, 1)), -np.log(np.clip(ours[dark], 1e-4, 1))
    # Optical depth of 4x4 blocks (T averaged first, so noise and blur do not bias the logarithm), by
    # Cycles' T: [(bin centre, tau ours / tau Cycles, blocks)].
    bo, bc = b(ours), b(cycles)
    tau_bins = []
    for lo, hi in ((0.05, 0.2), (0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 0.95)):
        m = (bc >= lo) & (bc < hi)
        if m.sum() >= 10:
            tau_bins.append((0.5 * (lo + hi), float(np.mean(-np.log(bo[m])) / np.mean(-np.log(bc[m]))), int(m.sum())))
    tau_bo, tau_bc = -np.log(np.clip(bo[darkb], 1e-4, 1)), -np.log(np.clip(bc[darkb], 1e-4, 1))
    return {"mae": float(np.abs(d).mean()), "mae_dark": float(np.abs(d[dark]).mean()), "bias": float(d.mean()),
            "bias_dark": float(d[dark].mean()), "mae_4x4": float(np.abs(db).mean()),
            "mae_dark_4x4": float(np.abs(db[darkb]).mean()), "dark_fraction": float(dark.mean()),
            "tau_ratio_dark": float(tau_o.mean() / tau_c.mean()),
            "tau_ratio_dark_4x4": float(tau_bo.mean() / tau_bc.mean()), "tau_bins": tau_bins}


# ---- the document ------------------------------------------------------------------------------------
def marks(value, u8, osm256):
    m = ""
    if value is not None and u8 is not None and value <= 0.5 * u8:
        m += "*"
    if value is not None and osm256 is not None and value <= osm256:
        m += "†"
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build")
    ap.add_argument("--sintel", default="../shared/data/sintel")
    ap.add_argument("--quick", action="store_true", help="smoke run: low resolutions, few frames (out/quality-quick)")
    ap.add_argument("--docs", action="store_true", help="with --quick: write docs/ anyway")
    ap.add_argument("--fresh", action="store_true", help="empty the cache first")
    ap.add_argument("--no-cycles", action="store_true")
    ap.add_argument("--blender", default="blender")
    ap.add_argument("--no-images", action="store_true", help="leave out the Sintel renders")
    ap.add_argument("--hair", help="another groom instead of Sintel's (the smoke test's); implies --no-images")
    ap.add_argument("--up", default="z", choices=("y", "z"), help="--hair's up axis")
    ap.add_argument("--out", help="work folder (default out/quality, out/quality-quick with --quick); with --out, "
                    "--quick or --hair the document goes to OUT/docs unless --docs")
    a = ap.parse_args()
    t_start = time.time()
    load_start = os.getloadavg()[0]  # other work on the machine stretches every time below
    st = Study(a)
    if not os.path.exists(st.cli):
        sys.exit(f"quality_study: {st.cli} not found (build it: cmake --build {a.build} --target hairshadow_cli)")
    if not a.hair and not os.path.exists(os.path.join(a.sintel, "sintel_hair.tfx")):
        sys.exit(f"quality_study: the Sintel groom is not in {a.sintel} (--sintel DIR)")
    q = a.quick
    main_res = [128, 256] if q else [512, 1024]
    sweep_res = [128, 256] if q else [256, 512, 1024, 2048]
    table_res = main_res[-1]
    tables = st.section("main table", main_table, st, main_res)
    sweep = st.section("resolution sweep", resolution_sweep, st, sweep_res)
    ks = st.section("K sweep", k_sweep, st, table_res, [2, 4, 8] if q else [2, 3, 4, 5, 6, 7, 8])
    mem = st.section("memory sweep", memory_sweep, st, table_res)
    t_frames, t_res = (6, 64) if q else (60, 256)
    m_frames = 6 if q else 30
    sun = st.section("temporal: turning sun", temporal, st, "sun", t_res, t_frames)
    move = st.section("temporal: moving hair", temporal, st, "move", t_res, m_frames)
    fig5 = st.section("figure 5", figure5, st, table_res)
    cyc = st.section("Cycles comparison", cycles_comparison, st, q)
    imgs = [] if (a.no_images or a.hair) else st.section("images", render_images, st, *((320, 180) if q else (1280, 720)))
    total_s = time.time() - t_start
    # The cost of the whole study is that of a run from an empty cache: recorded when one happens.
    record = os.path.join(st.cache_dir, "_full_run.json")
    if st.cached == 0:
        with open(record, "w") as f:
            json.dump({"seconds": total_s, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                       "load": [load_start, os.getloadavg()[0]],
                       "variants": [v[0] for v in VARIANTS if st.known.get(v[0]) is True],
                       "sections": st.timings}, f)
    st.full_run = json.load(open(record)) if os.path.exists(record) else None
    write_doc(st, a, tables, sweep, ks, mem, sun, move, fig5, cyc, imgs, main_res, sweep_res, table_res,
              (t_frames, t_res, m_frames), total_s)
    print(f"wrote {os.path.join(st.docs, 'QUALITY.md')} in {total_s / 60:.1f} min ({st.computed} eval calls run, "
          f"{st.cached} results from the cache)")


def write_doc(st, a, tables, sweep, ks, mem, sun, move, fig5, cyc, imgs, main_res, sweep_res, table_res, tparams,
              total_s):
    known = [v for v in VARIANTS if st.known.get(v[0]) is True]
    labels = [v[0] for v in known]
    fam = {v[0]: v[3] for v in VARIANTS + MEMORY_SWEEP}
    cmd = ("/usr/bin/python3 " + " ".join(["scripts/quality_study.py"] + sys.argv[1:]) if (a.quick or a.hair or a.out)
           else "make quality` = `/usr/bin/python3 scripts/quality_study.py --build build --sintel ../shared/data/sintel")
    L = ["# Quality study", "",
         f"Generated by `scripts/quality_study.py` (`{cmd}`) on {time.strftime('%Y-%m-%d')}: {cpu_name()}, "
         f"{os.cpu_count()} threads, the CPU backend. Do not edit by hand. "
         + (f"**The whole study, from an empty cache, took {st.full_run['seconds'] / 60:.1f} min** (run of "
            f"{st.full_run['date']}, methods {', '.join(st.full_run['variants'])}; the machine's load average was "
            f"{st.full_run['load'][0]:.1f} at its start and {st.full_run['load'][1]:.1f} at its end, on "
            f"{os.cpu_count()} cores shared with other work). " if st.full_run else
            "No run from an empty cache is recorded in this cache. ")
         + f"This run took {total_s / 60:.1f} min ({st.computed} `eval` calls run, {st.cached} results read from the "
         "cache in `out/quality/cache`). "
         + ("**Quick mode**: low resolutions and few frames, a smoke run, not the study. " if a.quick else ""), "",
         (f"Data: `{st.hair[1]}` (a smoke run on another groom, not the study). " if st.own_groom else
          "Data: the Sintel groom (11,400 strands, 171,000 segments; strand radius 0.1 mm, opacity 0.5, the `eval` "
          "defaults, as in [RESULTS.md](RESULTS.md)). " + CREDIT), "",
         "Errors are mean absolute errors of transmittance V against `exact` (every fragment, sorted), looked up "
         "with the same bilinear filter and receiver bias (0.002), so they measure the representation alone. "
         "Methods, as `scripts/quality_study.py` lists them (label = method with parameters):", ""]
    for v in VARIANTS:
        why = str(st.known.get(v[0], "not run")).replace("hairshadow: error: ", "")
        status = "" if st.known.get(v[0]) is True else f" — *skipped: {why}*"
        params = ", ".join(f"{k}={val}" for k, val in v[2].items())
        L.append(f"- `{v[0]}`: `{v[1]}`{' (' + params + ')' if params else ''}{status}")
    L.append("")
    if st.notes:
        L += ["Notes from this run:", ""] + [f"- {n}" for n in st.notes] + [""]

    # ---- figure 5 ---------------------------------------------------------------------------------------
    L += ["## The paper's Figure 5: T(s) along one ray", "",
          "![Figure 5 reproduced](quality_figure5.svg)", "",
          "Absorbed fraction 100 (1 − V(s)) along one light-view texel, as in the paper's Figure 5: exact (blue "
          "steps), uniform-8 (green; blue triangles mark its bin edges), 4-means `dc` (red; red stars mark its "
          "cluster centres) and the default where it exists; grey bars are the fragments' optical weight per depth "
          "(scaled). " + "; ".join(f"{t}: texel {tx}, {n} fragments" for t, n, tx in fig5) + ". The synthetic rays are "
          "160 horizontal strands (opacity 0.7) at depths drawn from Q = 4 and Q = 8 Gaussians, lit from above, "
          "64² map, kernel σ 2 texels.", ""]

    # ---- main table ---------------------------------------------------------------------------------------
    def table(split, field, title):
        cols = [(lid, res) for res in main_res for lid, _, _ in LIGHTS]
        out = [title, "", "| method | B/texel | passes | build ms (L1 " + f"{table_res}²) | " +
               " | ".join(f"{lid} {res}²" for lid, res in cols) + " |", "|---|---|---|---|" + "---|" * len(cols)]
        for label in labels:
            row = tables.get((split, "L1", table_res), {}).get(label)
            if row is None:
                continue
            cells = []
            for lid, res in cols:
                t = tables.get((split, lid, res), {})
                val = t.get(label, {}).get(field)
                cells.append(fmt(val) + marks(val, t.get("uniform-8", {}).get(field), t.get("osm-256", {}).get(field)))
            name = f"**`{label}`**" if label == DEFAULT else f"`{label}`"
            out.append(f"| {name} | {row['bytes_per_texel']:.0f} | {row['passes']} | {row['build_ms']:.0f} | " +
                       " | ".join(cells) + " |")
        out.append("")
        return out

    L += ["## Error per light and resolution", "",
          "`*`: at most half uniform-8's error in that column; `†`: at most OSM-256's (default bias). Build ms: "
          "one build on a shared 2-core machine (noise ±30 %), setup included.", ""]
    L += table(False, "mae", "### Receivers at segment midpoints (self-shadowing included)")
    L += table(True, "mae_left_out", "### Receivers on strands left out of the map (maps from even strands; shadow "
               "from other strands only)")
    L += table(True, "mae_kept", "### The same split maps, receivers on the kept strands")
    L += main_summary(tables, main_res, labels)
    # The done-when verdict for the default.
    if DEFAULT in labels:
        L += verdict(tables, main_res)
    else:
        L += [f"The recommended default `{DEFAULT}` is not on this branch: no verdict.", ""]

    # ---- resolution -----------------------------------------------------------------------------------------
    for split, field, name, title in ((False, "mae", "quality_error_vs_resolution.svg", "segment midpoints"),
                                      (True, "mae_left_out", "quality_error_vs_resolution_left_out.svg",
                                       "receivers on left-out strands")):
        series = []
        for label in labels:
            if label == "depth":
                continue
            pts = [(r, sweep.get((split, r), {}).get(label, {}).get(field)) for r in sweep_res]
            if any(y is not None for _, y in pts):
                series.append((label, pts, "6,3" if fam[label] in ("osm", "uniform") else None))
        svg.line_plot(os.path.join(st.docs, name), series, f"Sintel, L1: error against resolution ({title})",
                      "shadow resolution (texels per side)", "mean absolute error of V", xlog=2, xticks=sweep_res)
    L += ["## Error against resolution (L1)", "",
          "![error against resolution](quality_error_vs_resolution.svg)", "",
          "![error against resolution, left-out receivers](quality_error_vs_resolution_left_out.svg)", "",
          "| method | " + " | ".join(f"{r}² mid" for r in sweep_res) + " | " + " | ".join(f"{r}² left-out" for r in sweep_res)
          + " |", "|---|" + "---|" * (2 * len(sweep_res))]
    for label in labels:
        a_ = [fmt(sweep.get((False, r), {}).get(label, {}).get("mae")) for r in sweep_res]
        b_ = [fmt(sweep.get((True, r), {}).get(label, {}).get("mae_left_out")) for r in sweep_res]
        L.append(f"| `{label}` | " + " | ".join(a_ + b_) + " |")
    L += ["", "With receivers on the strands in the map, the receiver's own strand is a step in its texel's T(s) just "
          "behind the biased receiver; a representation that smears that step over a bin or a cluster puts part of it "
          "in front (self-shadowing), and as texels shrink the own strand's share of a texel's optical depth grows. "
          "Receivers on left-out strands have no own step, which isolates the representation of the other strands."]
    lo, hi = sweep_res[0], sweep_res[-1]
    growth = []
    for label in labels:
        a0, a1 = (sweep.get((False, r), {}).get(label, {}).get("mae") for r in (lo, hi))
        b0, b1 = (sweep.get((True, r), {}).get(label, {}).get("mae_left_out") for r in (lo, hi))
        if None not in (a0, a1, b0, b1) and label != "depth":
            growth.append(f"`{label}` {a1 / a0:.2f}× / {b1 / b0:.2f}×")
    if growth:
        L += [f"From {lo}² to {hi}² the error grows (midpoints / left-out receivers): " + ", ".join(growth) + "."]
    L.append("")

    # ---- K and memory ----------------------------------------------------------------------------------------
    series = []
    for fam_label, _, _ in K_SWEEP:
        pts = sorted((int(lab.rsplit("-K", 1)[1]), r["mae"]) for lab, r in ks.items() if lab.rsplit("-K", 1)[0] == fam_label)
        if pts:
            series.append((fam_label, pts, None))
    for ref in ("uniform-8", "osm-256"):
        val = tables.get((False, "L1", table_res), {}).get(ref, {}).get("mae")
        if val is not None and series:
            xs = [x for _, p, _ in series for x, _ in p]
            series.append((ref, [(min(xs), val), (max(xs), val)], "4,4"))
    if series:
        svg.line_plot(os.path.join(st.docs, "quality_error_vs_k.svg"), series, f"Sintel, L1 {table_res}²: error against K",
                      "clusters K", "mean absolute error of V", xlog=None)
    L += [f"## Error against K (L1, {table_res}², midpoints)", "", "![error against K](quality_error_vs_k.svg)", "",
          "| variant | B/texel | passes | mae |", "|---|---|---|---|"]
    for lab, r in ks.items():
        L.append(f"| `{lab}` | {r['bytes_per_texel']:.0f} | {r['passes']} | {r['mae']:.4f} |")
    L.append("")

    # Pareto: every method at L1 table_res, plus the memory and K sweeps.
    base = tables.get((False, "L1", table_res), {})
    pts_mem = [(lab, r["bytes_per_texel"], r["mae"], fam[lab]) for lab, r in base.items() if lab != "depth"]
    pts_mem += [(lab, r["bytes_per_texel"], r["mae"], fam[lab]) for lab, r in mem.items() if lab not in base]
    pts_mem += [(lab, r["bytes_per_texel"], r["mae"], lab.rsplit("-K", 1)[0]) for lab, r in ks.items()
                if not lab.endswith("-K4")]
    pts_time = [(lab, r["build_ms"], r["mae"], fam[lab]) for lab, r in base.items()]
    if pts_mem:
        parts = svg.document(1160, 470)
        families = sorted({p[3] for p in pts_mem + pts_time})
        ax, _ = svg.scatter_panel(parts, (70, 40, 540, 410), pts_mem, "bytes per texel (stored)", "mean absolute error of V",
                                  f"error against memory (L1 {table_res}²)", families=families)
        ax2, _ = svg.scatter_panel(parts, (650, 40, 1120, 410), pts_time, "build ms (one build, CPU)", "",
                                   f"error against build time (L1 {table_res}²)", families=families)
        ax2.legend([(f, svg.colour(families.index(f))) for f in families], 560, 60)
        svg.save(parts, os.path.join(st.docs, "quality_pareto.svg"))
        front = pareto(pts_mem)
        L += [f"## Error against memory and build time (L1, {table_res}², midpoints)", "",
              "![Pareto: error against bytes per texel and build time](quality_pareto.svg)", "",
              "Every method of the main table plus the layer sweeps (uniform N, OSM N, DOM K) and the K sweep. "
              "On the memory front (no variant both smaller and more accurate): " +
              ", ".join(f"`{l}` ({b:.0f} B, {e:.4f})" for l, b, e, _ in front) + ".", "",
              "| variant | B/texel | passes | build ms | mae |", "|---|---|---|---|---|"]
        for lab, r in mem.items():
            L.append(f"| `{lab}` | {r['bytes_per_texel']:.0f} | {r['passes']} | {r['build_ms']:.0f} | {r['mae']:.4f} |")
        L.append("")

    # ---- temporal -------------------------------------------------------------------------------------------
    t_frames, t_res, m_frames = tparams
    L += ["## Temporal stability", "",
          f"Two sequences at {t_res}² (receivers: segment midpoints): the sun L1 turning 1° per frame about the "
          f"vertical for {t_frames} frames, and the hair moving rigidly 0.1 texel per frame across the light's view "
          f"for {m_frames} frames (the view fitted once over the whole path with `--view-fit-span`, so the texel "
          "grid stays put while the hair slides over it). Per frame pair and receiver, ΔV = V(f) − V(f−1). "
          "**ΔV error** is the mean |ΔV_method − ΔV_exact| (change that exact does not have: flicker, or change it "
          "misses); **flicker ratio** is mean |ΔV_method| / mean |ΔV_exact| (1 = changes as much as the truth); "
          "mae is the mean |V − V_exact| over the frames.", "",
          "| method | sun: ΔV error | sun: flicker ratio | sun: mae | move: ΔV error | move: flicker ratio | move: mae |",
          "|---|---|---|---|---|---|---|"]
    for lab in labels:
        s, m = sun.get(lab), move.get(lab)
        if not s and not m:
            continue
        c = lambda d, k, n=5: fmt(d[k], n) if d else "–"
        name = f"**`{lab}`**" if lab == DEFAULT else f"`{lab}`"
        L.append(f"| {name} | {c(s, 'delta_error')} | {c(s, 'flicker_ratio', 2)} | {c(s, 'mae', 4)} | "
                 f"{c(m, 'delta_error')} | {c(m, 'flicker_ratio', 2)} | {c(m, 'mae', 4)} |")
    ex = next(iter(sun.values()), None)
    exm = next(iter(move.values()), None)
    if ex and exm:
        L += ["", f"Exact's own mean |ΔV| per frame: {ex['mean_abs_delta_exact']:.5f} (turning sun), "
              f"{exm['mean_abs_delta_exact']:.5f} (moving hair; it is not zero because the receivers move over the "
              "texel grid too and the bilinear lookup and the prefilter are not shift-invariant below a texel)."]
    if DEFAULT in sun and "dom" in sun and "uniform-8" in sun:
        ok = all(d[DEFAULT]["delta_error"] <= min(d["dom"]["delta_error"], d["uniform-8"]["delta_error"])
                 for d in (sun, move) if DEFAULT in d)
        L += ["", f"Done-when check: `{DEFAULT}`'s ΔV error is {'no worse' if ok else '**worse**'} than both `dom`'s "
              "and `uniform-8`'s in " + ("both sequences." if ok else "at least one sequence (see the table).")]
    L.append("")

    # ---- Cycles ---------------------------------------------------------------------------------------------
    L += cycles_doc(cyc)

    # ---- images ---------------------------------------------------------------------------------------------
    if imgs:
        rows, errs = imgs
        L += ["## Renders of the Sintel example", "",
              "`hairshadow render examples/sintel.json --method M` (key sun and rim point light, maps at 1024², "
              "the scene's strand radius 0.15 mm and opacity 0.8), and |V − V_exact| of the HairVisibility AOV as a "
              "heat map (black 0, red, yellow, white ≥ 0.1; dark blue where HairAlpha ≤ 0.05: no hair, or the head). "
              "Frame times are in [RESULTS.md](RESULTS.md) (\"Frames\"), measured there on a quiet machine; "
              "this study runs beside other work.", "",
              "| method | mean \\|V − V_exact\\| over hair pixels | 99th percentile |",
              "|---|---|---|"]
        for m, _, _ in rows:
            e = errs.get(m)
            L.append(f"| `{m}` | {fmt(e[0]) if e else '–'} | {fmt(e[1], 3) if e else '–'} |")
        L.append("")
        for m, _, _ in rows:
            L.append(f"![Sintel rendered with {m}](quality_sintel_{m}.png)")
            L.append("")
            if m in errs:
                L.append(f"![|V − V_exact| of {m}](quality_sintel_{m}_error.png)")
                L.append("")
        L += [CREDIT, ""]

    if st.full_run:
        L += ["## Section times (the run from an empty cache)", "", "| section | s |", "|---|---|"]
        L += [f"| {n} | {s:.0f} |" for n, s in st.full_run["sections"]]
        L += [f"| **total** | **{st.full_run['seconds']:.0f}** |", ""]
    with open(os.path.join(st.docs, "QUALITY.md"), "w") as f:
        f.write("\n".join(L) + "\n")


def ratio_range(tables, keys, num, den, field="mae", split=False):
    """min and max over `keys` (light, res) of num's error over den's, or None."""
    r = []
    for lid, res in keys:
        t = tables.get((split, lid, res), {})
        a, b = t.get(num, {}).get(field), t.get(den, {}).get(field)
        if a is not None and b:
            r.append(a / b)
    return (min(r), max(r)) if r else None


def main_summary(tables, main_res, labels):
    keys = [(lid, res) for res in main_res for lid, _, _ in LIGHTS]
    out = ["Reading the tables (ratios of errors over the six columns, midpoints unless stated):", ""]
    def say(text, rng):
        if rng:
            out.append(f"- {text}: {rng[0]:.2f}–{rng[1]:.2f}×.")
    for label in labels:
        if label not in ("uniform-8", "depth"):
            say(f"`{label}` against uniform-8 (the paper's comparison)", ratio_range(tables, keys, label, "uniform-8"))
    say("`dc` against OSM-256", ratio_range(tables, keys, "dc", "osm-256"))
    if DEFAULT in labels:
        say(f"`{DEFAULT}` against OSM-256", ratio_range(tables, keys, DEFAULT, "osm-256"))
        say(f"`{DEFAULT}` against OSM-256, left-out receivers",
            ratio_range(tables, keys, DEFAULT, "osm-256", "mae_left_out", True))
    for label in ("dc", DEFAULT, "uniform-8", "osm-256"):
        r = []
        for lid, res in keys:
            t = tables.get((True, lid, res), {}).get(label, {})
            if t.get("mae_kept"):
                r.append(t["mae_left_out"] / t["mae_kept"])
        if r:
            out.append(f"- `{label}`: error on left-out receivers over kept receivers of the same split maps: "
                       f"{min(r):.2f}–{max(r):.2f}× (below 1: part of the error on kept strands is their own strand "
                       "smeared in front of them).")
    out.append("")
    return out


def pareto(points):
    front = []
    for p in sorted(points, key=lambda p: (p[1], p[2])):
        if not front or p[2] < front[-1][2]:
            front.append(p)
    return front


def verdict(tables, main_res):
    out = [f"### `{DEFAULT}` against the targets (midpoints)", ""]
    bad_half, bad_osm = [], []
    for res in main_res:
        for lid, _, _ in LIGHTS:
            t = tables.get((False, lid, res), {})
            d, u, o = (t.get(k, {}).get("mae") for k in (DEFAULT, "uniform-8", "osm-256"))
            if d is None:
                continue
            if u is not None and d > 0.5 * u:
                bad_half.append(f"{lid} {res}² ({d:.4f} against 0.5 × {u:.4f} = {0.5 * u:.4f})")
            if o is not None and d > o:
                bad_osm.append(f"{lid} {res}² ({d:.4f} against {o:.4f})")
    row = tables.get((False, "L1", main_res[-1]), {}).get(DEFAULT, {})
    out.append(f"- Storage {row.get('bytes_per_texel', 0):.0f} B per texel (target ≤ 64), {row.get('passes')} geometry "
               "passes (target ≤ 3).")
    out.append("- ≤ 0.5 × uniform-8: " + ("every case." if not bad_half else "**not** in " + "; ".join(bad_half) + "."))
    out.append("- ≤ OSM-256: " + ("every case." if not bad_osm else "not in " + "; ".join(bad_osm) + "."))
    out.append("")
    return out


def cycles_doc(cyc):
    if not cyc:
        return ["## Against Cycles", "", "Not run (see the notes above).", ""]
    L = ["## Against Cycles", "",
         f"A groom built by the script (`cycles_groom`: {cyc['strands']:,} wavy strands of 24 points along x, radius "
         f"{cyc['radius'] * 1000:.1f} mm, opacity {cyc['opacity']}, in a slab 0.15–0.35 m high, their density rising "
         "across y so that light passing the whole slab meets optical depths from 0 to about 3) is written as a "
         "cyHair file; `scripts/quality/cycles_scene.py` reads the same file into Blender 3.4 as a Curves object. "
         f"A diffuse plane z = {cyc['plane'][0]} + {cyc['plane'][1]} x cuts through the slab (below all the hair "
         "at the left edge, above it at the right), so its points see every depth inside the hair. Cycles renders "
         f"it from an orthographic camera straight above ({cyc['res']}², {cyc['samples']} samples per pixel, box "
         "filter 1 px, a sun straight down with angle 0, no bounces). The hair is invisible to every ray but shadow "
         f"rays; its material is a Transparent BSDF mixed with a black diffuse at factor {cyc['opacity']}, so each "
         f"shadow-ray crossing passes 1 − {cyc['opacity']}: the strand model of our fragments (a = opacity × "
         "coverage, b = −ln(1 − a)). Curves are drawn as ribbons (one crossing per strand, like our screen-aligned "
         "ribbons; the 'thick' round shape would cross two surfaces), and transparent bounces are raised to 1024 "
         "(Cycles' default of 8 makes every deeper shadow ray opaque). Cycles' transmittance per pixel is the "
         "shadowed render over the same render without the hair. Ours is `eval --receivers` at the pixel centres on "
         "the plane (sun straight down, kernel σ 0.75 texel, receiver bias 0.002), with maps of three resolutions. "
         f"Cycles took {cyc['cycles_s']:.0f} s for both renders (0 when cached).", "",
         "![Cycles transmittance](quality_cycles_cycles.png) ![our exact](quality_cycles_exact.png) "
         "![difference, ours − Cycles: red ours brighter, blue ours darker](quality_cycles_difference.png)", "",
         "Left to right: Cycles' T, our `exact` V at the same points (map texel ≈ pixel), the difference "
         "(red: ours brighter, blue: ours darker, ±0.2 full scale).", "",
         "| map | method | texel mm | MAE | MAE, T < 0.8 | bias (ours − Cycles) | bias, T < 0.8 | MAE 4×4 | "
         "MAE 4×4, T < 0.8 | τ ratio per pixel, T < 0.8 | τ ratio 4×4, T < 0.8 |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for sres, rows in cyc["maps"].items():
        for name, r in rows.items():
            if name.startswith("_"):
                continue
            L.append(f"| {sres}² | `{name}` | {rows['_texel_mm']:.2f} | {r['mae']:.4f} | {r['mae_dark']:.4f} | "
                     f"{r['bias']:+.4f} | {r['bias_dark']:+.4f} | {r['mae_4x4']:.4f} | {r['mae_dark_4x4']:.4f} | "
                     f"{r['tau_ratio_dark']:.3f} | {r['tau_ratio_dark_4x4']:.3f} |")
    maps = list(cyc["maps"])
    ex = {sres: cyc["maps"][sres]["exact"] for sres in maps}
    first = ex[maps[0]]
    L += ["", f"{first['dark_fraction'] * 100:.0f} % of the plane has Cycles T < 0.8. τ ratio = mean optical depth "
          "−ln V of ours over Cycles' where Cycles' T < 0.8: per pixel, and over 4×4-pixel blocks whose T is averaged "
          "first. Per-pixel MAE includes Cycles' Monte Carlo noise (one shadow ray per sample).", "",
          "![optical depth ratio by Cycles' T](quality_cycles_tau_ratio.svg)", "",
          "### Where the differences come from", "",
          f"- **Blur, not a coverage deficit.** Per pixel, our `exact` has {100 * (1 - ex[maps[0]]['tau_ratio_dark']):.0f} % "
          f"less optical depth than Cycles where T < 0.8 with the coarsest map ({cyc['maps'][maps[0]]['_texel_mm']:.1f} mm "
          f"texels), {100 * (1 - ex[maps[-1]]['tau_ratio_dark']):.0f} % with the finest "
          f"({cyc['maps'][maps[-1]]['_texel_mm']:.1f} mm). Over 4×4 blocks the ratio is "
          f"{ex[maps[0]]['tau_ratio_dark_4x4']:.3f} and {ex[maps[-1]]['tau_ratio_dark_4x4']:.3f}"
          + (f", and in the darkest blocks (Cycles' T < 0.2) {ex[maps[0]]['tau_bins'][0][1]:.3f} and "
             f"{ex[maps[-1]]['tau_bins'][0][1]:.3f}" if ex[maps[0]]["tau_bins"] and ex[maps[0]]["tau_bins"][0][0] < 0.2
             and ex[maps[-1]]["tau_bins"] and ex[maps[-1]]["tau_bins"][0][0] < 0.2 else "") + ". "
          "The prefilter (σ = 0.75 texel) and the bilinear lookup average transmittance over about two texels, and "
          "−ln of an average is less than the average of −ln (Jensen): behind a strand, where Cycles' pixel is dark, "
          "our V mixes in the gaps beside it. The coarser the map against the strand spacing, the larger the "
          "per-pixel shortfall; averaged over blocks it nearly vanishes, except where the blur (σ = 0.75 texel plus "
          "the bilinear lookup) still reaches past a block, in the darkest blocks of the coarsest map. This "
          "is the likely source of the 5–10 % shortfall in the darkest regions noted in issue 13: it comes from "
          "comparing a filtered map with a sharp render pixel by pixel, not from missing coverage.",
          "- **Coverage model.** A fragment's opacity is strand opacity α × the ribbon's prefiltered coverage w of "
          "the texel, and b = −ln(1 − αw): for one strand over a texel that is exactly the texel's mean "
          "transmittance 1 − αw. For several strands the model multiplies the means, which is the mean of the "
          "products when the strands' positions are independent. Strands lying exactly on top of each other would "
          "be darker in our model ((1 − αw)² against the true 1 − w + w(1 − α)²), strands side by side lighter; a "
          "groom has both, and the block-level ratios per T bin (the plot) stay within a few per cent of 1, the "
          "largest near T = 1 where τ is small and a small absolute difference is a large ratio.",
          "- **Filter truncation** at 3σ drops 0.27 % of a thin strand's coverage (docs/DESIGN.md): a 0.3 % shortfall "
          "of optical depth, below what this comparison resolves.",
          "- **Cycles' own limits** that would bias it and are set here: the curve shape (the default 'thick' "
          "round curves are crossed twice by a shadow ray: each strand's transmittance squared), and the transparent "
          "bounce limit (the default 8 makes a shadow ray opaque after 8 crossings: far too dark behind dense hair).",
          ""]
    return L


if __name__ == "__main__":
    sys.exit(main())
