"""The engine's settings as plain values, and the names the library accepts. No bpy.

properties.py builds its Blender enums and ranges from these tables, so the UI, the exporter and
the library never disagree about a name.
"""
from dataclasses import dataclass

# (identifier the library takes, UI name, description)
METHODS = (
    ("dc", "Density Clustering", "K depth clusters per texel (Mertens et al. 2004): the default"),
    ("dc-fused", "Density Clustering (fused)", "The same model with the spread from second moments: one pass fewer"),
    ("exact", "Exact", "Every fragment sorted per texel: the reference, slow and memory hungry"),
    ("uniform", "Uniform Bins", "N equal depth bins between each texel's nearest and farthest fragment"),
    ("osm", "Opacity Shadow Maps", "N slices over the casters' whole depth range"),
    ("dom", "Deep Opacity Maps", "Front depth, then K layers behind it"),
    ("depth", "Depth Map", "A plain depth shadow map with 2x2 PCF: no partial shadowing by hair"),
)
BACKENDS = (
    ("auto", "Auto", "The best backend this library has (today the CPU)"),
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

# Library parameter ranges (README "Parameters"); the UI uses the same bounds.
SHADOW_RESOLUTION_RANGE = (8, 16384)
CLUSTERS_RANGE = (1, 8)


@dataclass
class RenderSettings:
    """Everything a render needs besides the scene. Defaults suit a freshly groomed particle system."""
    method: str = "dc"
    backend: str = "auto"
    shadow_resolution: int = 1024
    clusters: int = 4              # K for dc / dc-fused
    uniform_bins: int = 8          # N for uniform
    osm_slices: int = 64           # N for osm
    dom_layers: int = 4            # K for dom
    kernel_width: float = 0.75     # shadow softness: strand prefilter sigma in shadow texels
    opacity_scale: float = 1.0     # multiplies every strand's opacity
    receiver_bias: float = 0.002
    oit: str = "clustered"
    oit_clusters: int = 4
    ambient: float = 0.05          # fraction of the unshadowed colour added everywhere
    camera_filter: float = 0.5     # strand prefilter sigma in image pixels
    threads: int = 0               # 0 = all cores
    memory_limit_mb: int = 4096

    # Which fields go to hsContextSet{Int,Float}, under the library's own names.
    INT_PARAMS = ("shadow_resolution", "clusters", "uniform_bins", "osm_slices", "dom_layers", "threads",
                  "memory_limit_mb")
    FLOAT_PARAMS = ("kernel_width", "opacity_scale", "receiver_bias")

    def validate(self):
        """Raises ValueError for names the library does not know (before any native call)."""
        for value, names, what in ((self.method, METHOD_NAMES, "method"), (self.backend, BACKEND_NAMES, "backend"),
                                   (self.oit, OIT_NAMES, "OIT mode")):
            if value not in names:
                raise ValueError(f"unknown {what} '{value}' (valid: {', '.join(names)})")

    def apply(self, context):
        """Sets the context parameters (the library range-checks them and raises HSError)."""
        for name in self.INT_PARAMS:
            context.set_int(name, getattr(self, name))
        for name in self.FLOAT_PARAMS:
            context.set_float(name, getattr(self, name))
