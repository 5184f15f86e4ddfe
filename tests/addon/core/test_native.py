"""native.py against the library: every header function bound, struct sizes, errors as HSError,
handles that refuse reuse, a clear message for a missing library."""
import ctypes
import os
import re
import unittest
from pathlib import Path

import numpy as np

from hair_shadow import native

HEADER = Path(__file__).resolve().parents[3] / "native" / "include" / "hairshadow.h"


class BindingTest(unittest.TestCase):
    def setUp(self):
        self.lib = native.load()

    def test_every_header_function_is_declared(self):
        if not HEADER.is_file():
            self.skipTest(f"{HEADER} not found (running outside the repository)")
        declared = set(re.findall(r"HS_API\s+[\w\s\*]+?\b(hs\w+)\s*\(", HEADER.read_text()))
        self.assertTrue(declared)
        self.assertEqual(declared, set(native.SIGNATURES))
        for name in declared:
            fn = getattr(self.lib, name)
            self.assertIsNotNone(fn.restype, name)
            self.assertIsNotNone(fn.argtypes, name)

    def test_struct_sizes_match_the_library(self):
        for kind, struct in native.STRUCTS.items():
            self.assertEqual(self.lib.hsGetStructSize(kind), ctypes.sizeof(struct), struct.__name__)
        self.assertEqual(self.lib.hsGetStructSize(99), 0)

    def test_version(self):
        self.assertEqual(self.lib.version[:2], native.BINDING_VERSION)
        self.assertTrue(self.lib.version_string().startswith("0.1"))

    def test_errors_carry_status_and_message(self):
        with native.Context("cpu") as ctx:
            with self.assertRaises(native.HSError) as caught:
                ctx.set_int("shadow_resolution", 1)
            self.assertEqual(caught.exception.status, native.Status.INVALID_ARGUMENT)
            self.assertIn("shadow_resolution", str(caught.exception))
            with self.assertRaises(native.HSError) as caught:
                ctx.set_float("no_such_parameter", 1.0)
            self.assertIn("unknown parameter", str(caught.exception))
            self.assertEqual(ctx.get_int("shadow_resolution"), 1024)  # unchanged by the refusal

    def test_parameters_round_trip(self):
        with native.Context("auto") as ctx:
            self.assertEqual(ctx.backend(), "cpu")
            ctx.set_int("clusters", 6)
            ctx.set_float("kernel_width", 1.5)
            self.assertEqual(ctx.get_int("clusters"), 6)
            self.assertAlmostEqual(ctx.get_float("kernel_width"), 1.5)

    def test_vulkan_is_available_or_unsupported_cleanly(self):
        try:
            ctx = native.Context("vulkan")
        except native.HSError as e:
            self.assertEqual(e.status, native.Status.UNSUPPORTED)
            self.assertIn("Vulkan", str(e))
            self.assertEqual(native.backend_available("vulkan"), (False, str(e)))
            return
        with ctx:
            self.assertEqual(ctx.backend(), "vulkan")
        self.assertEqual(native.backend_available("vulkan"), (True, ""))

    def test_released_handles_are_refused(self):
        ctx = native.Context("cpu")
        ctx.release()
        ctx.release()  # idempotent on the Python side
        with self.assertRaises(native.HSError):
            ctx.set_int("clusters", 2)
        # The library itself refuses a stale pointer rather than crashing.
        stale = native.Context("cpu")
        handle = stale.handle
        stale.release()
        self.assertEqual(self.lib.hsContextRelease(handle), native.Status.INVALID_ARGUMENT)

    def test_visibility_through_a_curtain(self):
        strands, per = 100, 20
        x = np.repeat(np.linspace(-0.5, 0.5, strands, dtype=np.float32), per)
        z = np.tile(np.linspace(0.0, 1.0, per, dtype=np.float32), strands)
        points = np.ascontiguousarray(np.stack([x, np.zeros_like(x), z], axis=1))
        offsets = np.arange(0, strands * per + 1, per, dtype=np.uint32)
        with native.Context("cpu") as ctx:
            ctx.set_int("shadow_resolution", 256)
            ctx.add_hair(points, offsets, default_radius=0.002, default_opacity=0.9)
            ctx.add_light(native.LightType.SUN, direction=(0.0, 1.0, 0.0))
            with ctx.build_visibility(0, "dc") as vis:
                v = vis.evaluate([[0.003, -0.1, 0.5], [0.003, 0.1, 0.5]])
                stats = vis.stats()
        self.assertEqual(v[0], 1.0)
        self.assertLess(v[1], 0.9)
        self.assertEqual(stats["method"], "dc")
        self.assertEqual(stats["geometry_passes"], 4)

    def test_buffers_check_dtype_and_shape(self):
        with self.assertRaises(TypeError):
            native.as_buffer(np.zeros((4, 3), np.float64), native.Format.FLOAT3)
        with self.assertRaises(ValueError):
            native.as_buffer(np.zeros((4, 2), np.float32), native.Format.FLOAT3)
        strided = np.zeros((4, 4), np.float32)[:, :3]  # rows of 16 bytes, 12 used
        buf = native.as_buffer(strided, native.Format.FLOAT3)
        self.assertEqual((buf.stride, buf.count), (16, 4))

    def test_matrix16_is_column_major(self):
        m = np.arange(16, dtype=np.float32).reshape(4, 4)  # row-major, translation in column 3
        cols = list(native.matrix16(m))
        self.assertEqual(cols[12:15], [3.0, 7.0, 11.0])  # the translation lands in the last column
        self.assertEqual(list(native.matrix16(None)), [0.0] * 16)


class MissingLibraryTest(unittest.TestCase):
    def test_missing_library_message(self):
        with self.assertRaises(native.NativeLibraryError) as caught:
            native.Library("/nonexistent/dir/libhairshadow.so")
        message = str(caught.exception)
        self.assertIn("was not found", message)
        self.assertIn("/nonexistent/dir/libhairshadow.so", message)
        self.assertIn(native.LIBRARY_ENV, message)

    def test_not_a_library(self):
        with self.assertRaises(native.NativeLibraryError) as caught:
            native.Library(__file__)
        self.assertIn("cannot load", str(caught.exception))

    def test_bundled_path_is_inside_the_addon(self):
        path = Path(native.bundled_library_path())
        self.assertEqual(path.parent.name, "lib")
        self.assertEqual(path.parent.parent.name, "hair_shadow")

    def test_environment_wins(self):
        saved = os.environ.get(native.LIBRARY_ENV)
        try:
            os.environ[native.LIBRARY_ENV] = "/x/libhairshadow.so"
            self.assertEqual(native.library_path(), "/x/libhairshadow.so")
            os.environ[native.LIBRARY_ENV] = ""
            self.assertEqual(native.library_path(), native.bundled_library_path())
        finally:
            if saved is None:
                os.environ.pop(native.LIBRARY_ENV, None)
            else:
                os.environ[native.LIBRARY_ENV] = saved
