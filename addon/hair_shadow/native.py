"""The one ctypes binding of libhairshadow (native/include/hairshadow.h). No bpy.

Every exported function gets its argtypes and restype here, at load time, before any call; every
ctypes Structure is checked against hsGetStructSize(); every non-OK status becomes an HSError
carrying the library's own message (read on the calling thread, as hsGetLastError requires).
Handles are wrapped in small owning classes that are context managers, so each create is paired
with its release.

The library is loaded once per process and never unloaded (reloading the add-on re-imports this
module, and ctypes.CDLL on the same path returns the same dlopen handle).
"""
import ctypes as C
import enum
import os
import sys
from typing import NamedTuple

import numpy as np

LIBRARY_ENV = "HAIRSHADOW_LIBRARY"
# The header this binding mirrors (HS_VERSION = major * 10000 + minor * 100 + patch).
BINDING_VERSION = (0, 1)


# ---- enums (mirrors of hairshadow.h) -----------------------------------------------------------

class Status(enum.IntEnum):
    OK = 0
    INVALID_ARGUMENT = 1
    OUT_OF_MEMORY = 2
    UNSUPPORTED = 3
    INVALID_OPERATION = 4
    IO = 5
    CANCELLED = 6
    INTERNAL = 7


class Format(enum.IntEnum):
    UNDEFINED = 0
    FLOAT = 1
    FLOAT2 = 2
    FLOAT3 = 3
    FLOAT4 = 4
    UINT32 = 10
    INT32 = 11


class StructType(enum.IntEnum):
    BUFFER = 0
    HAIR_DESC = 1
    MESH_DESC = 2
    LIGHT_DESC = 3
    STATS = 4
    CAMERA_DESC = 5
    RENDER_DESC = 6
    RENDER_STATS = 7
    PARAMETER_INFO = 8


class ParameterTable(enum.IntEnum):
    CONTEXT = 0  # hsContextSet{Int,Float} names
    RENDER = 1   # HSRenderDesc's numeric fields


class ParameterType(enum.IntEnum):
    INT = 0
    FLOAT = 1


class LightType(enum.IntEnum):
    SUN = 0
    POINT = 1
    SPOT = 2
    AREA = 3


class CameraType(enum.IntEnum):
    PERSPECTIVE = 0
    ORTHOGRAPHIC = 1


class SensorFit(enum.IntEnum):
    AUTO = 0
    HORIZONTAL = 1
    VERTICAL = 2


class ObjectKind(enum.IntEnum):
    HAIR = 0
    MESH = 1


PARAMETER_MIN_INCLUSIVE = 1  # HS_PARAMETER_MIN_INCLUSIVE
PARAMETER_MAX_INCLUSIVE = 2  # HS_PARAMETER_MAX_INCLUSIVE

VISIBLE_CAMERA = 1  # HS_VISIBLE_CAMERA
CAST_SHADOW = 2     # HS_CAST_SHADOW


MAX_PASSES = 16
IMAGE_CHANNELS = {"rgba": 4, "depth": 1, "hair_alpha": 1, "visibility": 1}


# ---- errors ------------------------------------------------------------------------------------

class HSError(RuntimeError):
    """A call into the library failed; `status` is a Status, str(self) the library's message."""

    def __init__(self, status, message):
        self.status = Status(status) if status in Status._value2member_map_ else status
        self.message = message
        super().__init__(message)


class NativeLibraryError(RuntimeError):
    """The library could not be found, loaded, or does not match this binding."""


# ---- structs (field for field as in hairshadow.h; sizes checked at load) -------------------------

_c_enum = C.c_int  # C enums are int-sized on every platform we build for

Float16 = C.c_float * 16
Float3 = C.c_float * 3


class Buffer(C.Structure):
    _fields_ = [("data", C.c_void_p), ("stride", C.c_size_t), ("count", C.c_size_t), ("format", _c_enum),
                ("_pad0", C.c_uint32)]


