"""The viewport preview's engine room: one worker thread per 3D view owning one persistent library
context, fed by the UI thread with scene snapshots and view changes. No bpy.

Threads:
- The UI thread (Blender's) calls `update_scene`, `update_view`, `latest`, `status` and `close`.
  None of them waits on the library: they store the newest request under a short lock, bump a
  generation number and call hsContextCancel on the frame in flight (safe from any thread).
- The worker owns the context (created, used and released on the worker only). For each new
  generation it applies what changed since the frame it last rendered (objects added, updated or
  removed by key, lights updated by index, the camera), then renders progressively: a coarse frame,
  then the full frame. The coarse frame's cost is held near a budget (ViewportOptions) from the
  last coarse frame's measured cost: it draws every n-th strand (HSRenderDesc.camera_strand_step;
  the camera view costs per fragment, and a thin strand makes a few fragments at any image size)
  at a fraction of the image size and, while maps must be rebuilt, builds them at a lower shadow
  resolution, each chosen the same way. The context keeps every light's visibility map between
  frames (hsContextUpdate*, HSRenderStats.maps_reused), so an orbit re-runs only the camera view.
  A newer request cancels the frame in flight (hsContextCancel); a frame whose generation is stale
  when it finishes is dropped, checked under the lock that publishes it, so a stale frame is never
  shown. Each frame's stats say where its time went (the session's Python work, the library's
  stages from hsImageGetTimings, the wait for a cancelled frame). After publishing a frame the
  worker calls `notify()` (the add-on passes a weakref-guarded engine.tag_redraw).

Snapshots: `SceneSnapshot.objects` maps a stable key (object name, instance id, system) to a
core HairData or MeshData; the exporter reuses the same Python object for an unchanged key, and the
worker compares by identity, so only re-exported objects reach the library again.
"""
import threading
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

from .. import native
from .hair import HairData
from .settings import DCPLUS_PARAMS
from .scene import BLACK, CameraData


# ---- the viewport camera ------------------------------------------------------------------------

SENSOR_MM = 36.0


def view_camera(window_matrix, view_matrix, is_perspective, width, height, clip_start, clip_end):
    """CameraData reproducing a RegionView3D's projection (user perspective, user ortho, camera view
    with zoom, pan and shift): matrices are 4x4 row-major (mathutils order). Measured on 3.4.1 to
    match window_matrix to 2.4e-7 (../shared/research/viewport-blender.md, section 5)."""
    P = np.asarray(window_matrix, dtype=np.float64).reshape(4, 4)
    camera_to_world = np.linalg.inv(np.asarray(view_matrix, dtype=np.float64).reshape(4, 4))
    aspect = float(height) / float(width)
    if is_perspective:
        return CameraData(camera_to_world=camera_to_world, type=native.CameraType.PERSPECTIVE,
                          sensor_fit=native.SensorFit.HORIZONTAL, lens_mm=float(P[0, 0] * SENSOR_MM / 2.0),
                          sensor_width_mm=SENSOR_MM, sensor_height_mm=SENSOR_MM * aspect,
                          shift_x=float(P[0, 2] / 2.0), shift_y=float(P[1, 2] / 2.0 * aspect),
                          clip_start=float(clip_start), clip_end=float(clip_end))
    # User ortho views clip from a negative near plane (-far/2, as Cycles): move the origin back
    # along the view's +Z by that much and clip from just in front of it.
    near = (P[2, 3] + 1.0) / P[2, 2]
    far = (P[2, 3] - 1.0) / P[2, 2]
    near, far = min(near, far), max(near, far)
    moved = camera_to_world.copy()
    if near < 0.0:
        moved[:3, 3] += moved[:3, 2] * (-near)
        clip = (1e-3, far - near)
    else:
        clip = (max(near, 1e-3), far)
    return CameraData(camera_to_world=moved, type=native.CameraType.ORTHOGRAPHIC,
                      sensor_fit=native.SensorFit.HORIZONTAL, ortho_scale=float(2.0 / P[0, 0]),
                      sensor_width_mm=SENSOR_MM, sensor_height_mm=SENSOR_MM * aspect,
                      shift_x=float(-P[0, 3] / 2.0), shift_y=float(-P[1, 3] / 2.0 * aspect),
                      clip_start=float(clip[0]), clip_end=float(clip[1]))


# ---- requests and frames ------------------------------------------------------------------------

