"""A minimal OpenEXR reader for the tests (no bpy, no OpenEXR bindings): scanline files with
NONE, ZIPS or ZIP compression and HALF/FLOAT/UINT channels — what Blender writes with the codec the
tests choose. Returns {channel name: (height, width) float32 array}, rows top to bottom."""
import struct
import zlib

import numpy as np

_COMPRESSION_LINES = {0: 1, 2: 1, 3: 16}  # NONE, ZIPS, ZIP
_PIXEL_TYPES = {0: np.uint32, 1: np.float16, 2: np.float32}


def _read_header(f):
    if f.read(4) != b"\x76\x2f\x31\x01":
        raise ValueError("not an OpenEXR file")
    version = struct.unpack("<I", f.read(4))[0]
    if version & 0x200 or version & 0x1000:
        raise ValueError("tiled or multi-part EXR is not supported by this reader")
    header = {}
    while True:
        name = _read_cstr(f)
        if not name:
            return header
        kind = _read_cstr(f)
        size = struct.unpack("<i", f.read(4))[0]
        header[name] = (kind, f.read(size))


def _read_cstr(f):
    out = bytearray()
    while True:
        c = f.read(1)
        if c in (b"", b"\x00"):
            return out.decode()
        out += c


def _channels(raw):
    channels, i = [], 0
    while raw[i] != 0:
        end = raw.index(b"\x00", i)
        name = raw[i:end].decode()
        pixel_type, _, _, xs, ys = struct.unpack("<iB3sii", raw[end + 1:end + 17])
        channels.append((name, pixel_type, xs, ys))
        i = end + 17
    return channels


def _unzip(data, expected):
    t = np.frombuffer(zlib.decompress(data), dtype=np.uint8).astype(np.int64)
    t = ((np.cumsum(t - 128) + 128) & 0xFF).astype(np.uint8)  # undo the predictor: t[i] += t[i-1] - 128
    half = (len(t) + 1) // 2
    out = np.empty(len(t), np.uint8)
    out[0::2], out[1::2] = t[:half], t[half:]
    if len(out) != expected:
        raise ValueError("corrupt ZIP block")
    return out.tobytes()


def read(path):
    """{channel name: (h, w) float32 array}, rows top to bottom."""
    with open(path, "rb") as f:
        header = _read_header(f)
        channels = sorted(_channels(header["channels"][1]), key=lambda c: c[0])
        compression = header["compression"][1][0]
        if compression not in _COMPRESSION_LINES:
            raise ValueError(f"EXR compression {compression} is not supported by this reader (use ZIP or NONE)")
        xmin, ymin, xmax, ymax = struct.unpack("<iiii", header["dataWindow"][1])
        width, height = xmax - xmin + 1, ymax - ymin + 1
        lines = _COMPRESSION_LINES[compression]
        blocks = (height + lines - 1) // lines
        offsets = struct.unpack(f"<{blocks}Q", f.read(8 * blocks))
        sizes = [np.dtype(_PIXEL_TYPES[c[1]]).itemsize for c in channels]
        out = {c[0]: np.empty((height, width), np.float32) for c in channels}
        for offset in offsets:
            f.seek(offset)
            y, size = struct.unpack("<ii", f.read(8))
            data = f.read(size)
            n_lines = min(lines, ymax + 1 - y)
            expected = n_lines * width * sum(sizes)
            if size < expected:
                data = _unzip(data, expected)
            pos = 0
            for line in range(n_lines):
                row = y - ymin + line
                for (name, pixel_type, _, _), item in zip(channels, sizes):
                    n = width * item
                    out[name][row] = np.frombuffer(data[pos:pos + n], dtype=_PIXEL_TYPES[pixel_type]).astype(np.float32)
                    pos += n
        return out