class HairDesc(C.Structure):
    _fields_ = [("points", Buffer), ("strand_offsets", Buffer), ("radius", Buffer), ("opacity", Buffer),
                ("color", Buffer), ("default_radius", C.c_float), ("default_opacity", C.c_float),
                ("transform", Float16), ("use_melanin", C.c_int32), ("base_color", Float3),
                ("melanin", C.c_float), ("melanin_redness", C.c_float), ("tint", Float3),
                ("roughness", C.c_float), ("radial_roughness", C.c_float), ("opacity_scale", C.c_float),
                ("radius_scale", C.c_float)]


class MeshDesc(C.Structure):
    _fields_ = [("positions", Buffer), ("indices", Buffer), ("transform", Float16), ("normals", Buffer),
                ("color", Float3), ("_pad0", C.c_uint32)]


class LightDesc(C.Structure):
    _fields_ = [("type", _c_enum), ("shadow_resolution", C.c_int32), ("position", Float3),
                ("direction", Float3), ("color", Float3), ("power", C.c_float), ("spot_size", C.c_float),
                ("spot_blend", C.c_float), ("angle", C.c_float), ("size", C.c_float)]


class PassStats(C.Structure):
    _fields_ = [("name", C.c_char * 32), ("ms", C.c_double), ("geometry", C.c_int32), ("_pad0", C.c_uint32)]


class Stats(C.Structure):
    _fields_ = [("method", C.c_char * 16), ("backend", C.c_char * 16), ("resolution", C.c_int32),
                ("geometry_passes", C.c_int32), ("pass_count", C.c_int32), ("_pad0", C.c_uint32),
                ("passes", PassStats * MAX_PASSES), ("build_ms", C.c_double), ("bytes_per_texel", C.c_double),
                ("fragments", C.c_uint64), ("peak_bytes", C.c_uint64)]


class CameraDesc(C.Structure):
    _fields_ = [("type", _c_enum), ("sensor_fit", _c_enum), ("camera_to_world", Float16),
                ("lens_mm", C.c_float), ("sensor_width_mm", C.c_float), ("sensor_height_mm", C.c_float),
                ("ortho_scale", C.c_float), ("shift_x", C.c_float), ("shift_y", C.c_float),
                ("clip_start", C.c_float), ("clip_end", C.c_float)]


class RenderDesc(C.Structure):
    _fields_ = [("width", C.c_int32), ("height", C.c_int32), ("shadow_method", C.c_char_p), ("oit", C.c_char_p),
                ("ambient", C.c_float), ("camera_filter", C.c_float), ("oit_clusters", C.c_int32),
                ("camera_strand_step", C.c_int32)]


class RenderStats(C.Structure):
    _fields_ = [("shadow_ms", C.c_double), ("camera_ms", C.c_double), ("camera_fragments", C.c_uint64),
                ("lights", C.c_int32), ("camera_on_device", C.c_uint32), ("maps_reused", C.c_int32),
                ("maps_built", C.c_int32), ("reused_lights", C.c_uint64)]


class ParameterInfo(C.Structure):
    _fields_ = [("name", C.c_char_p), ("units", C.c_char_p), ("description", C.c_char_p), ("type", _c_enum),
                ("flags", C.c_uint32), ("default_value", C.c_double), ("min_value", C.c_double),
                ("max_value", C.c_double)]


class Parameter(NamedTuple):
    """One row of the library's parameter table (hsGetParameterInfo), as Python values."""
    name: str
    type: ParameterType
    default: float         # an int for INT parameters
    min: float
    max: float
    min_inclusive: bool
    max_inclusive: bool
    units: str
    description: str
    choices: tuple = ()    # names of the values min, min + 1, ..., max (hsGetParameterChoices); () for numbers

    def choice_value(self, name):
        """The value of choice `name` (ValueError naming the valid ones where there is none)."""
        if name not in self.choices:
            raise ValueError(f"unknown {self.name} '{name}' (valid: {', '.join(self.choices)})")
        return int(self.min) + self.choices.index(name)

    def choice_name(self, value):
        """The name of value `value` of a named-choice parameter."""
        return self.choices[int(value) - int(self.min)]

    def contains(self, value):
        """Whether the library accepts `value` (FLOAT parameters compare as float32, as stored)."""
        if self.type == ParameterType.FLOAT:
            value, lo, hi = (float(np.float32(v)) for v in (value, self.min, self.max))
        else:
            lo, hi = self.min, self.max
        return (value >= lo if self.min_inclusive else value > lo) and (value <= hi if self.max_inclusive else value < hi)

    def inclusive_bounds(self):
        """(min, max) a UI may offer as closed bounds: an open end moves to the nearest value inside
        (the next integer, or the adjacent float32)."""
        def inside(end, toward, inclusive):
            if inclusive:
                return end
            if self.type == ParameterType.INT:
                return end + (1 if toward > end else -1)
            return float(np.nextafter(np.float32(end), np.float32(toward)))
        return inside(self.min, self.max, self.min_inclusive), inside(self.max, self.min, self.max_inclusive)


