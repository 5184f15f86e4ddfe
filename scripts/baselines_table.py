#!/usr/bin/env python3
"""The literature's baselines (occ, avsm, moments with 4 and 8 moments, fom) against dc and
uniform-8 on the Sintel groom: MAE of V at the segment midpoints against `exact`, three lights at
512^2 and 1024^2 (`hairshadow eval --json`), and build times at 1024^2 under L1
(`hairshadow bench --json`, median of --repeats builds, methods round-robin, and the ratio to a
depth map built in the same run). Prints a Markdown
table (docs/DESIGN.md's method list quotes it).

    scripts/baselines_table.py [--cli build/hairshadow] [--hair .../sintel_hair.tfx] [--repeats 5]
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
LIGHTS = (("L1", ["--light-dir", "0.4,0.3,-1"]), ("L2", ["--light-dir", "1,0,-0.2"]),
          ("L3", ["--light-pos", "0,-2,1.5"]))
RESOLUTIONS = (512, 1024)
# (row label, method, extra --set arguments)
ROWS = (("occ (256 bits, 6 slabs)", "occ", []), ("avsm (8 nodes)", "avsm", []),
        ("moments (4)", "moments", ["moment_pairs=2"]), ("moments (8)", "moments", []),
        ("fom (5 terms)", "fom", []), ("dc", "dc", []), ("uniform-8", "uniform", []))


def run(cli, args):
    out = subprocess.run([cli] + args + ["--json"], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", default=os.path.join(HERE, "..", "build", "hairshadow"))
    ap.add_argument("--hair", default=os.path.join(HERE, "..", "..", "shared", "data", "sintel", "sintel_hair.tfx"))
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    base = ["--hair", a.hair, "--up", "y"]
    mae, meta = {}, {}
    for res in RESOLUTIONS:
        for light, largs in LIGHTS:
            # One eval per moment count (the setting is global); the other rows share the first.
            groups = {}
            for label, method, sets in ROWS:
                groups.setdefault(tuple(sets), []).append((label, method))
            for sets, rows in groups.items():
                setargs = [x for s in sets for x in ("--set", s)]
                methods = ",".join(sorted({m for _, m in rows}))
                r = run(a.cli, ["eval"] + base + largs + ["--shadow-res", str(res), "--methods", methods] + setargs)
                for label, method in rows:
                    mae[(label, light, res)] = r[method]["mae"]
                    meta[label] = (r[method]["bytes_per_texel"], r[method]["passes"])
            print(f"measured {light} {res}", file=sys.stderr)
    build = {}
    groups = {}
    for label, method, sets in ROWS:
        groups.setdefault(tuple(sets), []).append((label, method))
    for sets, rows in groups.items():
        setargs = [x for s in sets for x in ("--set", s)]
        methods = ",".join(sorted({m for _, m in rows}))
        r = run(a.cli, ["bench"] + base + LIGHTS[0][1] + ["--shadow-res", "1024", "--methods", methods,
                                                          "--repeats", str(a.repeats)] + setargs)
        for label, method in rows:
            build[label] = (r[method]["median_ms"], r[method]["ratio_to_depth"])
    cols = [(l, r) for r in RESOLUTIONS for l, _ in LIGHTS]
    print("| method | B/texel | passes | build ms (L1 1024², median) | x depth | "
          + " | ".join(f"{l} {r}²" for l, r in cols) + " |")
    print("|---|---|---|---|---|" + "---|" * len(cols))
    for label, _, _ in ROWS:
        b, p = meta[label]
        ms, ratio = build[label]
        print(f"| {label} | {b:g} | {p} | {ms:.0f} | {ratio:.2f} | " + " | ".join(f"{mae[(label, l, r)]:.4f}" for l, r in cols) + " |")


if __name__ == "__main__":
    main()
