"""Particle hair paths read in bulk from the evaluated ParticleSystem's path cache, the memory
ParticleSystem.co_hair reads one point per call (~1.4 us per RNA call: 300 ms for 200K segments).

co_hair(object, particle_no, step) returns, for a strand's cache keys (ParticleCacheKey: co[3],
vel[3], rot[4], col[3], time, segments: 60 bytes, Blender's runtime layout since 2.5), the key's
co through psys->imat and then the object's world matrix, in float32, and (0, 0, 0) for steps past
the strand's `segments` (of its first key; 0 for a child with segments < 0). This module does the
same on whole arrays.

Where the fields live in ParticleSystem comes from the running Blender's own struct description
(SDNA), read from a .blend it writes (the DNA1 block every .blend carries), never from offsets
written here. Every read is checked before it is trusted: the counts against RNA, the strands'
key pointers must be evenly spaced (the cache's buffers hold consecutive strands), and sampled
strands must equal co_hair bit for bit. Anything unexpected returns None and the caller uses co_hair.
"""
import ctypes
import os
import struct
import tempfile
import threading

import bpy
import numpy as np

KEY_FLOATS = 15          # ParticleCacheKey: co 3, vel 3, rot 4, col 3, time 1, then int segments
KEY_BYTES = KEY_FLOATS * 4
SAMPLED_STRANDS = 16     # strands compared with co_hair, spread over the range, every step
PATH_CACHE_BUF_SIZE = 1024  # strands per key buffer of the cache (particle.cc), an upper bound on runs
MIN_STRANDS = 64         # below this co_hair is cheap, and a wrong stride could not be told by runs

_layout = {}             # "offsets": ParticleSystem field -> byte offset, or None if unavailable
counts = {"bulk": 0, "co_hair": 0}  # systems read each way (for tests and the benchmark)