STRUCTS = {StructType.BUFFER: Buffer, StructType.HAIR_DESC: HairDesc, StructType.MESH_DESC: MeshDesc,
           StructType.LIGHT_DESC: LightDesc, StructType.STATS: Stats, StructType.CAMERA_DESC: CameraDesc,
           StructType.RENDER_DESC: RenderDesc, StructType.RENDER_STATS: RenderStats,
           StructType.PARAMETER_INFO: ParameterInfo}

# ---- signatures: every function in hairshadow.h -------------------------------------------------

_handle = C.c_void_p
_status = C.c_int
_pf = C.POINTER(C.c_float)

SIGNATURES = {
    "hsGetLastError": (_status, [C.POINTER(C.c_char_p)]),
    "hsGetVersion": (C.c_uint32, []),
    "hsGetVersionString": (C.c_char_p, []),
    "hsGetStructSize": (C.c_size_t, [_c_enum]),
    "hsGetParameterCount": (_status, [_c_enum, C.POINTER(C.c_uint32)]),
    "hsGetParameterInfo": (_status, [_c_enum, C.c_uint32, C.POINTER(ParameterInfo)]),
    "hsGetParameterChoices": (_status, [_c_enum, C.c_uint32, C.POINTER(C.c_char_p)]),
    "hsContextCreate": (_status, [C.c_char_p, C.POINTER(_handle)]),
    "hsContextRelease": (_status, [_handle]),
    "hsContextGetBackend": (_status, [_handle, C.POINTER(C.c_char_p)]),
    "hsContextSetInt": (_status, [_handle, C.c_char_p, C.c_int64]),
    "hsContextSetFloat": (_status, [_handle, C.c_char_p, C.c_float]),
    "hsContextGetInt": (_status, [_handle, C.c_char_p, C.POINTER(C.c_int64)]),
    "hsContextGetFloat": (_status, [_handle, C.c_char_p, _pf]),
    "hsContextClearScene": (_status, [_handle]),
    "hsContextAddHair": (_status, [_handle, C.POINTER(HairDesc), C.POINTER(C.c_uint32)]),
    "hsContextAddMesh": (_status, [_handle, C.POINTER(MeshDesc), C.POINTER(C.c_uint32)]),
    "hsContextAddLight": (_status, [_handle, C.POINTER(LightDesc), C.POINTER(C.c_uint32)]),
    "hsContextCancel": (_status, [_handle]),
    "hsContextUpdateHair": (_status, [_handle, C.c_uint32, C.POINTER(HairDesc)]),
    "hsContextUpdateMesh": (_status, [_handle, C.c_uint32, C.POINTER(MeshDesc)]),
    "hsContextRemoveObject": (_status, [_handle, C.c_int32, C.c_uint32]),
    "hsContextUpdateLight": (_status, [_handle, C.c_uint32, C.POINTER(LightDesc)]),
    "hsContextRemoveLight": (_status, [_handle, C.c_uint32]),
    "hsContextDropMaps": (_status, [_handle]),
    "hsContextSetObjectVisibility": (_status, [_handle, C.c_int32, C.c_uint32, C.c_uint32]),
    "hsContextSetLightFloat": (_status, [_handle, C.c_uint32, C.c_char_p, C.c_float]),
    "hsBuildVisibility": (_status, [_handle, C.c_uint32, C.c_char_p, C.POINTER(_handle)]),
    "hsVisibilityRelease": (_status, [_handle]),
    "hsVisibilityEvaluate": (_status, [_handle, C.POINTER(Buffer), _pf, C.c_size_t]),
    "hsVisibilityGetStats": (_status, [_handle, C.POINTER(Stats)]),
    "hsContextSetCamera": (_status, [_handle, C.POINTER(CameraDesc)]),
    "hsRender": (_status, [_handle, C.POINTER(RenderDesc), C.POINTER(_handle)]),
    "hsImageRelease": (_status, [_handle]),
    "hsImageGetSize": (_status, [_handle, C.POINTER(C.c_int32), C.POINTER(C.c_int32)]),
    "hsImageGetChannel": (_status, [_handle, C.c_char_p, _pf, C.c_size_t]),
    "hsImageGetStats": (_status, [_handle, C.POINTER(RenderStats)]),
    "hsImageGetTimings": (_status, [_handle, C.POINTER(PassStats), C.c_uint32, C.POINTER(C.c_uint32)]),
}


