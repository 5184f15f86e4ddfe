"""Scene builders and utilities for the tests that run inside Blender. Scenes are small on purpose
(the machine is shared): 160x120 images, 256-texel shadow maps, a few thousand strands."""
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import bpy
import numpy as np
from bpy_extras.object_utils import world_to_camera_view
from mathutils import Vector

TESTS_DIR = Path(__file__).resolve().parents[1]
REPO = TESTS_DIR.parents[1]
ADDON_DIR = REPO / "addon"
ADDON = "hair_shadow"
ENGINE = "HAIR_SHADOW"

sys.path.insert(0, str(TESTS_DIR))
import exr  # noqa: E402  (tests/addon/exr.py: a minimal EXR reader)


# ---- scenes -------------------------------------------------------------------------------------

def new_scene(width=160, height=120, shadow_resolution=256):
    """An empty scene rendering with our engine, transparent film, Standard view transform."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = ENGINE
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    scene.view_settings.view_transform = 'Standard'
    scene.hair_shadow.shadow_resolution = shadow_resolution
    scene.view_layers[0].use_pass_z = True
    return scene


def link(obj):
    bpy.context.scene.collection.objects.link(obj)
    return obj


def look_at(obj, target):
    direction = Vector(target) - obj.location
    obj.rotation_euler = direction.to_track_quat('-Z', 'Y').to_euler()


def add_camera(location=(0.0, -6.0, 0.0), target=(0.0, 0.0, 0.0), lens=50.0, **settings):
    data = bpy.data.cameras.new("Camera")
    data.lens = lens
    for key, value in settings.items():
        setattr(data, key, value)
    camera = link(bpy.data.objects.new("Camera", data))
    camera.location = location
    look_at(camera, target)
    bpy.context.scene.camera = camera
    return camera


def add_light(kind='SUN', location=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), energy=None, name=None, **settings):
    data = bpy.data.lights.new(name or kind.title(), kind)
    data.energy = energy if energy is not None else (3.0 if kind == 'SUN' else 500.0)
    for key, value in settings.items():
        setattr(data, key, value)
    light = link(bpy.data.objects.new(name or kind.title(), data))
    light.location = location
    look_at(light, target)
    return light


def add_hair_emitter(parents=200, children=0, render_children=None, hair_length=0.5, display_step=2,
                     render_step=2, location=(0.0, 0.0, 0.0), radius=1.0, name="Emitter", seed=1):
    """A UV sphere with a hair particle system (interpolated children when children > 0)."""
    bpy.ops.mesh.primitive_uv_sphere_add(radius=radius, location=location, segments=24, ring_count=12)
    obj = bpy.context.object
    obj.name = name
    obj.modifiers.new("Hair", 'PARTICLE_SYSTEM')
    psys = obj.particle_systems[0]
    psys.seed = seed
    s = psys.settings
    s.type = 'HAIR'
    s.count = parents
    s.hair_length = hair_length
    s.display_step = display_step
    s.render_step = render_step
    if children:
        s.child_type = 'INTERPOLATED'
        from hair_shadow import compat
        compat.set_child_counts(s, children, render_children if render_children is not None else children)
    return obj


def hair_material(obj, opacity=0.5, build=None):
    """Appends a material to obj; build(material, tree) may shape its nodes."""
    material = bpy.data.materials.new("HairMaterial")
    material.use_nodes = True
    material.hair_shadow.opacity = opacity
    if build is not None:
        build(material, material.node_tree)
    obj.data.materials.append(material)
    return material


def evaluated(obj):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return depsgraph, obj.evaluated_get(depsgraph)


# ---- references, computed the plain way (independent of the add-on's vectorised code) --------------

def co_hair_reference(obj_eval, psys, first, count, per_strand):
    """Per strand, the co_hair points up to the last non-zero one, as lists."""
    strands = []
    for p in range(first, first + count):
        pts = [tuple(psys.co_hair(object=obj_eval, particle_no=p, step=s)) for s in range(per_strand)]
        while pts and pts[-1] == (0.0, 0.0, 0.0):
            pts.pop()
        if len(pts) >= 2:
            strands.append(pts)
    return strands


# ---- rendering and results ----------------------------------------------------------------------------

def render():
    bpy.ops.render.render()
    return bpy.data.images["Render Result"]


def save_exr(path):
    """Saves the last render as a 32-bit ZIP multilayer EXR (every pass)."""
    settings = bpy.context.scene.render.image_settings
    settings.file_format = 'OPEN_EXR_MULTILAYER'
    settings.color_depth = '32'
    settings.exr_codec = 'ZIP'
    bpy.data.images["Render Result"].save_render(str(path))
    return exr.read(str(path))


def render_passes(tmpdir):
    """Renders and returns {pass channel name: (h, w) array} from the multilayer EXR."""
    render()
    return save_exr(Path(tmpdir) / "passes.exr")


def pixel_of(point, scene=None, camera=None):
    """Blender's own projection of a world point to (x, y) pixel coordinates, y down from the top
    (the library's image order), pixel centres at +0.5."""
    scene = scene or bpy.context.scene
    camera = camera or scene.camera
    ndc = world_to_camera_view(scene, camera, Vector(point))
    w = scene.render.resolution_x * scene.render.resolution_percentage // 100
    h = scene.render.resolution_y * scene.render.resolution_percentage // 100
    x, y = ndc.x * w, (1.0 - ndc.y) * h
    if not (0.0 <= x < w and 0.0 <= y < h and ndc.z > 0.0):
        raise AssertionError(f"test setup: {tuple(point)} projects outside the frame ({x:.1f}, {y:.1f})")
    return x, y


def last_frame():
    from hair_shadow import final_render
    return final_render.last_frame


# ---- Blender subprocesses -------------------------------------------------------------------------------

class UserFolders:
    """Throwaway BLENDER_USER_SCRIPTS / BLENDER_USER_CONFIG with the add-on linked in."""

    def __init__(self):
        self.root = Path(tempfile.mkdtemp(prefix="hairshadow-user-"))
        self.scripts = self.root / "scripts"
        self.config = self.root / "config"
        (self.scripts / "addons").mkdir(parents=True)
        self.config.mkdir()
        os.symlink(ADDON_DIR / ADDON, self.scripts / "addons" / ADDON)

    def env(self, **extra):
        env = dict(os.environ, BLENDER_USER_SCRIPTS=str(self.scripts), BLENDER_USER_CONFIG=str(self.config))
        # Debian's Blender embeds the system Python and finds its home through `python3` on PATH: a
        # PATH-first pyenv/venv python would give it a stdlib without dist-packages (no NumPy).
        env["PATH"] = "/usr/bin:" + env.get("PATH", "")
        env.update({k: str(v) for k, v in extra.items()})
        return env

    def cleanup(self):
        shutil.rmtree(self.root, ignore_errors=True)


def run_blender(args, folders, timeout=300, **env):
    """Runs Blender (the binary running these tests) in the background; returns CompletedProcess."""
    cmd = [bpy.app.binary_path, "-b", *args]
    return subprocess.run(cmd, env=folders.env(**env), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, timeout=timeout)


def rss_kb():
    """Resident set size of this process (VmRSS from /proc/self/status), in kB."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def region_mean(image, center, radius=2):
    """Mean of an (h, w) image in a square around pixel (x, y) top-down."""
    x, y = int(center[0]), int(center[1])
    return float(np.mean(image[max(0, y - radius):y + radius + 1, max(0, x - radius):x + radius + 1]))
