#!/usr/bin/env python3
"""Writes the hand-made seed corpora in fuzz/corpus/<target>/ (committed; rerun to regenerate).
Small valid files of each format plus a few edge cases; libFuzzer mutates from these."""
import os
import struct
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def put(target, name, data):
    os.makedirs(os.path.join(HERE, "corpus", target), exist_ok=True)
    with open(os.path.join(HERE, "corpus", target, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def tfx(strands, per_strand, thickness=False, colors=False, version=4.0):
    n = strands * per_strand
    pos_at = 160
    th_at = pos_at + 16 * n
    col_at = th_at + (4 * strands if thickness else 0)
    head = struct.pack("<fIIIIIII", version, strands, per_strand, pos_at, 0, 0, th_at if thickness else 0,
                       col_at if colors else 0) + bytes(128)
    body = b"".join(struct.pack("<4f", 0.1 * s, 0.05 * v, 0.02 * s * v, 0.0 if v == 0 else 1.0)
                    for s in range(strands) for v in range(per_strand))
    if thickness:
        body += b"".join(struct.pack("<f", 1.0 + s) for s in range(strands))
    if colors:
        body += b"".join(struct.pack("<4f", 0.5, 0.25, 0.125, 1.0) for _ in range(n))
    return head + body


def cyhair(segments, thickness=False, transparency=False, colors=False, default_segments=0):
    points = sum(s + 1 for s in segments) if segments else len([0]) * (default_segments + 1)
    flags = 2 | (1 if segments else 0) | (4 if thickness else 0) | (8 if transparency else 0) | (16 if colors else 0)
    strands = len(segments) if segments else 1
    head = b"HAIR" + struct.pack("<IIII", strands, points, flags, default_segments) + struct.pack(
        "<ff3f", 0.02, 0.25, 0.5, 0.25, 0.125) + bytes(88)
    body = b"".join(struct.pack("<H", s) for s in segments)
    body += b"".join(struct.pack("<3f", 0.1 * i, 0.2 * i, 0.05 * i * i) for i in range(points))
    if thickness:
        body += b"".join(struct.pack("<f", 0.01) for _ in range(points))
    if transparency:
        body += b"".join(struct.pack("<f", 0.5) for _ in range(points))
    if colors:
        body += b"".join(struct.pack("<3f", 0.3, 0.2, 0.1) for _ in range(points))
    return head + body


OBJ_QUAD = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\n"
OBJ_TRI = "# a triangle\no t\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\nf -3 -2 -1\n"


def main():
    put("tfx", "two_strands", tfx(2, 3))
    put("tfx", "thickness_colors", tfx(3, 4, thickness=True, colors=True))
    put("tfx", "version3", tfx(1, 2, version=3.0))
    put("tfx", "empty", b"")
    put("hair", "segments", cyhair([2, 0, 1]))
    put("hair", "all_arrays", cyhair([1, 3], thickness=True, transparency=True, colors=True))
    put("hair", "default_segments", cyhair([], default_segments=3))
    put("obj", "quad", OBJ_QUAD)
    put("obj", "triangle", OBJ_TRI)
    put("obj", "bad_index", "v 0 0 0\nf 1 2 3\n")
    scene = ('{"hair": [{"file": "hair.tfx", "up": "y", "radius": 0.001, "opacity": 0.8}], '
             '"meshes": [{"file": "mesh.obj", "up": "z"}], '
             '"lights": [{"type": "sun", "direction": [0.3, 0.2, -1], "power": 3}, '
             '{"type": "point", "position": [0, -3, 2], "power": 100, "shadow_resolution": 64}], '
             '"camera": {"position": [0, -6, 0], "look_at": [0, 0, 0], "lens_mm": 50}, '
             '"render": {"width": 32, "height": 24}, "settings": {"shadow_resolution": 64, "clusters": 2}}')
    no_mesh = scene.replace('"meshes": [{"file": "mesh.obj", "up": "z"}], ', "")
    put("scene", "tfx", no_mesh.encode() + b"\0" + tfx(2, 3))
    put("scene", "cyhair", no_mesh.replace("hair.tfx", "hair.hair").encode() + b"\0" + cyhair([2, 1]))
    put("scene", "obj_only", scene.replace('"hair": [{"file": "hair.tfx", "up": "y", "radius": 0.001, "opacity": 0.8}], ', "").encode()
        + b"\0" + OBJ_QUAD.encode())
    put("scene", "json_only", '{"lights": [{"type": "spot", "position": [0,0,3], "direction": [0,0,-1], "power": 50, "color": [1, 1, 1]}]}')
    # EXR seeds: a deep and a flat file written by the CLI when it is built (see README there).
    cli = sys.argv[1] if len(sys.argv) > 1 else None
    if cli:
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            with open(os.path.join(d, "hair.tfx"), "wb") as f:
                f.write(tfx(6, 4))
            with open(os.path.join(d, "s.json"), "w") as f:
                f.write('{"hair": [{"file": "hair.tfx", "up": "y", "radius": 0.01}], '
                        '"lights": [{"type": "sun", "direction": [0, 0, -1], "power": 3, "color": [1, 1, 1], "shadow_resolution": 8}], '
                        '"camera": {"position": [0, -6, 0], "look_at": [0, 0, 0]}, '
                        '"render": {"width": 8, "height": 6}, "settings": {"shadow_resolution": 8}}')
            subprocess.run([cli, "export-deep", os.path.join(d, "s.json"), "--light", "0", "-o",
                            os.path.join(HERE, "corpus", "exr", "deep_8x8.exr")], check=True)
            subprocess.run([cli, "render", os.path.join(d, "s.json"), "-o", os.path.join(HERE, "corpus", "exr", "flat_8x6.exr")],
                           check=True)
    # C API programs: arbitrary bytes are programs; a few lengths and patterns to start from.
    put("capi", "create_add_build", bytes([16, 0] + [0] * 16 + [0, 0, 1, 0, 3, 0, 5, 0] * 8))
    put("capi", "counting", bytes(range(256)))
    put("capi", "ones", b"\x01" * 300)


if __name__ == "__main__":
    main()