# ---- finding and loading the library ------------------------------------------------------------

def library_file_name():
    if sys.platform.startswith("win"):
        return "hairshadow.dll"
    if sys.platform == "darwin":
        return "libhairshadow.dylib"
    return "libhairshadow.so"


def bundled_library_path():
    """Where the packaged add-on keeps its library: <add-on>/lib/<file>."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "lib", library_file_name())


def library_path():
    """The library to load: $HAIRSHADOW_LIBRARY if set (development), else the bundled one."""
    return os.environ.get(LIBRARY_ENV) or bundled_library_path()


class Library:
    """The loaded library with every signature declared. Use `load()` to get the shared instance."""

    def __init__(self, path):
        self.path = path
        if not os.path.isfile(path):
            raise NativeLibraryError(_not_found_message(path))
        try:
            self.dll = C.CDLL(path)
        except OSError as e:
            raise NativeLibraryError(f"Hair Shadow: cannot load the native library {path}: {e}") from e
        for name, (restype, argtypes) in SIGNATURES.items():
            try:
                fn = getattr(self.dll, name)
            except AttributeError as e:
                raise NativeLibraryError(f"Hair Shadow: {path} lacks {name}(); it is older than this add-on") from e
            fn.restype, fn.argtypes = restype, argtypes
            setattr(self, name, fn)
        version = self.hsGetVersion()
        self.version = (version // 10000, version // 100 % 100, version % 100)
        if self.version[0] != BINDING_VERSION[0] or self.version[1] < BINDING_VERSION[1]:
            raise NativeLibraryError(f"Hair Shadow: {path} is version {self.version_string()}; this add-on needs "
                                     f"{BINDING_VERSION[0]}.{BINDING_VERSION[1]}.x or a later minor version")
        for kind, struct in STRUCTS.items():
            native_size = self.hsGetStructSize(kind)
            if native_size != C.sizeof(struct):
                raise NativeLibraryError(f"Hair Shadow: struct {struct.__name__} is {C.sizeof(struct)} bytes here but "
                                         f"{native_size} in {path}: the binding and the library disagree")

    def version_string(self):
        return self.hsGetVersionString().decode()

    def parameters(self, table=ParameterTable.CONTEXT):
        """The library's parameter table as {name: Parameter}, in the library's order (read once)."""
        cache = self.__dict__.setdefault("_parameters", {})
        if table not in cache:
            count = C.c_uint32()
            self.check(self.hsGetParameterCount(int(table), C.byref(count)))
            rows = {}
            for i in range(count.value):
                info = ParameterInfo()
                self.check(self.hsGetParameterInfo(int(table), i, C.byref(info)))
                choices = C.c_char_p()
                self.check(self.hsGetParameterChoices(int(table), i, C.byref(choices)))
                kind = ParameterType(info.type)
                number = int if kind == ParameterType.INT else float
                default = number(info.default_value)
                if kind == ParameterType.FLOAT:  # the float32 as written, 0.002 rather than 0.0020000000949949026
                    default = float(str(np.float32(default)))
                rows[info.name.decode()] = Parameter(
                    name=info.name.decode(), type=kind, default=default,
                    min=number(info.min_value), max=number(info.max_value),
                    min_inclusive=bool(info.flags & PARAMETER_MIN_INCLUSIVE),
                    max_inclusive=bool(info.flags & PARAMETER_MAX_INCLUSIVE),
                    units=info.units.decode(), description=info.description.decode(),
                    choices=tuple(choices.value.decode().split("|")) if choices.value else ())
            cache[table] = rows
        return cache[table]

    def check(self, status):
        """Raises HSError with the library's message for a non-OK status (same thread as the call)."""
        if status == Status.OK:
            return
        message = C.c_char_p()
        last = self.hsGetLastError(C.byref(message))
        text = message.value.decode(errors="replace") if message.value else ""
        raise HSError(status, text or f"hairshadow call failed with status {Status(last).name if last else status}")