def _sdna_offsets(path):
    """{field name: byte offset} of ParticleSystem's fields from a .blend's DNA1 block, or None."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 12 or data[:7] != b"BLENDER" or data[7:8] != b"-" or data[8:9] != b"v":
        return None  # only 64-bit little-endian files with the 12-byte header (3.x, 4.x) are read
    pos = 12
    while pos + 24 <= len(data):
        code, length = data[pos:pos + 4], struct.unpack_from("<i", data, pos + 4)[0]
        if code == b"DNA1":
            return _parse_dna(data[pos + 24:pos + 24 + length])
        if code == b"ENDB" or length < 0:
            return None
        pos += 24 + length
    return None


def _parse_dna(dna):
    def align(p):
        return (p + 3) & ~3

    def strings(tag, p):
        """The block `tag` at p (its tag, a count, then that many NUL-terminated strings): the
        strings and the aligned position after them, or None."""
        if dna[p:p + 4] != tag:
            return None
        count = struct.unpack_from("<i", dna, p + 4)[0]
        p += 8
        out = []
        for _ in range(count):
            end = dna.index(b"\0", p)
            out.append(dna[p:end].decode("ascii"))
            p = end + 1
        return out, align(p)

    if dna[:4] != b"SDNA":
        return None
    got = strings(b"NAME", 4)
    if got is None:
        return None
    names, p = got
    got = strings(b"TYPE", p)
    if got is None:
        return None
    types, p = got
    if dna[p:p + 4] != b"TLEN":
        return None
    lengths = struct.unpack_from(f"<{len(types)}H", dna, p + 4)
    p = align(p + 4 + 2 * len(types))
    if dna[p:p + 4] != b"STRC":
        return None
    count = struct.unpack_from("<i", dna, p + 4)[0]
    p += 8
    for _ in range(count):
        type_index, n_fields = struct.unpack_from("<hh", dna, p)
        p += 4
        fields = struct.unpack_from(f"<{2 * n_fields}h", dna, p)
        p += 4 * n_fields
        if types[type_index] != "ParticleSystem":
            continue
        offsets, offset = {}, 0
        for i in range(n_fields):
            ftype, name = types[fields[2 * i]], names[fields[2 * i + 1]]
            size = 8 if name.startswith(("*", "(*")) else lengths[fields[2 * i]]
            items = 1
            for dim in name.split("[")[1:]:
                items *= int(dim.rstrip("]"))
            base = name.split("[")[0].lstrip("*").strip("()")
            offsets[base] = (offset, ftype, name)
            offset += size * items
        if offset != lengths[type_index]:
            return None  # the fields do not add up to the struct's size: not read right
        return offsets
    return None


def particle_system_layout():
    """The ParticleSystem field offsets this module needs, found once per Blender session, on the
    main thread only (it writes a small .blend; a render thread gets None, so co_hair, until the
    UI thread has found them: viewport.register schedules that in a timer)."""
    if "offsets" not in _layout:
        if threading.current_thread() is not threading.main_thread():
            return None
        _layout["offsets"] = None
        try:
            with tempfile.TemporaryDirectory(prefix="hairshadow-sdna-") as folder:
                path = os.path.join(folder, "sdna.blend")
                bpy.data.libraries.write(path, set(), compress=False)
                fields = _sdna_offsets(path)
            want = {"pathcache": ("ParticleCacheKey", "**pathcache"), "childcache": ("ParticleCacheKey", "**childcache"),
                    "totcached": ("int", "totcached"), "totchildcache": ("int", "totchildcache"),
                    "imat": ("float", "imat[4][4]")}
            if fields is not None and all(k in fields and fields[k][1:] == v for k, v in want.items()):
                _layout["offsets"] = {k: fields[k][0] for k in want}
        except Exception:
            _layout["offsets"] = None
    return _layout["offsets"]


def _view(address, count, dtype):
    """count items of dtype at address, as a NumPy view of that memory (no copy: use at once)."""
    if address == 0 or count <= 0:
        raise ValueError("null cache")
    size = count * np.dtype(dtype).itemsize
    return np.frombuffer((ctypes.c_char * size).from_address(address), dtype=dtype)


def _cache_keys(pointer_array, count, per_strand):
    """(co (count, per_strand, 3) float32, segments of each strand's first key (count,) int32) of
    the first `count` strands of a cache (an array of per-strand key pointers), read as runs of
    evenly spaced strands; None if they are not."""
    addresses = _view(pointer_array, count, np.uint64).astype(np.int64)
    stride = per_strand * KEY_BYTES
    breaks = np.flatnonzero(np.diff(addresses) != stride) + 1
    starts = np.concatenate(([0], breaks))
    ends = np.concatenate((breaks, [count]))
    if len(starts) > -(-count // PATH_CACHE_BUF_SIZE):
        return None  # not evenly spaced in buffers of PATH_CACHE_BUF_SIZE strands: a wrong stride
    co = np.empty((count, per_strand, 3), np.float32)
    segments = np.empty(count, np.int32)
    for s, e in zip(starts, ends):
        keys = _view(int(addresses[s]), (e - s) * per_strand * KEY_FLOATS, np.float32).reshape(
            e - s, per_strand, KEY_FLOATS)
        co[s:e] = keys[:, :, 0:3]
        segments[s:e] = keys[:, 0, 14].view(np.int32)
    return co, segments


def _mul_m4_v3(m, p):
    """BLI's mul_m4_v3 on (n, 3) float32 points, m column-major float32[4][4], same operation order."""
    x, y, z = (np.ascontiguousarray(p[:, i]) for i in range(3))
    out = np.empty_like(p)
    for i in range(3):
        out[:, i] = x * m[0][i] + y * m[1][i] + m[2][i] * z + m[3][i]
    return out


def co_hair_bulk(obj, psys, first, count, per_strand, parents, children):
    """What co_hair returns for strands [first, first + count), every step, as (count * per_strand,
    3) float32; None when the cache cannot be read safely (the caller falls back to co_hair)."""
    points = _co_hair_bulk(obj, psys, first, count, per_strand, parents, children)
    counts["bulk" if points is not None else "co_hair"] += 1
    return points


def _co_hair_bulk(obj, psys, first, count, per_strand, parents, children):
    offsets = particle_system_layout()
    if offsets is None or count < MIN_STRANDS:
        return None
    try:
        base = psys.as_pointer()
        totcached = ctypes.c_int.from_address(base + offsets["totcached"]).value
        totchild = ctypes.c_int.from_address(base + offsets["totchildcache"]).value
        pathcache = ctypes.c_uint64.from_address(base + offsets["pathcache"]).value
        childcache = ctypes.c_uint64.from_address(base + offsets["childcache"]).value
        imat = _view(base + offsets["imat"], 16, np.float32).reshape(4, 4).copy()
        if childcache == 0:
            totchild = 0
        if first == 0:  # parents
            if totcached != parents or count > totcached:
                return None
            keys = _cache_keys(pathcache, count, per_strand)
        else:           # children (strand_range: first = parents)
            if first != totcached or count > totchild or pathcache == 0:
                return None
            keys = _cache_keys(childcache, count, per_strand)
        if keys is None:
            return None
        co, segments = keys
        if first > 0:
            segments = np.maximum(segments, 0)  # co_hair gives a child with segments < 0 its root
        co = co.reshape(-1, 3)
        world = np.asarray(obj.matrix_world, dtype=np.float32).T  # column-major, as object_to_world
        points = _mul_m4_v3(world, _mul_m4_v3(imat, co)).reshape(count, per_strand, 3)
        points[np.arange(per_strand)[None, :] > segments[:, None]] = 0.0  # past max_k: co_hair's zeros
        points = np.ascontiguousarray(points.reshape(-1, 3), dtype=np.float32)
    except (ValueError, OverflowError):
        return None
    # Trust the read only where it equals co_hair exactly, on strands spread over the range.
    co_hair = psys.co_hair
    for strand in np.unique(np.linspace(0, count - 1, SAMPLED_STRANDS).astype(np.int64)):
        for step in range(per_strand):
            expected = tuple(co_hair(object=obj, particle_no=first + int(strand), step=step))
            if tuple(points[strand * per_strand + step].tolist()) != tuple(np.float32(expected).tolist()):
                return None
    return points
