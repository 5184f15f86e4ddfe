"""The viewport preview, Blender side: Rendered shading (RenderEngine.view_update / view_draw) and
the overlay over Solid / Material Preview shading (a POST_VIEW draw handler). Thin glue over
core/viewport.py, which owns the worker threads and the library contexts.

The UI thread only exports (objects that depsgraph.updates names), computes the view's camera,
hands both to the session and uploads finished frames; it never waits on the library. Every
callback catches its exceptions and shows them in the header / console: nothing here may end the
Blender session. Version differences live in compat.py.

Lifetime: a session per engine instance (Rendered) or per 3D view area (overlay), in the registries
below. Leaving Rendered shading or switching engines frees the engine instance (__del__ ->
release_engine); closing or loading a file (load_pre), disabling or reloading the add-on
(unregister) close every session. Closing stops the worker and frees its context without the UI
thread waiting for it.
"""
import time
import traceback
import weakref

import bpy
import gpu
import numpy as np
from gpu_extras.batch import batch_for_shader

from . import compat
from .core import viewport as core_viewport
from .core.hair import HairData
from .export import particle_cache
from .export.scene import export_snapshot

STATS_PREFIX = "Hair Shadow"

# id(engine) -> EngineView, and area pointer -> OverlayView: every live session, for teardown and tests.
engine_views = {}
overlay_views = {}
# Published for tests and the benchmark (no other way to ask an engine instance what it drew).
draw_log = {"engine_draws": 0, "engine_uploads": 0, "overlay_draws": 0, "overlay_uploads": 0, "errors": [],
            "max_ms": {}, "uploads": []}  # max_ms: longest call per callback; uploads: (time, serial, full)


class _timed:
    """Records the longest run of a UI-thread callback in draw_log["max_ms"] (the benchmark's
    'time the UI thread spends in us')."""

    def __init__(self, name):
        self.name = name

    def __enter__(self):
        self.t0 = time.perf_counter()

    def __exit__(self, *exc):
        ms = (time.perf_counter() - self.t0) * 1000.0
        if ms > draw_log["max_ms"].get(self.name, 0.0):
            draw_log["max_ms"][self.name] = ms
        return False


def _log_error(where, exc):
    message = f"{STATS_PREFIX}: {where}: {type(exc).__name__}: {exc}"
    draw_log["errors"].append(message)
    del draw_log["errors"][:-20]
    print(message)
    traceback.print_exc()


# ---- what both modes share ----------------------------------------------------------------------

def dirty_objects(depsgraph):
    """(names of objects to re-export, whether everything must be re-exported) from the updates."""
    names, everything, data_blocks = set(), False, set()
    for update in depsgraph.updates:
        data = update.id
        if isinstance(data, bpy.types.Object):
            if update.is_updated_geometry or update.is_updated_transform or update.is_updated_shading:
                names.add(data.name)
        elif isinstance(data, (bpy.types.Mesh, bpy.types.Curves, bpy.types.ParticleSettings)):
            data_blocks.add(data.original.name_full if data.original is not None else data.name_full)
        elif isinstance(data, (bpy.types.Material, bpy.types.NodeTree)):
            everything = True  # a material reaches objects through slots and nodes: re-export all (rare)
    if data_blocks and not everything:
        # Edit mode, particle edit and sculpting update the data block (usually with its object):
        # name the objects using it.
        for obj in depsgraph.scene.objects:
            data = obj.data
            if data is not None and data.name_full in data_blocks:
                names.add(obj.name)
            elif any(ps.settings is not None and ps.settings.name_full in data_blocks
                     for ps in getattr(obj, "particle_systems", ())):
                names.add(obj.name)
    return names, everything


def view_request(context, scale=1.0):
    """core.viewport.ViewRequest for the region being drawn, and the key it was made from."""
    region, rv3d, space = context.region, context.region_data, context.space_data
    width, height = max(1, int(region.width * scale)), max(1, int(region.height * scale))
    window, view = rv3d.window_matrix, rv3d.view_matrix
    key = (region.width, region.height, scale, tuple(tuple(r) for r in window), tuple(tuple(r) for r in view))
    clip_start, clip_end = space.clip_start, space.clip_end
    scene_camera = context.scene.camera
    if rv3d.view_perspective == 'CAMERA' and scene_camera is not None and scene_camera.type == 'CAMERA':
        clip_start, clip_end = scene_camera.data.clip_start, scene_camera.data.clip_end
    camera = core_viewport.view_camera(np.array(window), np.array(view), rv3d.is_perspective, width, height,
                                       clip_start, clip_end)
    return key, core_viewport.ViewRequest(camera=camera, width=width, height=height, key=key)