def _not_found_message(path):
    where = f"${LIBRARY_ENV} points at {path}" if os.environ.get(LIBRARY_ENV) else f"looked for {path}"
    return (f"Hair Shadow: the native library {library_file_name()} was not found ({where}). Install the add-on "
            f"package built for this platform, or set {LIBRARY_ENV} to the path of a built {library_file_name()}.")


_library = None


def load(path=None):
    """The process-wide Library (loaded on first use). Raises NativeLibraryError with a clear message."""
    global _library
    path = os.path.abspath(path or library_path())
    if _library is None or _library.path != path:
        _library = Library(path)
    return _library


_backend_probe = {}


def backend_available(name):
    """(available, message): whether a context with that backend can be created here. Probed once
    per process (a Vulkan context opens a device), for the UI; renders just try and report."""
    if name not in _backend_probe:
        try:
            Context(name).release()
            _backend_probe[name] = (True, "")
        except (HSError, NativeLibraryError) as e:
            _backend_probe[name] = (False, str(e))
    return _backend_probe[name]


# ---- buffers: NumPy arrays by pointer, byte stride and count -------------------------------------

_FORMATS = {  # format: (dtype, components)
    Format.FLOAT: (np.float32, 1), Format.FLOAT2: (np.float32, 2), Format.FLOAT3: (np.float32, 3),
    Format.FLOAT4: (np.float32, 4), Format.UINT32: (np.uint32, 1), Format.INT32: (np.int32, 1),
}


def as_buffer(array, fmt):
    """An HSBuffer viewing `array` (which must outlive the call). None or empty gives an absent buffer.

    The array must already have the format's dtype and components; rows may be strided (a view of
    a wider array), elements must be contiguous.
    """
    if array is None or len(array) == 0:
        return Buffer(None, 0, 0, Format.UNDEFINED, 0)
    dtype, comps = _FORMATS[fmt]
    if array.dtype != dtype:
        raise TypeError(f"{Format(fmt).name} buffer needs {np.dtype(dtype).name}, got {array.dtype.name}")
    if comps == 1:
        if array.ndim != 1:
            raise ValueError(f"{Format(fmt).name} buffer needs a 1-D array, got shape {array.shape}")
    elif array.ndim != 2 or array.shape[1] != comps or array.strides[1] != array.itemsize:
        raise ValueError(f"{Format(fmt).name} buffer needs shape (n, {comps}) with packed rows, got {array.shape}")
    return Buffer(array.ctypes.data, array.strides[0], array.shape[0], fmt, 0)


def matrix16(matrix):
    """A 4x4 row-major matrix (NumPy or nested lists; mathutils rows) as 16 floats, column-major."""
    if matrix is None:
        return Float16()  # all zeros: identity for the library
    m = np.asarray(matrix, dtype=np.float32).reshape(4, 4)
    return Float16(*m.T.ravel())


# ---- owning handles ------------------------------------------------------------------------------

class _Handle:
    _release_name = ""

    def __init__(self, lib, handle):
        self.lib, self.handle = lib, handle

    def release(self):
        if self.handle:
            handle, self.handle = self.handle, None
            self.lib.check(getattr(self.lib, self._release_name)(handle))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()

    def __del__(self):  # a safety net only: callers release explicitly (end of render)
        try:
            self.release()
        except Exception:
            pass

    def _live(self):
        if not self.handle:
            raise HSError(Status.INVALID_ARGUMENT, f"{type(self).__name__} was already released")
        return self.handle


