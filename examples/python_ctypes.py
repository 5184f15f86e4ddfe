#!/usr/bin/env python3
"""Drives the Hairshadow C API from Python with ctypes and NumPy, the way the Blender add-on does:
arrays are handed over by pointer, byte stride and count, with no copies on the Python side.

    python3 examples/python_ctypes.py path/to/libhairshadow.so

Builds a curtain of strands, lights it with a sun, builds the `dc` and `exact` visibility maps
and prints V at points in front of and behind the curtain. Exits non-zero if anything is off.
"""
import ctypes as C
import sys

import numpy as np

HS_FORMAT_FLOAT3, HS_FORMAT_FLOAT4, HS_FORMAT_UINT32 = 3, 4, 10
HS_STRUCT_BUFFER, HS_STRUCT_HAIR_DESC, HS_STRUCT_LIGHT_DESC, HS_STRUCT_STATS = 0, 1, 3, 4


class Buffer(C.Structure):
    _fields_ = [("data", C.c_void_p), ("stride", C.c_size_t), ("count", C.c_size_t), ("format", C.c_int),
                ("_pad0", C.c_uint32)]

    @classmethod
    def of(cls, array, fmt):
        # Zero-copy: the array's own memory and its row stride.
        return cls(array.ctypes.data, array.strides[0], array.shape[0], fmt, 0)


class HairDesc(C.Structure):
    _fields_ = [("points", Buffer), ("strand_offsets", Buffer), ("radius", Buffer), ("opacity", Buffer),
                ("color", Buffer), ("default_radius", C.c_float), ("default_opacity", C.c_float),
                ("transform", C.c_float * 16), ("use_melanin", C.c_int32), ("base_color", C.c_float * 3),
                ("melanin", C.c_float), ("melanin_redness", C.c_float), ("tint", C.c_float * 3),
                ("roughness", C.c_float), ("radial_roughness", C.c_float), ("opacity_scale", C.c_float),
                ("radius_scale", C.c_float)]


class LightDesc(C.Structure):
    _fields_ = [("type", C.c_int), ("shadow_resolution", C.c_int32), ("position", C.c_float * 3),
                ("direction", C.c_float * 3), ("color", C.c_float * 3), ("power", C.c_float),
                ("spot_size", C.c_float), ("spot_blend", C.c_float), ("angle", C.c_float), ("size", C.c_float)]


class PassStats(C.Structure):
    _fields_ = [("name", C.c_char * 32), ("ms", C.c_double), ("geometry", C.c_int32), ("_pad0", C.c_uint32)]


class Stats(C.Structure):
    _fields_ = [("method", C.c_char * 16), ("backend", C.c_char * 16), ("resolution", C.c_int32),
                ("geometry_passes", C.c_int32), ("pass_count", C.c_int32), ("_pad0", C.c_uint32),
                ("passes", PassStats * 16), ("build_ms", C.c_double), ("bytes_per_texel", C.c_double),
                ("fragments", C.c_uint64), ("peak_bytes", C.c_uint64)]


def main():
    lib = C.CDLL(sys.argv[1] if len(sys.argv) > 1 else "libhairshadow.so")
    lib.hsGetStructSize.restype = C.c_size_t
    for kind, struct in ((HS_STRUCT_BUFFER, Buffer), (HS_STRUCT_HAIR_DESC, HairDesc),
                         (HS_STRUCT_LIGHT_DESC, LightDesc), (HS_STRUCT_STATS, Stats)):
        assert lib.hsGetStructSize(kind) == C.sizeof(struct), f"struct {struct.__name__} drifted from hairshadow.h"
    lib.hsGetLastError.argtypes = [C.POINTER(C.c_char_p)]

    def check(status):
        if status != 0:
            msg = C.c_char_p()
            lib.hsGetLastError(C.byref(msg))
            raise RuntimeError(f"hairshadow error {status}: {msg.value.decode()}")

    # A curtain: 100 vertical strands of 20 points in the plane y = 0, as float4 like a TressFX file
    # (w ignored), so the stride is 16 bytes.
    strands, per = 100, 20
    x = np.repeat(np.linspace(-0.5, 0.5, strands, dtype=np.float32), per)
    z = np.tile(np.linspace(0.0, 1.0, per, dtype=np.float32), strands)
    points = np.stack([x, np.zeros_like(x), z, np.ones_like(x)], axis=1)
    offsets = np.arange(0, strands * per + 1, per, dtype=np.uint32)

    ctx = C.c_void_p()
    check(lib.hsContextCreate(b"cpu", C.byref(ctx)))
    try:
        hair = HairDesc(points=Buffer.of(points, HS_FORMAT_FLOAT4), strand_offsets=Buffer.of(offsets, HS_FORMAT_UINT32),
                        default_radius=0.002, default_opacity=0.9)
        check(lib.hsContextAddHair(ctx, C.byref(hair), None))
        sun = LightDesc(type=0, direction=(0.0, 1.0, 0.0), color=(1, 1, 1), power=3.0)  # travels along +y
        check(lib.hsContextAddLight(ctx, C.byref(sun), None))
        lib.hsContextSetInt.argtypes = [C.c_void_p, C.c_char_p, C.c_int64]
        check(lib.hsContextSetInt(ctx, b"shadow_resolution", 256))
        receivers = np.array([[0.003, -0.1, 0.5], [0.003, 0.1, 0.5]], dtype=np.float32)
        v = {}
        for method in (b"dc", b"exact"):
            vis = C.c_void_p()
            check(lib.hsBuildVisibility(ctx, 0, method, C.byref(vis)))
            out = np.zeros(len(receivers), dtype=np.float32)
            where = Buffer.of(receivers, HS_FORMAT_FLOAT3)
            check(lib.hsVisibilityEvaluate(vis, C.byref(where), out.ctypes.data_as(C.POINTER(C.c_float)), 1))
            stats = Stats()
            check(lib.hsVisibilityGetStats(vis, C.byref(stats)))
            lib.hsVisibilityRelease(vis)
            v[method.decode()] = out
            print(f"{method.decode():6s} V in front {out[0]:.4f}, behind {out[1]:.4f}; "
                  f"{stats.geometry_passes} passes, {stats.build_ms:.2f} ms")
        # In front of the curtain nothing shadows; behind it dc carries the exact total (a single
        # layer is one cluster), up to float summation order (1e-5).
        assert v["dc"][0] == 1.0 and v["exact"][0] == 1.0
        assert 0.0 < v["exact"][1] < 1.0 and abs(v["dc"][1] - v["exact"][1]) < 1e-5
    finally:
        lib.hsContextRelease(ctx)
    print("ok")


if __name__ == "__main__":
    main()
