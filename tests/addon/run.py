#!/usr/bin/env python3
"""Runs the add-on tests with throwaway Blender user folders (the real ~/.config/blender is never
read or written):

    python3 tests/addon/run.py --library build/libhairshadow.so [--blender blender] [--core-only |
        --blender-only] [-- ARGS FOR run_blender_tests.py]

First the bpy-free core tests under this Python (run_core_tests.py), then the Blender suite:
`blender -b --factory-startup --python-exit-code 1 --python run_blender_tests.py`. Each prints
"N passed, M failed"; the exit status is non-zero if either failed.
"""
import argparse
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def core_python():
    """This Python if it has NumPy, else Debian's (the one Blender uses, with python3-numpy)."""
    if importlib.util.find_spec("numpy") is not None:
        return sys.executable
    return "/usr/bin/python3" if Path("/usr/bin/python3").exists() else sys.executable


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--library", default=os.environ.get("HAIRSHADOW_LIBRARY"), help="libhairshadow.so")
    p.add_argument("--blender", default=shutil.which("blender") or "blender")
    p.add_argument("--core-only", action="store_true")
    p.add_argument("--blender-only", action="store_true")
    args, rest = p.parse_known_args()
    rest = [a for a in rest if a != "--"]
    if not args.library:
        p.error("--library (or $HAIRSHADOW_LIBRARY) is required")
    library = str(Path(args.library).resolve())
    status = 0
    if not args.blender_only:
        status |= subprocess.call([core_python(), str(HERE / "run_core_tests.py"), "--library", library])
    if not args.core_only:
        root = Path(tempfile.mkdtemp(prefix="hairshadow-tests-"))
        try:
            env = dict(os.environ, HAIRSHADOW_LIBRARY=library, BLENDER_USER_CONFIG=str(root / "config"),
                       BLENDER_USER_SCRIPTS=str(root / "scripts"))
            # Debian's Blender finds its Python home through `python3` on PATH; keep the system one first.
            env["PATH"] = "/usr/bin:" + env.get("PATH", "")
            cmd = [args.blender, "-b", "--factory-startup", "--python-exit-code", "1",
                   "--python", str(HERE / "run_blender_tests.py"), "--", "--library", library, *rest]
            status |= subprocess.call(cmd, env=env)
        finally:
            shutil.rmtree(root, ignore_errors=True)
    sys.exit(1 if status else 0)


if __name__ == "__main__":
    main()