class Visibility(_Handle):
    _release_name = "hsVisibilityRelease"

    def evaluate(self, points):
        """Transmittance V in [0, 1] at world points (n, 3)."""
        pts = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
        out = np.empty(len(pts), dtype=np.float32)
        buf = as_buffer(pts, Format.FLOAT3)
        self.lib.check(self.lib.hsVisibilityEvaluate(self._live(), C.byref(buf), out.ctypes.data_as(_pf), 1))
        return out

    def stats(self):
        s = Stats()
        self.lib.check(self.lib.hsVisibilityGetStats(self._live(), C.byref(s)))
        return {"method": s.method.decode(), "backend": s.backend.decode(), "resolution": s.resolution,
                "geometry_passes": s.geometry_passes, "build_ms": s.build_ms,
                "bytes_per_texel": s.bytes_per_texel, "fragments": s.fragments, "peak_bytes": s.peak_bytes,
                "passes": [(p.name.decode(), p.ms, bool(p.geometry)) for p in s.passes[:s.pass_count]]}


class Image(_Handle):
    _release_name = "hsImageRelease"

    def size(self):
        w, h = C.c_int32(), C.c_int32()
        self.lib.check(self.lib.hsImageGetSize(self._live(), C.byref(w), C.byref(h)))
        return w.value, h.value

    def channel(self, name):
        """A channel as float32 (height, width[, 4]), rows top to bottom as the library writes them."""
        if name not in IMAGE_CHANNELS:
            raise HSError(Status.INVALID_ARGUMENT, f"unknown image channel '{name}'")
        w, h = self.size()
        comps = IMAGE_CHANNELS[name]
        out = np.empty((h, w, comps) if comps > 1 else (h, w), dtype=np.float32)
        self.lib.check(self.lib.hsImageGetChannel(self._live(), name.encode(), out.ctypes.data_as(_pf), out.size))
        return out

    def stats(self):
        s = RenderStats()
        self.lib.check(self.lib.hsImageGetStats(self._live(), C.byref(s)))
        return {"shadow_ms": s.shadow_ms, "camera_ms": s.camera_ms, "camera_fragments": s.camera_fragments,
                "lights": s.lights, "camera_backend": "vulkan" if s.camera_on_device else "cpu",
                "maps_reused": s.maps_reused, "maps_built": s.maps_built,
                "reused_lights": [l for l in range(min(s.lights, 64)) if s.reused_lights >> l & 1]}

    def timings(self):
        """The frame's stage timings in the order they ran, as [(name, ms)] (hsImageGetTimings)."""
        count = C.c_uint32()
        self.lib.check(self.lib.hsImageGetTimings(self._live(), None, 0, C.byref(count)))
        rows = (PassStats * max(1, count.value))()
        self.lib.check(self.lib.hsImageGetTimings(self._live(), rows, count.value, C.byref(count)))
        return [(rows[i].name.decode(), rows[i].ms) for i in range(min(count.value, len(rows)))]


