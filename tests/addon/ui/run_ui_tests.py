#!/usr/bin/env python3
"""Runs the viewport UI tests: builds the scene in background Blender, then opens it in Blender's
real UI under Xvfb with the add-on enabled (throwaway user folders, the add-on linked in):

    python3 tests/addon/ui/run_ui_tests.py --library build/libhairshadow.so [--out out/viewport_ui]

Prints the checks and "N passed, M failed"; exits non-zero on any failure, a crash or a timeout.
Skips (exit 0, saying so) only when Xvfb is not installed.
"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--library", default=os.environ.get("HAIRSHADOW_LIBRARY"), required=False)
    p.add_argument("--blender", default=shutil.which("blender") or "blender")
    p.add_argument("--out", default=str(REPO / "out" / "viewport_ui"))
    p.add_argument("--script", default=str(HERE / "test_viewport_ui.py"))
    p.add_argument("--timeout", type=float, default=480.0)
    p.add_argument("--size", default="1280x800")
    args, rest = p.parse_known_args()
    rest = [a for a in rest if a != "--"]
    if not args.library:
        p.error("--library (or $HAIRSHADOW_LIBRARY) is required")
    if not shutil.which("xvfb-run"):
        print("viewport UI tests: xvfb-run not found (scripts/install-deps.sh installs xvfb); skipped")
        return 0
    root = Path(tempfile.mkdtemp(prefix="hairshadow-ui-"))
    try:
        (root / "scripts" / "addons").mkdir(parents=True)
        (root / "config").mkdir()
        os.symlink(REPO / "addon" / "hair_shadow", root / "scripts" / "addons" / "hair_shadow")
        env = dict(os.environ, HAIRSHADOW_LIBRARY=str(Path(args.library).resolve()),
                   BLENDER_USER_SCRIPTS=str(root / "scripts"), BLENDER_USER_CONFIG=str(root / "config"))
        env["PATH"] = "/usr/bin:" + env.get("PATH", "")  # Debian's Blender finds its Python via PATH
        blend = root / "scene.blend"
        build = [args.blender, "-b", "--factory-startup", "--addons", "hair_shadow", "--python-exit-code", "1",
                 "--python", args.script, "--", "--build", str(blend), *rest]
        r = subprocess.run(build, env=env, timeout=120, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0 or not blend.exists():
            print(r.stdout)
            print("viewport UI tests: building the scene failed")
            return 1
        w, h = args.size.split("x")
        cmd = ["xvfb-run", "-a", "-s", f"-screen 0 {w}x{h}x24",
               args.blender, "--factory-startup", "--addons", "hair_shadow", "-noaudio", "-p", "0", "0", w, h,
               str(blend), "--python", args.script, "--", "--out", args.out, *rest]
        try:
            r = subprocess.run(cmd, env=env, timeout=args.timeout, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True)
        except subprocess.TimeoutExpired as e:
            out = e.stdout or b""
            print(out.decode(errors="replace") if isinstance(out, bytes) else out)
            print(f"viewport UI tests: timed out after {args.timeout} s")
            return 1
        # Blender's own chatter is long; keep what matters.
        for line in r.stdout.splitlines():
            if line.startswith(("ok  ", "FAIL", "Hair Shadow", "Traceback", "  File", "Error", "figure", "Thread",
                                "Current thread", "Fatal"))\
                    or " passed, " in line or "Error" in line:
                print(line)
        if r.returncode != 0:
            print(f"viewport UI tests: Blender exited with status {r.returncode}")
            tail = "\n".join(r.stdout.splitlines()[-30:])
            print(tail)
        return 1 if r.returncode != 0 else 0
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
