#!/usr/bin/env python3
"""The eval options behind scripts/quality_study.py, on small synthetic hair with known answers:
--variant, --dump-v, --dump-texel, --split-receivers, --receivers, --hair-offset and --view-fit-span.

    test_eval_study.py path/to/hairshadow
"""
import json
import os
import struct
import subprocess
import sys
import tempfile

import numpy as np

CLI = sys.argv[1]
TMP = tempfile.mkdtemp(prefix="hs_eval_study_")
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def write_hair(path, strands, thickness=0.004, transparency=0.5):
    """cyHair: every strand the same number of points (the header's default segment count)."""
    pts = np.asarray(strands, np.float32)
    n, m = pts.shape[:2]
    header = b"HAIR" + struct.pack("<4I5f", n, n * m, 2, m - 1, thickness, transparency, 1, 1, 1) + b"\0" * 88
    with open(path, "wb") as f:
        f.write(header + pts.tobytes())


def eval_json(*args):
    r = subprocess.run([CLI, "eval", *args, "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"eval {' '.join(args)}: {r.stderr}")
    return json.loads(r.stdout)


def expect_error(what, needle, *args):
    r = subprocess.run([CLI, "eval", *args], capture_output=True, text=True)
    check(r.returncode == 2 and needle in r.stderr, f"{what}: status {r.returncode}, '{needle}' in {r.stderr.strip()!r}")


# Three layers of 12 parallel strands along x (z-up), 0.05 apart, 20 points each: a light from above
# sees every strand, layers at z = 0.2, 0.25, 0.3.
rng = np.random.default_rng(7)
layers = []
for z in (0.2, 0.25, 0.3):
    for k in range(12):
        y = -0.3 + 0.05 * k + 0.01 * rng.standard_normal()
        xs = np.linspace(-0.4, 0.4, 20)
        layers.append(np.stack([xs, np.full(20, y), np.full(20, z) + 0.002 * rng.standard_normal(20)], 1))
hair = os.path.join(TMP, "sheets.hair")
write_hair(hair, layers)
base = ["--hair", hair, "--up", "z", "--light-dir", "0.1,0.05,-1", "--shadow-res", "64"]

# --variant: the same numbers as --methods with --set, keyed by the label; several share one exact.
a = eval_json(*base, "--methods", "osm", "--set", "osm_slices=16")
b = eval_json(*base, "--variant", "osm-16=osm:osm_slices=16", "--variant", "u4=uniform:uniform_bins=4")
check(set(b) - {"_receivers", "_view"} == {"osm-16", "u4"}, "--variant alone runs only the variants")
check(a["osm"]["mae"] == b["osm-16"]["mae"] and a["osm"]["bytes_per_texel"] == b["osm-16"]["bytes_per_texel"] == 64,
      "--variant osm:osm_slices=16 equals --methods osm --set osm_slices=16")
c = eval_json(*base, "--methods", "dc", "--variant", "dc8=dc:clusters=8")
check(set(c) - {"_receivers", "_view"} == {"dc", "dc8"} and c["dc8"]["bytes_per_texel"] == 96,
      "--methods and --variant together; K = 8 stores 96 bytes")

# --dump-v: row 0 is exact, then each variant; the mean |row - exact| is the reported mae.
npy = os.path.join(TMP, "v.npy")
d = eval_json(*base, "--methods", "dc,uniform,exact", "--dump-v", npy)
v = np.load(npy)
check(v.shape == (4, 19 * 36) and v.dtype == np.float32, f"--dump-v shape {v.shape} (exact + 3 methods, 684 receivers)")
check(d["_dump_v_rows"] == ["exact", "dc", "uniform", "exact"], "--dump-v rows named in the JSON")
for i, m in enumerate(("dc", "uniform"), 1):
    mae = float(np.mean(np.abs(v[i].astype(np.float64) - v[0])))  # the CLI sums in double too: 1e-7 is rounding
    check(abs(mae - d[m]["mae"]) < 1e-7, f"{m}: mean |V - V_exact| of the dump {mae:.6f} = reported {d[m]['mae']:.6f}")
check(np.array_equal(v[3], v[0]), "exact's own row equals the reference row")

# --receivers: points above the hair (light side) are unshadowed in every method; points far
# below see every layer, the same optical depth in exact and dc (dc conserves the total).
pts = os.path.join(TMP, "pts.txt")
with open(pts, "w") as f:
    f.write("0 0 1.0\n0.1 0.05 0.9\n")        # above the hair
    f.write("0.0,-0.02,-0.5\n0.05 0.01 -0.5\n")  # below (commas work too)
npy2 = os.path.join(TMP, "r.npy")
eval_json(*base, "--methods", "dc,uniform,osm,dom,depth", "--receivers", pts, "--dump-v", npy2)
r = np.load(npy2)
check(np.all(r[:, :2] == 1.0), "receivers in front of the hair: V = 1 for every method")
# rtol 1e-4: the same b summed in another order in float (equal here, measured).
check(np.all(r[:3, 2:] < 0.9) and np.allclose(r[1, 2:], r[0, 2:], rtol=1e-4),
      f"receivers behind all the hair: dc {r[1, 2:]} = exact {r[0, 2:]} (total optical depth conserved)")

# --dump-texel: the exact fragments sum to the texel's total; past the last fragment every method
# that keeps each fragment's weight (dc, uniform) reaches that total.
tj = os.path.join(TMP, "t.json")
eval_json(*base, "--methods", "exact,dc,uniform", "--dump-texel", tj)
t = json.load(open(tj))
frags = np.array(t["fragments"])
total = frags[:, 1].sum()
check(len(frags) >= 3 and abs(total - frags[-1, 2]) < 1e-4 * total, f"{len(frags)} fragments, b sums to T_after {total:.4f}")
check(np.all(np.diff(frags[:, 0]) >= 0), "fragments sorted by depth")
for m in ("exact", "dc", "uniform"):  # 1e-4 relative: float sums of the same weights in another order
    T = np.array(t["methods"][m]["T"])
    check(T[0] == 0.0 and abs(T[-1] - total) < 1e-4 * total, f"{m}: T = 0 in front of the texel, {T[-1]:.4f} behind it")
check(len(t["methods"]["dc"]["texel_data"]) == 12, "dc's texel data: L, R, B for K = 4")

# --split-receivers with every odd strand a copy of the even one before it: the left-out
# receivers sit where the kept ones do, so both sets have the same error.
dup = os.path.join(TMP, "dup.hair")
write_hair(dup, [s for s in layers for _ in range(2)])
s = eval_json("--hair", dup, "--up", "z", "--light-dir", "0.1,0.05,-1", "--shadow-res", "64", "--methods", "dc,uniform",
              "--split-receivers")
check(s["_receivers"]["kept"] == s["_receivers"]["left_out"] == 36 * 19, "split: half the receivers each")
check(all(abs(s[m]["mae_kept"] - s[m]["mae_left_out"]) < 1e-9 for m in ("dc", "uniform")),
      "split: duplicated strands give equal kept and left-out errors")
full = eval_json(*base, "--methods", "dc")
check(abs(s["dc"]["mae"] - full["dc"]["mae"]) < 1e-6, "split maps of the duplicated hair are the maps of the original")

# --hair-offset: the view follows the hair, so a rigid move changes nothing; with --view-fit-span
# the view stays, and a move by exactly one texel (along the view's x axis) changes nothing
# either, while half a texel does.
o0 = os.path.join(TMP, "o0.npy")
o1 = os.path.join(TMP, "o1.npy")
eval_json(*base, "--methods", "dc", "--dump-v", o0)
eval_json(*base, "--methods", "dc", "--dump-v", o1, "--hair-offset", "0.123,-0.05,0.02")
# atol 2e-4: float rounding of the moved points and of the refitted view (1.3e-5 measured).
check(np.allclose(np.load(o0), np.load(o1), atol=2e-4), "a rigid move without --view-fit-span: same V (the view follows)")
# The light view's x axis (core/light_view.cpp): normalise(cross(f, helper)), the helper y for a
# light this close to vertical.
f = np.array([0.1, 0.05, -1.0]) / np.linalg.norm([0.1, 0.05, -1.0])
ex = np.cross(f, [0, 1.0, 0])
ex /= np.linalg.norm(ex)
span = ",".join(f"{c:.9f}" for c in ex * 0.5)  # the moves below stay on this path
view = eval_json(*base, "--methods", "depth", "--view-fit-span", span)["_view"]
texel = 1.0 / view["texels_per_unit"]
res = {}
for name, frac in (("zero", 0.0), ("one", 1.0), ("half", 0.5)):
    path = os.path.join(TMP, f"s_{name}.npy")
    off = ",".join(f"{c:.9f}" for c in ex * frac * texel)
    eval_json(*base, "--methods", "dc,exact", "--dump-v", path, "--hair-offset", off, "--view-fit-span", span)
    res[name] = np.load(path)
one = np.abs(res["one"] - res["zero"]).max()
half = np.abs(res["half"] - res["zero"]).max()
# One texel: the same fragments up to float rounding of the moved points (7.6e-4 measured; 2e-3 allows
# for other compilers); half a texel moves every strand across the texel grid (2.3e-2 measured).
check(one < 2e-3 and half > 10 * one, f"fixed view: |dV| after one texel {one:.2e}, after half a texel {half:.2e}")

# Bad input: clear errors.
expect_error("variant without a method", "LABEL=METHOD", *base, "--variant", "oops")
expect_error("variant with an unknown method", "unknown shadow method", *base, "--variant", "x=fancy")
expect_error("variant label twice", "used twice", *base, "--variant", "a=dc", "--variant", "a=uniform")
expect_error("variant changing the reference's settings", "shared with the exact", *base, "--variant",
             "a=dc:kernel_width=2")
expect_error("variant with an unknown parameter", "unknown parameter", *base, "--variant", "a=dc:nope=1")
expect_error("texel off the map", "--texel", *base, "--dump-texel", tj, "--texel", "64,0")
bad = os.path.join(TMP, "bad.txt")
with open(bad, "w") as fbad:
    fbad.write("0 0 1\n0 0\n")
expect_error("receivers not in triples", "triples", *base, "--receivers", bad)
expect_error("receivers file missing", "cannot open", *base, "--receivers", os.path.join(TMP, "none.txt"))
expect_error("split with receivers", "exclude", *base, "--receivers", pts, "--split-receivers")
expect_error("bad offset", "--hair-offset", *base, "--hair-offset", "1,2")

print(f"{'FAILED' if failures else 'passed'}: {len(failures)} failure(s)")
sys.exit(1 if failures else 0)