class Context(_Handle):
    """A library context: the scene, its parameters, and renders of it. One call at a time: a call
    made while another thread is inside one on this context raises HSError(INVALID_OPERATION)
    ("busy"). cancel() and release() may come from any thread at any time; a release during a
    render cancels it there (HSError(CANCELLED)) and the library frees the context afterwards."""
    _release_name = "hsContextRelease"

    def __init__(self, backend="auto", lib=None):
        lib = lib or load()
        handle = _handle()
        lib.check(lib.hsContextCreate(backend.encode(), C.byref(handle)))
        super().__init__(lib, handle.value)

    def backend(self):
        name = C.c_char_p()
        self.lib.check(self.lib.hsContextGetBackend(self._live(), C.byref(name)))
        return name.value.decode()

    def set_int(self, name, value):
        self.lib.check(self.lib.hsContextSetInt(self._live(), name.encode(), int(value)))

    def set_float(self, name, value):
        self.lib.check(self.lib.hsContextSetFloat(self._live(), name.encode(), float(value)))

    def get_int(self, name):
        v = C.c_int64()
        self.lib.check(self.lib.hsContextGetInt(self._live(), name.encode(), C.byref(v)))
        return v.value

    def get_float(self, name):
        v = C.c_float()
        self.lib.check(self.lib.hsContextGetFloat(self._live(), name.encode(), C.byref(v)))
        return v.value

    def clear_scene(self):
        self.lib.check(self.lib.hsContextClearScene(self._live()))

    def add_hair(self, points, offsets, radius=None, opacity=None, color=None, default_radius=0.005,
                 default_opacity=1.0, transform=None, material=None):
        """Adds one hair object. points (n, 3|4) float32 object space; offsets (strands + 1) uint32;
        radius per point; opacity and color per point or per strand; transform 4x4 row-major
        object -> world; material a dict of HSHairDesc material fields (None: the library's defaults)."""
        desc = self._hair_desc(points, offsets, radius, opacity, color, default_radius, default_opacity, transform,
                               material)
        out = C.c_uint32()
        self.lib.check(self.lib.hsContextAddHair(self._live(), C.byref(desc), C.byref(out)))
        return out.value

    def update_hair(self, hair_id, points, offsets, radius=None, opacity=None, color=None, default_radius=0.005,
                    default_opacity=1.0, transform=None, material=None):
        """Replaces hair object `hair_id` (as add_hair reads it); its visibility flags stay."""
        desc = self._hair_desc(points, offsets, radius, opacity, color, default_radius, default_opacity, transform,
                               material)
        self.lib.check(self.lib.hsContextUpdateHair(self._live(), int(hair_id), C.byref(desc)))

    def update_mesh(self, mesh_id, positions, indices, normals=None, transform=None, color=None):
        desc = self._mesh_desc(positions, indices, normals, transform, color)
        self.lib.check(self.lib.hsContextUpdateMesh(self._live(), int(mesh_id), C.byref(desc)))

    def remove_object(self, kind, object_id):
        """Removes hair or mesh `object_id` (ObjectKind); other ids keep their meaning."""
        self.lib.check(self.lib.hsContextRemoveObject(self._live(), int(kind), int(object_id)))

    def update_light(self, light_index, type, **fields):
        desc = self._light_desc(type, **fields)
        self.lib.check(self.lib.hsContextUpdateLight(self._live(), int(light_index), C.byref(desc)))

    def remove_light(self, light_index):
        """Removes a light; later lights move down one index."""
        self.lib.check(self.lib.hsContextRemoveLight(self._live(), int(light_index)))

    def drop_maps(self):
        """Frees the visibility maps the context keeps between renders."""
        self.lib.check(self.lib.hsContextDropMaps(self._live()))

    @staticmethod
    def _hair_desc(points, offsets, radius, opacity, color, default_radius, default_opacity, transform, material):
        fmt_points = Format.FLOAT4 if points.shape[1] == 4 else Format.FLOAT3
        desc = HairDesc(points=as_buffer(points, fmt_points),
                        strand_offsets=as_buffer(offsets, Format.INT32 if offsets.dtype == np.int32 else Format.UINT32),
                        radius=as_buffer(radius, Format.FLOAT), opacity=as_buffer(opacity, Format.FLOAT),
                        color=as_buffer(color, Format.FLOAT3), default_radius=default_radius,
                        default_opacity=default_opacity, transform=matrix16(transform))
        for key, value in (material or {}).items():
            setattr(desc, key, Float3(*value) if key in ("base_color", "tint") else value)
        return desc

    def add_mesh(self, positions, indices, normals=None, transform=None, color=None):
        """Adds an opaque triangle mesh: positions (n, 3) float32, indices (3 t,) uint32/int32."""
        desc = self._mesh_desc(positions, indices, normals, transform, color)
        out = C.c_uint32()
        self.lib.check(self.lib.hsContextAddMesh(self._live(), C.byref(desc), C.byref(out)))
        return out.value

    @staticmethod
    def _mesh_desc(positions, indices, normals, transform, color):
        return MeshDesc(positions=as_buffer(positions, Format.FLOAT3),
                        indices=as_buffer(indices, Format.INT32 if indices.dtype == np.int32 else Format.UINT32),
                        transform=matrix16(transform), normals=as_buffer(normals, Format.FLOAT3),
                        color=Float3(*(color if color is not None else (0.0, 0.0, 0.0))))

    def add_light(self, type, position=(0, 0, 0), direction=(0, 0, -1), color=(1, 1, 1), power=1.0,
                  shadow_resolution=0, spot_size=0.785398, spot_blend=0.15, angle=0.0, size=0.0):
        desc = self._light_desc(type, position, direction, color, power, shadow_resolution, spot_size, spot_blend,
                                angle, size)
        out = C.c_uint32()
        self.lib.check(self.lib.hsContextAddLight(self._live(), C.byref(desc), C.byref(out)))
        return out.value

    @staticmethod
    def _light_desc(type, position=(0, 0, 0), direction=(0, 0, -1), color=(1, 1, 1), power=1.0,
                    shadow_resolution=0, spot_size=0.785398, spot_blend=0.15, angle=0.0, size=0.0):
        return LightDesc(type=int(type), shadow_resolution=int(shadow_resolution), position=Float3(*position),
                         direction=Float3(*direction), color=Float3(*color), power=power, spot_size=spot_size,
                         spot_blend=spot_blend, angle=angle, size=size)

    def set_object_visibility(self, kind, object_id, visible_camera, casts_shadow):
        """Cycles' ray visibility for an added object: kind ObjectKind.HAIR or .MESH."""
        flags = (VISIBLE_CAMERA if visible_camera else 0) | (CAST_SHADOW if casts_shadow else 0)
        self.lib.check(self.lib.hsContextSetObjectVisibility(self._live(), int(kind), object_id, flags))

    def set_light_float(self, light_index, name, value):
        """A per-light override, e.g. "kernel_width" (shadow softness in texels; 0 = the context's)."""
        self.lib.check(self.lib.hsContextSetLightFloat(self._live(), light_index, name.encode(), float(value)))

    def set_camera(self, camera_to_world, type=CameraType.PERSPECTIVE, sensor_fit=SensorFit.AUTO, lens_mm=50.0,
                   sensor_width_mm=36.0, sensor_height_mm=24.0, ortho_scale=7.3142, shift_x=0.0, shift_y=0.0,
                   clip_start=0.1, clip_end=100.0):
        """camera_to_world: 4x4 row-major (Blender's matrix_world, scale removed)."""
        desc = CameraDesc(type=int(type), sensor_fit=int(sensor_fit), camera_to_world=matrix16(camera_to_world),
                          lens_mm=lens_mm, sensor_width_mm=sensor_width_mm, sensor_height_mm=sensor_height_mm,
                          ortho_scale=ortho_scale, shift_x=shift_x, shift_y=shift_y, clip_start=clip_start,
                          clip_end=clip_end)
        self.lib.check(self.lib.hsContextSetCamera(self._live(), C.byref(desc)))

    def cancel(self):
        """Asks a build or render running on another thread to stop (it raises CANCELLED there)."""
        handle = self.handle
        if handle:
            self.lib.check(self.lib.hsContextCancel(handle))

    def build_visibility(self, light_index, method="dc"):
        out = _handle()
        self.lib.check(self.lib.hsBuildVisibility(self._live(), light_index, method.encode(), C.byref(out)))
        return Visibility(self.lib, out.value)

    def render(self, width, height, shadow_method="dc", oit="clustered", ambient=0.05, camera_filter=0.0,
               oit_clusters=0, camera_strand_step=0):
        """Renders the scene; returns an Image (release it). Raises HSError(CANCELLED) on cancel().
        camera_strand_step n > 1: the camera view draws every n-th strand, n times as wide (a preview)."""
        method_bytes, oit_bytes = shadow_method.encode(), oit.encode()  # kept alive for the call
        desc = RenderDesc(width=width, height=height, shadow_method=method_bytes, oit=oit_bytes, ambient=ambient,
                          camera_filter=camera_filter, oit_clusters=oit_clusters,
                          camera_strand_step=camera_strand_step)
        out = _handle()
        self.lib.check(self.lib.hsRender(self._live(), C.byref(desc), C.byref(out)))
        return Image(self.lib, out.value)
