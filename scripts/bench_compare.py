#!/usr/bin/env python3
"""Compares two `hairshadow` binaries' build times on the Sintel groom, measured in one run: the
two alternate, method by method, `--rounds` times, and each method's median over every round's
median is reported with the ratio new / base. Prints a Markdown table. Standard library only.

    python3 scripts/bench_compare.py BASE_CLI NEW_CLI [--backend cpu|vulkan] [--shadow-res 1024]
        [--methods dc,dom,depth] [--rounds 3] [--repeats 3] [--sintel ../shared/data/sintel]

Used for docs/RESULTS.md's "Restructuring" table (the binary before and after it).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys


def bench(cli, args):
    out = subprocess.run([cli, "bench"] + args + ["--json"], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--shadow-res", type=int, default=1024)
    ap.add_argument("--methods", default="dc,dc-fused,exact,uniform,osm,dom,depth")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sintel", default=os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "sintel"))
    a = ap.parse_args()
    hair = os.path.join(a.sintel, "sintel_hair.tfx")
    if not os.path.isfile(hair):
        sys.exit(f"bench_compare: no Sintel groom at {hair}")
    common = ["--hair", hair, "--up", "y", "--shadow-res", str(a.shadow_res), "--backend", a.backend,
              "--repeats", str(a.repeats), "--warmup", "1"]
    methods = a.methods.split(",")
    medians = {m: {"base": [], "new": []} for m in methods}
    for _ in range(a.rounds):
        for m in methods:
            for which, cli in (("base", a.base), ("new", a.new)):
                medians[m][which].append(bench(cli, common + ["--methods", m])[m]["median_ms"])
    print(f"| method | before (ms) | after (ms) | after / before |")
    print(f"|---|---:|---:|---:|")
    for m in methods:
        b = statistics.median(medians[m]["base"])
        n = statistics.median(medians[m]["new"])
        print(f"| `{m}` | {b:.0f} | {n:.0f} | {n / b:.2f} |")
    print(f"\n{a.backend} backend, Sintel at {a.shadow_res}^2, {a.rounds} rounds of {a.repeats} builds each "
          f"(+1 warm-up), the binaries alternating per method; medians.")


if __name__ == "__main__":
    main()
