"""The engine's settings as plain values, and the names the library accepts. No bpy.

Numeric settings take their defaults and ranges from the library's own parameter table
(hsGetParameterInfo, via native.Library.parameters), read when first needed; properties.py builds
its Blender properties from the same rows, so the UI, the exporter and the library never disagree.
Only the enums below (names the library takes as strings) are listed here.
"""
from dataclasses import dataclass, field

from .. import native

# (identifier the library takes, UI name, description)
METHODS = (
    ("dc", "Density Clustering", "K depth clusters per texel (Mertens et al. 2004): the default"),
    ("dc-fused", "Density Clustering (fused)", "The same model with the spread from second moments: one pass fewer"),
    ("exact", "Exact", "Every fragment sorted per texel: the reference, slow and memory hungry"),
    ("uniform", "Uniform Bins", "N equal depth bins between each texel's nearest and farthest fragment"),
    ("osm", "Opacity Shadow Maps", "N slices over the casters' whole depth range"),
    ("dom", "Deep Opacity Maps", "Front depth, then K layers behind it"),
    ("depth", "Depth Map", "A plain depth shadow map with 2x2 PCF: no partial shadowing by hair"),
    ("dc-plus", "Density Clustering+", "8 Gaussian depth clusters from weight quantiles, with occupancy bits: "
                                       "64 B per texel, several times more accurate than dc"),
) + (
    # The literature's baselines, to compare against: the library builds them on the CPU (occ also on
    # Vulkan), and shades their lookups on the CPU.
    ("occ", "Baseline: Occupancy Maps", "Occupancy bits and slabs per texel (Sintorn & Assarsson 2009)"),
    ("avsm", "Baseline: Adaptive Volumetric", "8 (depth, transmittance) nodes per texel (Salvi et al. 2010); CPU only"),
    ("moments", "Baseline: Moment Shadow Maps", "Power moments of depth, MBOIT bounds (Munstermann et al. 2018); CPU only"),
    ("fom", "Baseline: Fourier Opacity Maps", "Fourier series of the hair density (Jansen & Bavoil 2010); CPU only"),
)
BASELINE_METHODS = ("occ", "avsm", "moments", "fom")
BACKENDS = (
    ("auto", "Auto", "A discrete, else an integrated GPU through Vulkan where available; else the CPU"),
    ("cpu", "CPU", "The CPU reference backend"),
    ("vulkan", "Vulkan", "Vulkan compute, where the library has it (a render reports it unsupported otherwise)"),
)
OIT_MODES = (
    ("clustered", "Clustered", "Eye-space density clustering of each pixel's hair fragments (fast)"),
    ("sorted", "Sorted", "Every pixel's fragments sorted: the reference blending"),
)

METHOD_NAMES = tuple(m[0] for m in METHODS)
BACKEND_NAMES = tuple(b[0] for b in BACKENDS)
OIT_NAMES = tuple(o[0] for o in OIT_MODES)

# The library parameters the add-on exposes, under the library's names: the context's
# (hsContextSet{Int,Float}) and the render's (HSRenderDesc fields).
CONTEXT_PARAMS = ("shadow_resolution", "clusters", "uniform_bins", "osm_slices", "dom_layers", "kernel_width",
                  "opacity_scale", "receiver_bias", "threads", "memory_limit_mb") + (
                  "dcplus_clusters", "dcplus_init", "dcplus_init_slices", "dcplus_lloyd_steps",
                  "dcplus_reconstruction", "dcplus_storage", "dcplus_occupancy")
# dc-plus's settings, shown when it is the method (ui.py).
DCPLUS_PARAMS = CONTEXT_PARAMS[-7:]
# The context parameters whose values are named choices (hsGetParameterChoices): held and offered
# (an enum in the UI) by name, set in the library as the number of that name.
CHOICE_PARAMS = ("dcplus_init", "dcplus_reconstruction", "dcplus_storage", "dcplus_occupancy")
RENDER_PARAMS = ("oit_clusters", "ambient", "camera_filter")


def parameter(name, lib=None):
    """The library's table row (native.Parameter) for `name`, a context or render parameter.
    Loads the library if needed (NativeLibraryError with a clear message where it cannot)."""
    lib = lib or native.load()
    table = native.ParameterTable.RENDER if name in RENDER_PARAMS else native.ParameterTable.CONTEXT
    return lib.parameters(table)[name]


def _library_default(name):
    return field(default_factory=lambda: parameter(name).default)


def _library_choice_default(name):
    return field(default_factory=lambda: parameter(name).choice_name(parameter(name).default))


@dataclass
class RenderSettings:
    """Everything a render needs besides the scene. Numeric defaults are the library's."""
    method: str = "dc"
    backend: str = "auto"
    shadow_resolution: int = _library_default("shadow_resolution")
    clusters: int = _library_default("clusters")            # K for dc / dc-fused
    uniform_bins: int = _library_default("uniform_bins")    # N for uniform
    osm_slices: int = _library_default("osm_slices")        # N for osm
    dom_layers: int = _library_default("dom_layers")        # K for dom
    dcplus_clusters: int = _library_default("dcplus_clusters")  # dc-plus's choices (the library's table)
    dcplus_init: str = _library_choice_default("dcplus_init")  # CHOICE_PARAMS: by name
    dcplus_init_slices: int = _library_default("dcplus_init_slices")
    dcplus_lloyd_steps: int = _library_default("dcplus_lloyd_steps")
    dcplus_reconstruction: str = _library_choice_default("dcplus_reconstruction")
    dcplus_storage: str = _library_choice_default("dcplus_storage")
    dcplus_occupancy: str = _library_choice_default("dcplus_occupancy")
    kernel_width: float = _library_default("kernel_width")  # shadow softness in shadow texels
    opacity_scale: float = _library_default("opacity_scale")
    receiver_bias: float = _library_default("receiver_bias")
    oit: str = "clustered"
    oit_clusters: int = _library_default("oit_clusters")
    ambient: float = _library_default("ambient")
    camera_filter: float = _library_default("camera_filter")
    threads: int = _library_default("threads")
    memory_limit_mb: int = _library_default("memory_limit_mb")

    def validate(self):
        """Raises ValueError for names the library does not know (before any native call)."""
        for value, names, what in ((self.method, METHOD_NAMES, "method"), (self.backend, BACKEND_NAMES, "backend"),
                                   (self.oit, OIT_NAMES, "OIT mode")):
            if value not in names:
                raise ValueError(f"unknown {what} '{value}' (valid: {', '.join(names)})")
        for name in CHOICE_PARAMS:
            parameter(name).choice_value(getattr(self, name))  # ValueError naming the valid ones

    def apply(self, context):
        """Sets the context parameters (the library range-checks them and raises HSError)."""
        for name in CONTEXT_PARAMS:
            if name in CHOICE_PARAMS:
                context.set_int(name, parameter(name, context.lib).choice_value(getattr(self, name)))
            elif parameter(name, context.lib).type == native.ParameterType.INT:
                context.set_int(name, getattr(self, name))
            else:
                context.set_float(name, getattr(self, name))
