#!/usr/bin/env python3
"""Tests of the add-on's bpy-free core (native.py and core/) under plain Python with NumPy:

    /usr/bin/python3 tests/addon/run_core_tests.py --library build/libhairshadow.so [-k SUBSTRING]

Closes with exactly "N passed, M failed"; exits 1 on any failure.
"""
import argparse
import os
import sys
import time
import unittest
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--library", default=os.environ.get("HAIRSHADOW_LIBRARY"))
    p.add_argument("-k", dest="pattern")
    args = p.parse_args()
    if args.library:
        os.environ["HAIRSHADOW_LIBRARY"] = str(Path(args.library).resolve())
    sys.path.insert(0, str(HERE.parents[1] / "addon"))
    sys.path.insert(0, str(HERE))
    suite = unittest.TestLoader().discover(str(HERE / "core"), pattern="test_*.py", top_level_dir=str(HERE / "core"))

    def flatten(s):
        for t in s:
            yield from flatten(t) if isinstance(t, unittest.TestSuite) else [t]
    tests = [t for t in flatten(suite) if not args.pattern or args.pattern in t.id()]
    started = time.perf_counter()
    result = unittest.TextTestRunner(verbosity=2, stream=sys.stdout).run(unittest.TestSuite(tests))
    failed = len(result.failures) + len(result.errors)
    passed = result.testsRun - failed - len(result.skipped)
    print(f"{len(result.skipped)} skipped, {time.perf_counter() - started:.1f} s")
    print(f"{passed} passed, {failed} failed", flush=True)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