@dataclass
class SceneSnapshot:
    objects: dict = field(default_factory=dict)   # key -> HairData | MeshData (identity = unchanged)
    lights: list = field(default_factory=list)    # [LightData]
    warnings: list = field(default_factory=list)

    @property
    def hair_count(self):
        return sum(1 for o in self.objects.values() if isinstance(o, HairData) and o.strand_count)


@dataclass
class ViewRequest:
    camera: CameraData
    width: int
    height: int
    key: object = None        # what the UI thread made it from (compared to find a misregistered frame)


@dataclass
class ViewportFrame:
    serial: int               # increases with every published frame
    generation: int           # the request generation it shows
    full: bool                # False: the coarse pass
    rgba: np.ndarray          # (h, w, 4) float32 premultiplied, rows top to bottom
    depth: np.ndarray         # (h, w) float32 camera z distance, 1e10 where nothing
    stats: dict
    view: ViewRequest
    finished: float           # time.perf_counter() when published


@dataclass
class ViewportOptions:
    # The coarse pass is chosen from the last coarse pass's measured cost so that its camera view
    # (everything but the map builds) takes about `coarse_budget_ms`. Two knobs: the strand step
    # (the camera view draws every n-th strand, n times as wide: its cost is per fragment, and a
    # thin strand makes a few fragments at any image size, so a smaller image alone stops paying
    # off), within [1, max_coarse_strand_step]; and, once the step is at an end, the divider of
    # each image side, within [min_coarse_divider, max_coarse_divider] (sides of 8 px or more).
    # The first coarse pass, before any measurement, uses coarse_divider and coarse_strand_step.
    coarse_budget_ms: float = 80.0
    coarse_divider: float = 4.0
    min_coarse_divider: float = 2.0
    max_coarse_divider: float = 8.0
    coarse_strand_step: float = 4.0
    max_coarse_strand_step: float = 32.0
    # While maps are rebuilt, the coarse pass builds its own at a lower resolution, chosen the same
    # way from the last coarse build's cost (`coarse_shadow_budget_ms` for all lights together),
    # starting at shadow_resolution / coarse_shadow_divider, within [min_coarse_shadow,
    # shadow_resolution / 2] and a multiple of 16 texels (the maps are cached by resolution).
    coarse_shadow_budget_ms: float = 120.0
    coarse_shadow_divider: int = 4
    min_coarse_shadow: int = 64
    # A map's cost has the same floor as the camera view's (a few texels per segment at any map
    # size), so the coarse map is cast by a stand-in of each hair object with every n-th strand
    # (shadow_proxy_hair), each standing for n; 1 casts the coarse map with every strand.
    coarse_shadow_strand_step: int = 4
    adaptive: bool = True             # False: the fixed dividers above, whatever the cost


# How far one measurement moves the coarse size: time grows with the side (fragments of thin
# lines) to the side squared (pixels), so a side scaled by (t / budget) ** 0.75 converges in both
# regimes without overshooting into oscillation; one step changes the side by at most 2x.
_ADAPT_EXPONENT = 0.75
_ADAPT_STEP = 2.0


def adapt_divider(divider, measured_ms, budget_ms, lo, hi):
    """The next coarse divider (of each side) after a coarse pass that cost `measured_ms` at `divider`."""
    if not (measured_ms > 0.0) or not (budget_ms > 0.0):
        return min(hi, max(lo, divider))
    ratio = min(_ADAPT_STEP, max(1.0 / _ADAPT_STEP, (measured_ms / budget_ms) ** _ADAPT_EXPONENT))
    return min(hi, max(lo, divider * ratio))


def adapt_coarse(divider, step, measured_ms, budget_ms, options):
    """(divider, strand step) of the next coarse pass after one that cost `measured_ms`: the step
    first (the cost is about proportional to the strands drawn: scaled by t / budget, at most 4x a
    step), then the image divider once the step is at an end."""
    o = options
    if not (measured_ms > 0.0) or not (budget_ms > 0.0):
        return divider, step
    ratio = min(4.0, max(0.25, measured_ms / budget_ms))
    new_step = min(o.max_coarse_strand_step, max(1.0, step * ratio))
    if new_step != step * ratio:  # the step hit an end: what is left goes to the image size
        left = (step * ratio) / new_step
        divider = adapt_divider(divider, left * budget_ms, budget_ms, o.min_coarse_divider, o.max_coarse_divider)
    return divider, new_step


