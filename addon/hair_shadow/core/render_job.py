"""One frame through the library: build a context, submit the scene, render on a worker thread.

The caller's thread (Blender's render thread in the add-on) keeps polling `should_stop` and calls
hsContextCancel while the worker renders, so cancelling stops the frame within one poll interval
plus the library's cancel latency. The worker touches only ctypes and NumPy, never bpy.
"""
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from .. import native
from .scene import submit


@dataclass
class FrameImages:
    """The library's image channels, rows top to bottom (image order), scene-linear."""
    rgba: np.ndarray                  # (h, w, 4) premultiplied
    depth: np.ndarray                 # (h, w) camera z distance; 1e10 where nothing
    hair_alpha: np.ndarray            # (h, w)
    visibility: np.ndarray            # (h, w) light-weighted transmittance; 1 = unshadowed
    stats: dict = field(default_factory=dict)
    cancel_requested: bool = False    # should_stop fired, but the frame finished first

    @property
    def height(self):
        return self.rgba.shape[0]

    @property
    def width(self):
        return self.rgba.shape[1]


NO_DEPTH = 1.0e10  # the library's (and Blender's) depth where nothing was hit


def empty_frame(width, height):
    """What an empty scene looks like: transparent, no depth, no hair, unshadowed."""
    return FrameImages(rgba=np.zeros((height, width, 4), np.float32),
                       depth=np.full((height, width), NO_DEPTH, np.float32),
                       hair_alpha=np.zeros((height, width), np.float32),
                       visibility=np.ones((height, width), np.float32))


def render_frame(scene, settings, should_stop=None, on_wait=None, poll_interval=0.02, lib=None):
    """Renders a core.scene.SceneData with core.settings.RenderSettings; returns FrameImages.

    should_stop(): polled on this thread while the worker renders; True cancels the render.
    on_wait(seconds): called on this thread each poll (progress display).
    Raises native.HSError (status CANCELLED after a cancel) and ValueError for bad settings.
    """
    settings.validate()
    if scene.is_empty:
        return empty_frame(scene.width, scene.height)
    started = time.perf_counter()
    with native.Context(settings.backend, lib) as ctx:
        settings.apply(ctx)
        submit(ctx, scene)
        outcome = {}

        def work():
            try:
                with ctx.render(scene.width, scene.height, shadow_method=settings.method, oit=settings.oit,
                                ambient=settings.ambient, camera_filter=settings.camera_filter,
                                oit_clusters=settings.oit_clusters) as image:
                    outcome["images"] = FrameImages(
                        rgba=image.channel("rgba"), depth=image.channel("depth"),
                        hair_alpha=image.channel("hair_alpha"), visibility=image.channel("visibility"),
                        stats=image.stats())
            except BaseException as e:  # handed to the caller's thread, raised there
                outcome["error"] = e

        worker = threading.Thread(target=work, name="hairshadow-render", daemon=True)
        worker.start()
        stop_requested = False
        while True:
            worker.join(poll_interval)
            if not worker.is_alive():
                break
            if on_wait is not None:
                on_wait(time.perf_counter() - started)
            if not stop_requested and should_stop is not None and should_stop():
                stop_requested = True
            if stop_requested:
                # Repeated on purpose: hsRender clears the flag when it starts, so a cancel that
                # arrives before the worker entered the library would otherwise be lost.
                ctx.cancel()
        if "error" in outcome:
            raise outcome["error"]
        images = outcome["images"]
        images.cancel_requested = stop_requested
        images.stats["total_ms"] = (time.perf_counter() - started) * 1000.0
        return images
