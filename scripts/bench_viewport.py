#!/usr/bin/env python3
"""Viewport benchmark in Blender's real UI under Xvfb (figures for docs/RESULTS.md, "Viewport"):

    python3 scripts/bench_viewport.py --library build/libhairshadow.so [--out out/bench_viewport]

A 1280x747 window (the maximised 3D view's region is then 1280x720), the Sintel head with a groom
of the Sintel groom's size; see scripts/bench/viewport_ui_bench.py for what is measured. Needs
../shared/data/sintel. Not a test: nothing is asserted.
"""
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main():
    args = sys.argv[1:]
    if not (REPO.parent / "shared" / "data" / "sintel" / "sintel_head.obj").exists():
        print("bench_viewport: ../shared/data/sintel not found")
        return 1
    if "--out" not in args:
        args += ["--out", str(REPO / "out" / "bench_viewport")]
    cmd = [sys.executable, str(REPO / "tests" / "addon" / "ui" / "run_ui_tests.py"), "--size", "1280x747",
           "--timeout", "900", "--script", str(REPO / "scripts" / "bench" / "viewport_ui_bench.py"), *args]
    return subprocess.call(cmd)


if __name__ == "__main__":
    sys.exit(main())