def _key_light(light):
    return (light.type, tuple(light.position), tuple(light.direction), tuple(light.color), light.power,
            light.shadow_resolution, light.softness, light.spot_size, light.spot_blend, light.angle, light.size)


class ViewportSession:
    """One viewport's worker and library context. `notify` is called on the worker after each new
    frame and status change (it must be cheap and thread-safe: tag_redraw)."""

    def __init__(self, settings, notify=None, options=None, lib=None, name="hairshadow-viewport", fill_depth=False):
        settings.validate()
        self._lock = threading.Condition()
        self._settings = settings
        self._scene = None
        self._view = None
        self._generation = 0
        self._closed = False
        self._notify = notify
        self._options = options or ViewportOptions()
        self._fill_depth = fill_depth
        self._lib = lib
        self._frame = None
        self._serial = 0
        self._status = "Starting"
        self._error = None
        self._ctx = None                 # the worker's; read by cancel() under _ctx_lock
        self._ctx_lock = threading.Lock()
        self._requested_at = time.perf_counter()  # the newest request's time (UI thread), under _lock
        self._rendering = False          # the worker is inside hsRender, under _lock
        self._cancel_asked_at = None     # when a request cancelled the frame in flight, under _lock
        self.cancel_waits_ms = []        # per cancelled frame: from the cancelling request to its return
        self._coarse_divider = float(self._options.coarse_divider)   # the worker's
        self._coarse_step = float(self._options.coarse_strand_step)  # the worker's
        self._coarse_shadow = None       # the worker's: the last coarse map resolution chosen
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    # ---- the UI thread's side (never waits on the library) ---------------------------------

    def update_scene(self, snapshot, settings=None):
        with self._lock:
            self._scene = snapshot
            if settings is not None:
                self._settings = settings
            self._bump()

    def update_view(self, view):
        with self._lock:
            self._view = view
            self._bump()

    def _bump(self):
        self._generation += 1
        self._requested_at = time.perf_counter()
        if self._rendering and self._cancel_asked_at is None:
            self._cancel_asked_at = self._requested_at
        self._status, self._error = "Updating", None  # an error stays until the next request
        self._lock.notify_all()
        self._cancel_in_flight()

    def _cancel_in_flight(self):
        # Never blocks: while the worker creates or releases its context, it is not rendering.
        if self._ctx_lock.acquire(blocking=False):
            try:
                if self._ctx is not None:
                    self._ctx.cancel()
            except Exception:
                pass
            finally:
                self._ctx_lock.release()

    def latest(self):
        """The newest published ViewportFrame, or None."""
        with self._lock:
            return self._frame

    def status(self):
        """(text, error or None) for the header."""
        with self._lock:
            return self._status, self._error

    @property
    def generation(self):
        with self._lock:
            return self._generation

    def close(self):
        """Stops the worker: it cancels the frame in flight, releases the context and ends. Does not
        join (the UI thread never waits); `join()` is for tests and shutdown."""
        with self._lock:
            self._closed = True
            self._notify = None
            self._lock.notify_all()
        self._cancel_in_flight()

    def join(self, timeout=None):
        self._thread.join(timeout)
        return not self._thread.is_alive()

    @property
    def alive(self):
        return self._thread.is_alive()

    # ---- the worker ---------------------------------------------------------------------------

    def _set_status(self, text, error=None):
        with self._lock:
            self._status, self._error = text, error
            notify = self._notify
        if notify is not None:
            try:
                notify()
            except Exception:
                pass

    def _run(self):
        state = _WorkerState()
        done = 0
        try:
            while True:
                with self._lock:
                    while not self._closed and (self._generation == done or self._scene is None or self._view is None):
                        self._lock.wait()
                    if self._closed:
                        return
                    generation, scene, view, settings = self._generation, self._scene, self._view, self._settings
                    requested = self._requested_at
                try:
                    self._render_generation(state, generation, scene, view, settings, requested)
                except native.HSError as e:
                    if e.status != native.Status.CANCELLED:
                        self._set_status("Error", str(e))
                        state.reset_after_error(self)
                except Exception as e:  # a bug of ours or bad input: shown in the header, never fatal
                    traceback.print_exc()
                    self._set_status("Error", f"{type(e).__name__}: {e}")
                    state.reset_after_error(self)
                done = generation
        finally:
            self._release(state)

    def _stale(self, generation):
        with self._lock:
            return self._closed or self._generation != generation

    def _release(self, state):
        with self._ctx_lock:
            ctx, self._ctx = self._ctx, None
        if ctx is not None:
            try:
                ctx.release()
            except Exception:
                traceback.print_exc()
        state.__init__()

    def _ensure_context(self, state, settings):
        if self._ctx is not None and state.backend == settings.backend:
            return self._ctx
        self._release(state)
        # Created here, on the worker that uses it: one thread per context, as hairshadow.h asks.
        ctx = native.Context(settings.backend, self._lib)
        with self._ctx_lock:
            self._ctx = ctx
        state.backend = settings.backend
        return ctx

    def _coarse_pass(self, view, settings, maps_dirty):
        """(width, height, shadow_resolution, divider, strand step) of the coarse pass, or None."""
        opts = self._options
        div = self._coarse_divider if opts.adaptive else float(opts.coarse_divider)
        step = self._coarse_step if opts.adaptive else float(opts.coarse_strand_step)
        if div <= 1.0 or min(view.width, view.height) < 16:
            return None
        w, h = max(8, int(round(view.width / div))), max(8, int(round(view.height / div)))
        if w >= view.width or h >= view.height:
            return None
        shadow = settings.shadow_resolution
        if maps_dirty:
            cap = max(opts.min_coarse_shadow, settings.shadow_resolution // 2)
            if self._coarse_shadow is None or not opts.adaptive:
                shadow = settings.shadow_resolution // max(1, opts.coarse_shadow_divider)
            else:
                shadow = self._coarse_shadow
            shadow = min(settings.shadow_resolution, cap, max(opts.min_coarse_shadow, shadow // 16 * 16))
        return w, h, shadow, div, max(1, int(round(step)))

    def _adapt(self, stats, shadow_resolution, settings):
        """Moves the coarse size (and, after a map build, its map resolution) toward their budgets."""
        opts = self._options
        if not opts.adaptive:
            return
        camera_ms = stats["render_ms"] - stats.get("shadow_ms", 0.0) + stats.get("copy_ms", 0.0)
        self._coarse_divider, self._coarse_step = adapt_coarse(self._coarse_divider, self._coarse_step, camera_ms,
                                                               opts.coarse_budget_ms, opts)
        if stats.get("maps_built", 0) > 0 and stats.get("shadow_ms", 0.0) > 0.0:
            # The map's cost grows with its texels (its side squared) down to a floor of projecting
            # every segment: a side scaled by sqrt(budget / t), one step at most 2x.
            cap = max(opts.min_coarse_shadow, settings.shadow_resolution // 2)
            ratio = min(_ADAPT_STEP, max(1.0 / _ADAPT_STEP,
                                         (opts.coarse_shadow_budget_ms / stats["shadow_ms"]) ** 0.5))
            self._coarse_shadow = int(min(cap, max(opts.min_coarse_shadow, shadow_resolution * ratio)))

    def _render_generation(self, state, generation, scene, view, settings, requested):
        ctx = self._ensure_context(state, settings)
        started = time.perf_counter()
        maps_dirty = state.sync(ctx, scene, settings)
        sync_ms = (time.perf_counter() - started) * 1000.0
        if not state.drawable:
            self._publish(generation, True, None, view, {"empty": True}, requested)
            self._set_status("Nothing to draw: no hair and no meshes visible"
                             + ("" if not scene.warnings else " (" + "; ".join(scene.warnings) + ")"))
            return
        t0 = time.perf_counter()
        state.set_camera(ctx, view.camera)
        camera_set_ms = (time.perf_counter() - t0) * 1000.0
        passes = []
        coarse = self._coarse_pass(view, settings, maps_dirty or not state.full_maps_ready)
        if coarse is not None:
            passes.append((False,) + coarse)
        passes.append((True, view.width, view.height, settings.shadow_resolution, 1.0, 1))
        for full, w, h, shadow_resolution, divider, strand_step in passes:
            if self._stale(generation):
                return
            self._set_status("Rendering" if full else "Preview")
            state.set_shadow_resolution(ctx, shadow_resolution)
            # The coarse pass's own maps (built at a lower resolution) are cast by the stand-ins.
            builds_coarse_maps = not full and shadow_resolution != settings.shadow_resolution
            shadow_step = state.cast_with_proxies(ctx, builds_coarse_maps, int(self._options.coarse_shadow_strand_step))
            t0 = time.perf_counter()
            with self._lock:
                if self._closed or self._generation != generation:
                    return
                self._rendering, self._cancel_asked_at = True, None
            try:
                image = ctx.render(w, h, shadow_method=settings.method, oit=settings.oit, ambient=settings.ambient,
                                   camera_filter=settings.camera_filter, oit_clusters=settings.oit_clusters,
                                   camera_strand_step=strand_step)
            except native.HSError as e:
                if e.status == native.Status.CANCELLED:
                    self._note_cancelled()
                raise
            finally:
                with self._lock:
                    self._rendering = False
            t1 = time.perf_counter()
            with image:
                rgba, depth, stats = image.channel("rgba"), image.channel("depth"), image.stats()
                stats["timings"] = image.timings()
            t2 = time.perf_counter()
            if self._fill_depth:
                fill_hair_depth(rgba, depth)
            stats["render_ms"] = (t1 - t0) * 1000.0          # the library call
            stats["copy_ms"] = (t2 - t1) * 1000.0            # channels and stats out of the image
            stats["fill_depth_ms"] = (time.perf_counter() - t2) * 1000.0
            stats["sync_ms"], stats["camera_set_ms"] = sync_ms, camera_set_ms
            stats["queue_ms"] = (started - requested) * 1000.0  # request -> this worker began (a cancel's wait)
            stats["shadow_resolution"] = shadow_resolution
            stats["coarse_divider"], stats["strand_step"] = divider, strand_step
            stats["shadow_strand_step"] = shadow_step
            stats["size"] = (w, h)
            with self._lock:
                stats["cancel_waits_ms"] = list(self.cancel_waits_ms[-4:])
            if not full:
                self._adapt(stats, shadow_resolution, settings)
            if self._stale(generation):
                return
            if full:
                state.full_maps_ready = True
            if self._publish(generation, full, (rgba, depth), view, stats, requested):
                self._set_status("Done" if full else "Preview", None)

    def _note_cancelled(self):
        with self._lock:
            if self._cancel_asked_at is not None:
                self.cancel_waits_ms.append((time.perf_counter() - self._cancel_asked_at) * 1000.0)
                del self.cancel_waits_ms[:-64]
            self._cancel_asked_at = None

    def _publish(self, generation, full, images, view, stats, requested):
        if images is None:
            rgba = np.zeros((1, 1, 4), np.float32)
            depth = np.full((1, 1), 1e10, np.float32)
        else:
            rgba, depth = images
        stats["since_request_ms"] = (time.perf_counter() - requested) * 1000.0
        with self._lock:
            if self._closed or self._generation != generation:
                return False  # a newer request came after the last check: never show a stale frame
            self._serial += 1
            self._frame = ViewportFrame(serial=self._serial, generation=generation, full=full, rgba=rgba,
                                        depth=depth, stats=stats, view=view, finished=time.perf_counter())
        return True


def fill_hair_depth(rgba, depth, steps=(1, 2, 4, 8, 16)):
    """Gives a depth to hair pixels that have none (the library's depth is where the hair reaches 50 %
    opacity; thin hair never does): the nearest depth found in a neighbourhood growing to 31 px, by
    jump-flooding minima. Pixels still without one are made transparent (they cannot be depth-tested,
    and drawing them always in front would show hair through meshes). In place, on the worker."""
    missing = depth >= 1e9
    if not missing.any():
        return
    d = depth.copy()
    h, w = d.shape
    for step in steps:
        m = d.copy()
        for dy in (-step, 0, step):
            for dx in (-step, 0, step):
                if dy == 0 and dx == 0:
                    continue
                ys, yd = (slice(0, h - dy), slice(dy, h)) if dy >= 0 else (slice(-dy, h), slice(0, h + dy))
                xs, xd = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(-dx, w), slice(0, w + dx))
                np.minimum(m[yd, xd], d[ys, xs], out=m[yd, xd])
        d = np.where(d >= 1e9, m, d)
    wants = missing & (rgba[..., 3] > 0.0)
    depth[wants] = d[wants]
    still = wants & (depth >= 1e9)
    rgba[still] = 0.0


def shadow_proxy_hair(data, step):
    """A stand-in caster for `data` (HairData) for the coarse pass's maps: every `step`-th strand,
    each standing for `step` (a thin strand's optical depth along a light ray goes with opacity x
    width: that product is scaled by `step`, the opacity first up to 1, then the width), casting
    only. None when there are too few strands to thin."""
    if step <= 1 or data.strand_count < 2 * step:
        return None
    offsets = np.asarray(data.offsets)
    keep = np.arange(0, data.strand_count, step)
    starts, ends = offsets[keep], offsets[keep + 1]
    lengths = (ends - starts).astype(np.int64)
    index = np.repeat(starts.astype(np.int64) - np.concatenate(([0], np.cumsum(lengths)[:-1])), lengths) + \
        np.arange(int(lengths.sum()))
    opacity = float(data.opacity)
    boost = min(float(step), 1.0 / opacity) if opacity > 0.0 else 1.0
    widen = step / boost
    radius = None if data.radius is None else np.ascontiguousarray(np.asarray(data.radius)[index] * widen, np.float32)
    return HairData(data.name + " (coarse caster)", np.ascontiguousarray(np.asarray(data.points)[index]),
                    np.concatenate(([0], np.cumsum(lengths))).astype(np.uint32), radius=radius,
                    default_radius=data.default_radius * widen, opacity=min(1.0, opacity * boost),
                    transform=data.transform, material=data.material, visible_camera=False, casts_shadow=True)


class _WorkerState:
    """What the worker's context holds: library ids per snapshot key, the lights it was given, the
    camera and settings last set."""

    def __init__(self):
        self.backend = None
        self.objects = {}        # key -> (data object, kind, id)
        self.lights = []         # light keys, by index
        self.settings = None
        self.camera = None
        self.shadow_resolution = None
        self.full_maps_ready = False
        self.drawable = False
        self.proxies = {}        # key -> [source data, step, proxy id or None, casting]: coarse-map casters

    def reset_after_error(self, session):
        # The context may hold half a change: start over with a new one on the next request.
        session._release(self)

    def sync(self, ctx, scene, settings):
        """Brings the context to `scene`; True when some visibility map has to be rebuilt."""
        dirty = False
        if self.settings != settings:
            settings.apply(ctx)
            dirty = dirty or self.settings is None or _shadow_settings(self.settings) != _shadow_settings(settings)
            self.settings = settings
            self.shadow_resolution = settings.shadow_resolution
        # objects
        for key in list(self.proxies):
            known = scene.objects.get(key)
            if known is None or known is not self.proxies[key][0]:
                self._drop_proxy(ctx, key)
        for key in list(self.objects):
            if key not in scene.objects:
                data, kind, object_id = self.objects.pop(key)
                if object_id is not None:
                    ctx.remove_object(kind, object_id)
                    dirty = dirty or data.casts_shadow
        for key, data in scene.objects.items():
            known = self.objects.get(key)
            if known is not None and known[0] is data:
                continue
            dirty = dirty or data.casts_shadow or (known is not None and known[0].casts_shadow)
            kind = native.ObjectKind.HAIR if isinstance(data, HairData) else native.ObjectKind.MESH
            if known is not None and known[1] != kind:
                if known[2] is not None:
                    ctx.remove_object(known[1], known[2])
                known = None
            self.objects[key] = (data, kind, _put_object(ctx, kind, data, known[2] if known else None))
        # lights, by index
        keys = [_key_light(light) for light in scene.lights]
        while len(self.lights) > len(keys):
            ctx.remove_light(len(self.lights) - 1)
            self.lights.pop()
            dirty = True
        for index, (light, key) in enumerate(zip(scene.lights, keys)):
            fields = dict(position=light.position, direction=light.direction, color=light.color, power=light.power,
                          shadow_resolution=light.shadow_resolution, spot_size=light.spot_size,
                          spot_blend=light.spot_blend, angle=light.angle, size=light.size)
            if index >= len(self.lights):
                ctx.add_light(light.type, **fields)
                self.lights.append(key)
                dirty = True
            elif self.lights[index] != key:
                ctx.update_light(index, light.type, **fields)
                dirty = dirty or self.lights[index][:3] != key[:3] or self.lights[index][5:7] != key[5:7]
                self.lights[index] = key
            if light.softness > 0.0:
                ctx.set_light_float(index, "kernel_width", light.softness)
            else:
                ctx.set_light_float(index, "kernel_width", 0.0)
        self.drawable = any(d.strand_count if isinstance(d, HairData) else d.triangle_count
                            for d, _, _ in self.objects.values())
        if dirty:
            self.full_maps_ready = False
        return dirty

    def _drop_proxy(self, ctx, key):
        proxy_id = self.proxies.pop(key)[2]
        if proxy_id is not None:
            ctx.remove_object(native.ObjectKind.HAIR, proxy_id)

    def cast_with_proxies(self, ctx, on, step):
        """Makes the coarse stand-ins (shadow_proxy_hair) cast the maps instead of their hair (on),
        or the hair itself (off). The stand-ins are made when first needed and kept while their hair
        is unchanged (sync drops those of changed or removed objects). Returns the strand step the
        maps are cast with (1: every strand)."""
        on = bool(on and step > 1)
        if on:
            for key, (data, kind, object_id) in self.objects.items():
                if kind != native.ObjectKind.HAIR or object_id is None or not data.casts_shadow:
                    continue
                known = self.proxies.get(key)
                if known is not None and known[0] is data and known[1] == step:
                    continue
                if known is not None:
                    self._set_proxy(ctx, key, False)
                    self._drop_proxy(ctx, key)
                proxy = shadow_proxy_hair(data, step)
                proxy_id = None
                if proxy is not None:
                    proxy_id = _put_object(ctx, native.ObjectKind.HAIR, proxy, None)
                    ctx.set_object_visibility(native.ObjectKind.HAIR, proxy_id, False, False)
                self.proxies[key] = [data, step, proxy_id, False]
        casting = False
        for key in self.proxies:
            casting = self._set_proxy(ctx, key, on) or casting
        return step if casting else 1

    def _set_proxy(self, ctx, key, on):
        """The stand-in of `key` casts (on) or its hair does; True when the stand-in casts."""
        entry = self.proxies[key]
        data, _, proxy_id, casting = entry
        if proxy_id is None or key not in self.objects:
            return False
        if casting != on:
            _, kind, object_id = self.objects[key]
            ctx.set_object_visibility(native.ObjectKind.HAIR, proxy_id, False, on)
            ctx.set_object_visibility(kind, object_id, data.visible_camera, data.casts_shadow and not on)
            entry[3] = on
        return on

    def set_camera(self, ctx, camera):
        if camera is self.camera:
            return
        c = camera
        ctx.set_camera(c.camera_to_world, type=c.type, sensor_fit=c.sensor_fit, lens_mm=c.lens_mm,
                       sensor_width_mm=c.sensor_width_mm, sensor_height_mm=c.sensor_height_mm,
                       ortho_scale=c.ortho_scale, shift_x=c.shift_x, shift_y=c.shift_y,
                       clip_start=c.clip_start, clip_end=c.clip_end)
        self.camera = camera

    def set_shadow_resolution(self, ctx, value):
        if self.shadow_resolution != value:
            ctx.set_int("shadow_resolution", int(value))
            self.shadow_resolution = value


def _shadow_settings(s):
    return (s.method, s.shadow_resolution, s.clusters, s.uniform_bins, s.osm_slices, s.dom_layers, s.kernel_width,
            s.opacity_scale, s.receiver_bias) + tuple(getattr(s, name) for name in DCPLUS_PARAMS)


def _put_object(ctx, kind, data, object_id):
    """Adds (object_id None) or updates one object; returns its id, or None for an empty one (the
    library refuses nothing for emptiness, but nothing would draw: keep it out)."""
    if kind == native.ObjectKind.HAIR:
        if data.strand_count == 0:
            if object_id is not None:
                ctx.remove_object(kind, object_id)
            return None
        args = dict(radius=data.radius, default_radius=data.default_radius, default_opacity=data.opacity,
                    transform=data.transform, material=data.material)
        if object_id is None:
            object_id = ctx.add_hair(data.points, data.offsets, **args)
        else:
            ctx.update_hair(object_id, data.points, data.offsets, **args)
    else:
        if data.triangle_count == 0:
            if object_id is not None:
                ctx.remove_object(kind, object_id)
            return None
        color = data.color if any(c > 0.0 for c in data.color) else BLACK
        if object_id is None:
            object_id = ctx.add_mesh(data.positions, data.indices, normals=data.normals, transform=data.transform,
                                     color=color)
        else:
            ctx.update_mesh(object_id, data.positions, data.indices, normals=data.normals, transform=data.transform,
                            color=color)
    ctx.set_object_visibility(kind, object_id, data.visible_camera, data.casts_shadow)
    return object_id