# Uploading a frame. What costs is the new texture's memory, not the copy: on Mesa's llvmpipe
# (Blender 3.4.1 under Xvfb) creating an empty 1280x720 RGBA32F GPUTexture costs as much as one
# with data (~100 ms on an idle 2-core machine), four 1280x180 textures as much as one 1280x720;
# GPUTexture has no update method to reuse one. So a frame is uploaded as bands of at most
# BAND_BYTES, as many per draw as fit in UPLOAD_BUDGET_MS (at least one), and shown when all its
# bands are in (the previous frame stays up meanwhile; the draw asks for the next draw itself).
# RGBA16F halves the bytes: relative error <= 2^-11 (0.05 %) of each linear value, well under
# one 8-bit display level, and HDR values are kept. Measured in docs/VIEWPORT.md.
BAND_BYTES = 2 << 20
UPLOAD_BUDGET_MS = 10.0
RGBA_FORMAT = 'RGBA16F'


def frame_bands(height, width, texel_bytes=8):
    """[(y0, y1, a0, a1)]: band rows [y0, y1) of a top-down frame and the rows [a0, a1) its
    texture holds, one more on each side where the frame has it, so a linear filter at a band's
    edge reads the same neighbours as one whole texture would."""
    rows = max(1, min(height, BAND_BYTES // max(1, width * texel_bytes) - 2))
    return [(y0, min(height, y0 + rows), max(0, y0 - 1), min(height, y0 + rows + 1))
            for y0 in range(0, height, rows)]


class FrameTextures:
    """The GPU copies of the newest frame (made on the UI thread, where a GPU context exists), as
    bands (frame_bands): [(y0, y1, a0, a1, rgba texture, depth texture or None)]. `pending` is a
    newer frame whose upload is under way."""

    def __init__(self):
        self.serial = None
        self.bands = []
        self.frame = None
        self.pending = None  # (frame, rgba, depth, remaining bands, bands made)

    @property
    def rgba(self):
        return self.bands[0][4] if self.bands else None

    @property
    def uploading(self):
        return self.pending is not None

    def upload(self, frame, with_depth=False):
        """Goes on uploading the newest frame within the time budget; True when a new frame became
        the current one in this call. While `uploading`, the caller asks for another draw."""
        if frame is not None and frame.serial != self.serial and (self.pending is None
                                                                  or self.pending[0].serial != frame.serial):
            h, w = frame.rgba.shape[:2]
            rgba = np.ascontiguousarray(frame.rgba, dtype=np.float32)  # float32 C order: zero-copy Buffers
            depth = np.ascontiguousarray(frame.depth, dtype=np.float32) if with_depth else None
            texel_bytes = 8 if RGBA_FORMAT == 'RGBA16F' else 16
            self.pending = (frame, rgba, depth, frame_bands(h, w, texel_bytes), [])
        if self.pending is None:
            return False
        frame, rgba, depth, remaining, made = self.pending
        w = rgba.shape[1]
        started = time.perf_counter()
        while remaining:
            y0, y1, a0, a1 = remaining.pop(0)
            part = rgba[a0:a1]  # whole rows of a C-order array: contiguous, no copy
            texture = gpu.types.GPUTexture((w, a1 - a0), format=RGBA_FORMAT,
                                           data=gpu.types.Buffer('FLOAT', part.size, part))
            depth_texture = None
            if depth is not None:
                part = depth[a0:a1]
                depth_texture = gpu.types.GPUTexture((w, a1 - a0), format='R32F',
                                                     data=gpu.types.Buffer('FLOAT', part.size, part))
            made.append((y0, y1, a0, a1, texture, depth_texture))
            if (time.perf_counter() - started) * 1000.0 >= UPLOAD_BUDGET_MS:
                break
        if remaining:
            return False
        self.bands, self.pending = made, None
        self.serial, self.frame = frame.serial, frame
        return True


def _notifier(engine=None, area_pointer=None):
    """What the worker calls after a frame: the engine's tag_redraw through a weakref (it stops when
    Blender frees the engine), or for the overlay a flag the main-thread timer picks up."""
    if engine is not None:
        ref = weakref.ref(engine)

        def notify():
            target = ref()
            if target is None:
                return
            try:
                target.tag_redraw()
            except ReferenceError:
                pass
        return notify

    def notify_overlay():
        view = overlay_views.get(area_pointer)
        if view is not None:
            view.needs_redraw = True
    return notify_overlay


# ---- Rendered shading ---------------------------------------------------------------------------

class EngineView:
    def __init__(self, engine, settings):
        self.session = core_viewport.ViewportSession(settings, notify=_notifier(engine=engine))
        self.snapshot = None
        self.settings = settings
        self.view_key = None
        self.textures = FrameTextures()
        self.batch = None
        self.batch_key = None
        self.stats_text = None
        self.error = None
        self.last_export_ms = 0.0

    def close(self):
        self.session.close()


def _scene_settings(scene):
    return scene.hair_shadow.to_core_viewport()


def view_update(engine, context, depsgraph):
    with _timed("view_update"):
        _view_update(engine, context, depsgraph)


def _view_update(engine, context, depsgraph):
    try:
        view = engine_views.get(id(engine))
        scene = depsgraph.scene_eval
        settings = _scene_settings(scene)
        if view is None:
            view = engine_views[id(engine)] = EngineView(engine, settings)
            names, everything = set(), True
        else:
            names, everything = dirty_objects(depsgraph)
        started = time.perf_counter()
        snapshot = export_snapshot(depsgraph, view.snapshot, None if everything else names)
        view.last_export_ms = (time.perf_counter() - started) * 1000.0
        changed = (view.snapshot is None or snapshot.objects.keys() != view.snapshot.objects.keys()
                   or any(view.snapshot.objects[k] is not v for k, v in snapshot.objects.items())
                   or [core_viewport._key_light(l) for l in snapshot.lights]
                   != [core_viewport._key_light(l) for l in view.snapshot.lights]
                   or settings != view.settings)
        view.snapshot, view.settings = snapshot, settings
        if changed:
            view.session.update_scene(snapshot, settings)
        view.error = None
    except Exception as e:
        _log_error("view_update", e)
        if id(engine) in engine_views:
            engine_views[id(engine)].error = f"{type(e).__name__}: {e}"
        engine.tag_redraw()


def view_draw(engine, context, depsgraph):
    with _timed("view_draw"):
        _view_draw(engine, context, depsgraph)


def _view_draw(engine, context, depsgraph):
    try:
        view = engine_views.get(id(engine))
        if view is None:  # view_update failed before making one
            _view_update(engine, context, depsgraph)
            view = engine_views.get(id(engine))
            if view is None:
                return
        draw_log["engine_draws"] += 1
        scene = depsgraph.scene_eval
        key, request = view_request(context, scene.hair_shadow.viewport_scale)
        if key != view.view_key:
            view.view_key = key
            view.session.update_view(request)
        frame = view.session.latest()
        if view.textures.upload(frame):
            draw_log["engine_uploads"] += 1
            draw_log["uploads"].append((time.perf_counter(), frame.serial, frame.generation, frame.full))
            del draw_log["uploads"][:-200]
        if view.textures.uploading:
            engine.tag_redraw()  # the rest of the frame's bands in the next draws
        _draw_frame(engine, context, view, depsgraph.scene)
        _show_status(engine, view)
    except Exception as e:
        _log_error("view_draw", e)
        try:
            engine.update_stats("", f"{STATS_PREFIX} | Error: {type(e).__name__}: {e}")
        except Exception:
            pass


def _draw_frame(engine, context, view, scene):
    if view.textures.rgba is None or view.textures.frame.stats.get("empty"):
        return
    region = context.region
    shader = compat.image_shader()
    frame_height = view.textures.frame.rgba.shape[0]
    batch_key = (region.width, region.height, frame_height, tuple(b[:4] for b in view.textures.bands))
    if view.batch_key != batch_key:
        view.batch = []
        for y0, y1, a0, a1, _, _ in view.textures.bands:
            # Frame rows are top-down, region y bottom-up; the band's texture v runs from its row a0.
            top, bottom = region.height * (1.0 - y0 / frame_height), region.height * (1.0 - y1 / frame_height)
            v_top, v_bottom = (y0 - a0) / (a1 - a0), (y1 - a0) / (a1 - a0)
            view.batch.append(batch_for_shader(shader, 'TRIS', {
                "pos": ((0, bottom), (region.width, bottom), (region.width, top), (0, top)),
                "texCoord": ((0, v_bottom), (1, v_bottom), (1, v_top), (0, v_top))},
                indices=((0, 1, 2), (0, 2, 3))))
        view.batch_key = batch_key
    gpu.state.blend_set('ALPHA_PREMULT')  # the library's rgba is premultiplied
    engine.bind_display_space_shader(scene)
    shader.bind()
    for batch, band in zip(view.batch, view.textures.bands):
        shader.uniform_sampler("image", band[4])
        batch.draw(shader)
    engine.unbind_display_space_shader()
    gpu.state.blend_set('NONE')


def _status_text(session, frame, extra_error=None):
    text, error = session.status()
    error = extra_error or error
    if error:
        return f"{STATS_PREFIX} | Error: {error}"
    parts = [f"{STATS_PREFIX} | {text}"]
    if frame is not None and not frame.stats.get("empty"):
        s = frame.stats
        parts.append(f"{frame.rgba.shape[1]}x{frame.rgba.shape[0]}, shadows {s.get('shadow_ms', 0):.0f} ms "
                     f"({s.get('maps_reused', 0)} reused), camera {s.get('camera_ms', 0):.0f} ms")
    return " | ".join(parts)


def _show_status(engine, view):
    text = _status_text(view.session, view.textures.frame, view.error)
    if text != view.stats_text:
        view.stats_text = text
        engine.update_stats("", text)  # only from view_draw (Cycles: thread safety)


def release_engine(engine_id):
    view = engine_views.pop(engine_id, None)
    if view is not None:
        view.close()


# ---- the overlay over Solid / Material Preview ---------------------------------------------------

class OverlayView:
    def __init__(self, area_pointer, settings):
        self.session = core_viewport.ViewportSession(settings, notify=_notifier(area_pointer=area_pointer),
                                                     name="hairshadow-overlay", fill_depth=True)
        self.area_pointer = area_pointer
        self.snapshot = None
        self.settings = settings
        self.view_key = None
        self.textures = FrameTextures()
        self.needs_redraw = False
        self.needs_export = True
        self.dirty = set()
        self.everything = True
        self.hidden_curves = None  # the view's show_object_viewport_curves before we hid it
        self.wants_hidden_hair = False

    def close(self):
        self.session.close()


_overlay_shader = None
_pending_restore = []  # (area pointer, closed OverlayView) whose hidden hair the timer shows again


def overlay_shader():
    """A full-region quad writing our colour and depth (gl_FragDepth from the library's camera
    distance), depth-tested against Blender's scene depth."""
    global _overlay_shader
    if _overlay_shader is not None:
        return _overlay_shader
    info = gpu.types.GPUShaderCreateInfo()
    info.push_constant('FLOAT', 'p22')
    info.push_constant('FLOAT', 'p23')
    info.push_constant('FLOAT', 'depth_offset')
    info.push_constant('FLOAT', 'bias')
    info.push_constant('INT', 'perspective')
    info.push_constant('VEC4', 'band')  # the band's frame v range (top, bottom) and texture v range
    info.sampler(0, 'FLOAT_2D', 'image')
    info.sampler(1, 'FLOAT_2D', 'depth_image')
    iface = gpu.types.GPUStageInterfaceInfo("hair_shadow_overlay")
    iface.smooth('VEC2', 'uv')
    info.vertex_in(0, 'VEC2', 'pos')
    info.vertex_out(iface)
    info.fragment_out(0, 'VEC4', 'color')
    compat.shader_depth_write(info)
    info.vertex_source(
        # pos: x in NDC, y 0 at the band's top and 1 at its bottom
        "void main() {\n"
        "  float v = mix(band.x, band.y, pos.y);\n"
        "  uv = vec2(pos.x * 0.5 + 0.5, mix(band.z, band.w, pos.y));\n"
        "  gl_Position = vec4(pos.x, 1.0 - 2.0 * v, 0.0, 1.0);\n"
        "}")
    info.fragment_source(
        "void main() {\n"
        "  float d = texture(depth_image, uv).r;\n"
        "  vec4 c = texture(image, uv);\n"
        "  if (d > 1.0e9 || c.a <= 0.0) discard;\n"
        "  float z = -max(d - depth_offset, 1.0e-4) * (1.0 - bias);\n"
        "  float ndc = perspective != 0 ? (p22 * z + p23) / -z : p22 * z + p23;\n"
        "  gl_FragDepth = clamp(ndc * 0.5 + 0.5, 0.0, 1.0);\n"
        "  color = c;\n"
        "}\n")
    _overlay_shader = gpu.shader.create_from_info(info)
    return _overlay_shader


_overlay_batch = None


def _overlay_draw():
    with _timed("overlay_draw"):
        _overlay_draw_body()


def _overlay_draw_body():
    """POST_VIEW handler of every 3D view; draws only where the overlay is on and shading is not
    Rendered."""
    try:
        context = bpy.context
        area, space = context.area, context.space_data
        scene = context.scene
        if area is None or space is None or scene is None or not hasattr(scene, "hair_shadow"):
            return
        settings_group = scene.hair_shadow
        pointer = area.as_pointer()
        if not settings_group.viewport_overlay or space.shading.type == 'RENDERED':
            view = overlay_views.pop(pointer, None)
            if view is not None:
                view.close()
                _pending_restore.append((pointer, view))  # the timer restores the view's settings
            return
        view = overlay_views.get(pointer)
        if view is None:
            view = overlay_views[pointer] = OverlayView(pointer, _scene_settings(scene))
        draw_log["overlay_draws"] += 1
        view.wants_hidden_hair = settings_group.overlay_hide_blender_hair
        # The export runs in the timer (_poll_overlays): a draw callback must not evaluate the
        # depsgraph (it deadlocks in 3.4) nor change properties.
        key, request = view_request(context, settings_group.viewport_scale)
        if key != view.view_key:
            view.view_key = key
            view.session.update_view(request)
        frame = view.session.latest()
        if view.textures.upload(frame, with_depth=True):
            draw_log["overlay_uploads"] += 1
        if view.textures.uploading:
            view.needs_redraw = True  # the timer redraws the area for the next bands
        frame = view.textures.frame
        if frame is None or frame.stats.get("empty"):
            return
        # A frame for another view would sit misregistered over the scene: draw only a frame made
        # for this exact view (the image lags an orbit by one render).
        if frame.view.key != view.view_key:
            return
        _draw_overlay(context, view, frame)
    except Exception as e:
        _log_error("overlay", e)


def _draw_overlay(context, view, frame):
    global _overlay_batch
    shader = overlay_shader()
    if _overlay_batch is None:
        _overlay_batch = batch_for_shader(shader, 'TRIS', {"pos": ((-1, 1), (1, 1), (1, 0), (-1, 0))},
                                          indices=((0, 1, 2), (0, 2, 3)))
    P = context.region_data.window_matrix
    camera = frame.view.camera
    perspective = bool(context.region_data.is_perspective)
    depth_offset = 0.0
    if not perspective:  # the library's ortho camera sits behind the view by -near (view_camera)
        offset = np.asarray(camera.camera_to_world)[:3, 3] - np.linalg.inv(np.array(context.region_data.view_matrix))[:3, 3]
        depth_offset = float(np.linalg.norm(offset))
    gpu.state.depth_test_set('LESS_EQUAL')
    gpu.state.depth_mask_set(False)
    gpu.state.blend_set('ALPHA_PREMULT')
    shader.bind()
    shader.uniform_float("p22", P[2][2])
    shader.uniform_float("p23", P[2][3])
    shader.uniform_float("depth_offset", depth_offset)
    shader.uniform_float("bias", float(context.scene.hair_shadow.overlay_depth_bias))  # over Blender's strands
    shader.uniform_int("perspective", 1 if perspective else 0)
    frame_height = frame.rgba.shape[0]
    for y0, y1, a0, a1, rgba, depth in view.textures.bands:
        shader.uniform_float("band", (y0 / frame_height, y1 / frame_height,
                                      (y0 - a0) / (a1 - a0), (y1 - a0) / (a1 - a0)))
        shader.uniform_sampler("image", rgba)
        shader.uniform_sampler("depth_image", depth)
        _overlay_batch.draw(shader)
    gpu.state.blend_set('NONE')
    gpu.state.depth_test_set('NONE')


def _hide_blender_hair(space, view, hide):
    if hide and view.hidden_curves is None and hasattr(space, "show_object_viewport_curves"):
        view.hidden_curves = space.show_object_viewport_curves
        space.show_object_viewport_curves = False
    elif not hide:
        _restore_blender_hair(space, view)


def _restore_blender_hair(space, view):
    if view.hidden_curves is not None and hasattr(space, "show_object_viewport_curves"):
        space.show_object_viewport_curves = view.hidden_curves
    view.hidden_curves = None


def _on_depsgraph_update(scene, depsgraph):
    if not overlay_views:
        return
    try:
        names, everything = dirty_objects(depsgraph)
        for view in overlay_views.values():
            view.dirty |= names
            view.everything = view.everything or everything
            view.needs_export = True
    except Exception as e:
        _log_error("depsgraph update", e)


def _export_overlay(view):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    settings = _scene_settings(depsgraph.scene_eval)
    view.snapshot = export_snapshot(depsgraph, view.snapshot, None if view.everything else view.dirty)
    # Over Solid / Material Preview Blender draws the meshes: ours only cast shadows, so the
    # overlay's image is the hair alone (Blender's depth hides it behind meshes).
    for item in view.snapshot.objects.values():
        if not isinstance(item, HairData):
            item.visible_camera = False
    view.settings = settings
    view.needs_export, view.dirty, view.everything = False, set(), False
    view.session.update_scene(view.snapshot, settings)


def _poll_overlays():
    with _timed("overlay_timer"):
        return _poll_overlays_body()


def _poll_overlays_body():
    """Main-thread timer: exports for overlays that need it, hides Blender's hair display where
    asked, redraws the 3D views whose overlay got a new frame (the worker may not touch bpy), and
    closes overlays whose area is gone."""
    try:
        if overlay_views or _pending_restore:
            live = {}
            for window in bpy.context.window_manager.windows:
                for area in window.screen.areas:
                    if area.type == 'VIEW_3D':
                        live[area.as_pointer()] = area
            for pointer, closed in _pending_restore:
                if pointer in live:
                    _restore_blender_hair(live[pointer].spaces.active, closed)
            _pending_restore.clear()
            for pointer in list(overlay_views):
                area = live.get(pointer)
                view = overlay_views[pointer]
                if area is None:
                    overlay_views.pop(pointer).close()
                    continue
                if view.needs_export:
                    _export_overlay(view)
                _hide_blender_hair(area.spaces.active, view, view.wants_hidden_hair)
                if view.needs_redraw:
                    view.needs_redraw = False
                    area.tag_redraw()
    except Exception as e:
        _log_error("overlay timer", e)
    return 0.05


def close_all():
    for view in list(engine_views.values()):
        view.close()
    engine_views.clear()
    for view in list(overlay_views.values()):
        view.close()
    overlay_views.clear()


def live_sessions():
    return [v.session for v in list(engine_views.values()) + list(overlay_views.values())]


@bpy.app.handlers.persistent
def _on_load_pre(*args):
    close_all()


# ---- the header toggle ---------------------------------------------------------------------------

def draw_header_toggle(self, context):
    scene = context.scene
    if scene is None or scene.render.engine != "HAIR_SHADOW" or not hasattr(scene, "hair_shadow"):
        return
    shading = context.space_data.shading.type if context.space_data else None
    if shading == 'RENDERED':
        return
    self.layout.prop(scene.hair_shadow, "viewport_overlay", text="", icon='OUTLINER_DATA_CURVES'
                     if hasattr(bpy.types, "Curves") else 'PARTICLES', toggle=True)


_handle = None


def _find_particle_layout():
    particle_cache.particle_system_layout()
    return None


def register():
    global _handle
    _handle = bpy.types.SpaceView3D.draw_handler_add(_overlay_draw, (), 'WINDOW', 'POST_VIEW')
    bpy.types.VIEW3D_HT_header.append(draw_header_toggle)
    bpy.app.handlers.depsgraph_update_post.append(_on_depsgraph_update)
    bpy.app.handlers.load_pre.append(_on_load_pre)
    bpy.app.timers.register(_poll_overlays, first_interval=0.05, persistent=True)
    # The particle export's struct offsets, found on the main thread before a render thread needs them.
    bpy.app.timers.register(_find_particle_layout, first_interval=0.2)


def unregister():
    global _handle, _overlay_shader, _overlay_batch
    close_all()
    for timer in (_poll_overlays, _find_particle_layout):
        if bpy.app.timers.is_registered(timer):
            bpy.app.timers.unregister(timer)
    for handlers, fn in ((bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update),
                         (bpy.app.handlers.load_pre, _on_load_pre)):
        for h in [h for h in handlers if getattr(h, "__name__", "") == fn.__name__]:
            handlers.remove(h)
    bpy.types.VIEW3D_HT_header.remove(draw_header_toggle)
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, 'WINDOW')
        _handle = None
    _overlay_shader = _overlay_batch = None
