"""The add-on's test runner inside Blender:

    blender -b --factory-startup --python-exit-code 1 --python tests/addon/run_blender_tests.py -- \
        [--library PATH] [-k SUBSTRING] [MODULE ...]

Enables the add-on from addon/ (failing at once if its native library does not load), runs the
unittest modules in tests/addon/blender/ (test_*.py, or the ones named), prints one line per test
and closes with exactly "N passed, M failed" (skips are reported on the line before). Exits 1 on
any failure or error. tests/addon/run.py wraps this with throwaway user folders.
"""
import argparse
import importlib
import os
import sys
import time
import traceback
import unittest
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="run_blender_tests.py")
    p.add_argument("--library", help="libhairshadow.so (default: $HAIRSHADOW_LIBRARY)")
    p.add_argument("-k", dest="pattern", help="run only tests whose id contains this")
    p.add_argument("modules", nargs="*", help="test modules in tests/addon/blender (default: all)")
    return p.parse_args(argv)


class Result(unittest.TextTestResult):
    """Prints one line per test with its time."""

    def startTest(self, test):
        self._started = time.perf_counter()
        super().startTest(test)

    def _line(self, test, status):
        print(f"{status:5s} {test.id()} ({time.perf_counter() - self._started:.2f} s)", flush=True)

    def addSuccess(self, test):
        super().addSuccess(test)
        self._line(test, "ok")

    def addFailure(self, test, err):
        super().addFailure(test, err)
        self._line(test, "FAIL")

    def addError(self, test, err):
        super().addError(test, err)
        self._line(test, "ERROR")

    def addSkip(self, test, reason):
        super().addSkip(test, reason)
        self._line(test, "skip")
        print(f"      {reason}")


def iter_tests(suite):
    for item in suite:
        if isinstance(item, unittest.TestSuite):
            yield from iter_tests(item)
        else:
            yield item


def main():
    args = parse_args()
    if args.library:
        os.environ["HAIRSHADOW_LIBRARY"] = os.path.abspath(args.library)
    sys.path.insert(0, str(REPO / "addon"))
    sys.path.insert(0, str(HERE / "blender"))
    sys.path.insert(0, str(HERE))

    import addon_utils
    errors = []
    module = addon_utils.enable("hair_shadow", default_set=True, handle_error=lambda e: errors.append(e))
    if module is None:
        print("FATAL the add-on did not enable:", *(str(e) for e in errors))
        print("0 passed, 1 failed")
        sys.exit(1)

    names = args.modules or sorted(p.stem for p in (HERE / "blender").glob("test_*.py"))
    loader = unittest.TestLoader()
    suite = unittest.TestSuite()
    load_failures = 0
    for name in names:
        try:
            suite.addTests(loader.loadTestsFromModule(importlib.import_module(name)))
        except Exception:
            traceback.print_exc()
            print(f"ERROR cannot import {name}")
            load_failures += 1
    tests = [t for t in iter_tests(suite) if not args.pattern or args.pattern in t.id()]

    started = time.perf_counter()
    runner = unittest.TextTestRunner(stream=open(os.devnull, "w"), resultclass=Result, verbosity=0)
    result = runner.run(unittest.TestSuite(tests))
    for test, text in result.failures + result.errors:
        print(f"\n==== {test.id()}\n{text}")
    failed = len(result.failures) + len(result.errors) + load_failures
    passed = result.testsRun - len(result.failures) - len(result.errors) - len(result.skipped)
    print(f"\n{len(result.skipped)} skipped, {time.perf_counter() - started:.1f} s")
    print(f"{passed} passed, {failed} failed", flush=True)
    sys.exit(1 if failed else 0)


main()
