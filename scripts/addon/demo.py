#!/usr/bin/env python3
"""The add-on demo, end to end, with a built library:

    python3 scripts/addon/demo.py --library build/libhairshadow.so --out out/demo [--animation]

1. packages the add-on (package.py) into <out>/addon/
2. installs the legacy zip into a throwaway Blender user folder <out>/blender-user/ and enables it
   there (install.py): the real ~/.config/blender is not touched
3. builds the example scene (examples/blender/make_example_scene.py) into <out>/example.blend
4. batch-renders it with `-E HAIR_SHADOW`: <out>/render_0001.exr (multilayer: Combined, Depth,
   HairVisibility, HairAlpha) and <out>/render_0001.png; with --animation also the frame range
   as EXRs (the hair is re-exported every frame)

Exits non-zero if any step fails. --quick builds a lighter groom for a fast check.
"""
import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


def run(cmd, env=None, quiet_frames=True):
    print("demo:", " ".join(str(c) for c in cmd), flush=True)
    started = time.perf_counter()
    result = subprocess.run([str(c) for c in cmd], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    for line in result.stdout.splitlines():
        if not (quiet_frames and line.startswith("Fra:")):
            print("   ", line)
    if result.returncode != 0:
        raise SystemExit(f"demo: failed ({result.returncode}) after {time.perf_counter() - started:.1f} s")
    return result.stdout


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--library", required=True)
    p.add_argument("--out", default=str(REPO / "out" / "demo"))
    p.add_argument("--blender", default=shutil.which("blender") or "blender")
    p.add_argument("--animation", action="store_true", help="also render the scene's frame range")
    p.add_argument("--quick", action="store_true", help="a lighter groom and a smaller image")
    args = p.parse_args()
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    python = sys.executable
    user = out / "blender-user"
    shutil.rmtree(user, ignore_errors=True)
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(user / "scripts"), BLENDER_USER_CONFIG=str(user / "config"))
    env.pop("HAIRSHADOW_LIBRARY", None)  # the installed package must find its own library
    env["PATH"] = "/usr/bin:" + env.get("PATH", "")  # Debian's Blender: system python3 first

    run([python, HERE / "package.py", "--library", args.library, "--output", out / "addon"])
    legacy = next((out / "addon").glob("hair_shadow-*-addon.zip"))
    run([python, HERE / "install.py", "--zip", legacy, "--user-scripts", user / "scripts",
         "--user-config", user / "config", "--enable", "--blender", args.blender])
    scene_args = ["--parents", "150", "--children", "20", "--size", "320", "240"] if args.quick else []
    blend = out / "example.blend"
    run([args.blender, "-b", "--python-exit-code", "1", "--python",
         REPO / "examples" / "blender" / "make_example_scene.py", "--", "--output", blend, *scene_args], env=env)
    for fmt, frames in (("OPEN_EXR_MULTILAYER", ["-f", "1"]), ("PNG", ["-f", "1"])):
        text = run([args.blender, "-b", blend, "-E", "HAIR_SHADOW", "-o", out / "render_####", "-F", fmt, *frames],
                   env=env)
        if "Hair Shadow: frame 1:" not in text:
            raise SystemExit("demo: the render did not run through Hair Shadow")
    if args.animation:
        run([args.blender, "-b", blend, "-E", "HAIR_SHADOW", "-o", out / "anim_####", "-F", "OPEN_EXR_MULTILAYER",
             "-a"], env=env)
    print(f"demo: wrote {out / 'render_0001.exr'} and {out / 'render_0001.png'}")


if __name__ == "__main__":
    main()
