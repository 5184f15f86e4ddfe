"""A final render (F12, bpy.ops.render.render, `blender -b -f/-a`): export the frame, render it on
a worker thread while polling test_break(), write every pass, report errors.

Every frame is exported afresh from the evaluated depsgraph (animation re-exports per frame), and
every native allocation of a frame is freed before render() returns (not in __del__).
"""
import time
import traceback

from . import compat, native
from .core import passes as core_passes
from .core.render_job import empty_frame, render_frame
from .export.camera import CameraError, render_region, render_size
from .export.scene import export_scene, world_background

STATS_PREFIX = "Hair Shadow"

# What the last render() did, for diagnostics and tests (Blender keeps no engine state we can ask):
# depsgraph mode, counts, timings in ms, warnings, the error message, whether it was cancelled.
last_frame = {}


def register_passes(engine, scene, view_layer):
    """update_render_passes: Combined, Depth (when the view layer asks for Z) and the hair AOVs."""
    for name, (_, channels, chan_id, kind) in core_passes.PASSES.items():
        if name == core_passes.DEPTH and not view_layer.use_pass_z:
            continue
        if name == core_passes.COMBINED and not getattr(view_layer, "use_pass_combined", True):
            continue
        engine.register_pass(scene, view_layer, name, channels, chan_id, kind)


def write_result(engine, frame, layer_name, background, region=None):
    """One begin/end_result per frame: every pass of the layer that we produce, rows flipped. With a
    render region the frame is rendered whole (the library frames the full camera) and cropped."""
    if region is not None and region != (0, 0, frame.width, frame.height):
        frame = core_passes.crop(frame, *region)
    result = engine.begin_result(0, 0, frame.width, frame.height, layer=layer_name)
    try:
        for render_pass in result.layers[0].passes:
            if render_pass.name in core_passes.PASSES:
                compat.set_pass_rect(render_pass, core_passes.pass_pixels(frame, render_pass.name, background))
    finally:
        engine.end_result(result)


def _report_error(engine, text):
    message = f"{STATS_PREFIX}: {text}"
    last_frame["error"] = message
    engine.report({'ERROR'}, message)  # printed as "Error: ..." in background mode
    engine.error_set(message)


def render(engine, depsgraph):
    scene = depsgraph.scene_eval  # evaluated: animated settings and camera take this frame's values
    layer_name = depsgraph.view_layer.name
    settings = scene.hair_shadow.to_core()
    width, height = render_size(scene.render)
    region = render_region(scene.render, width, height)
    background = world_background(scene)
    started = time.perf_counter()
    last_frame.clear()
    last_frame.update(mode=depsgraph.mode, frame=scene.frame_current, error=None, cancelled=False, warnings=[])
    try:
        engine.update_stats("", f"{STATS_PREFIX} | Exporting")
        engine.update_progress(0.0)
        camera_object = engine.camera_override or scene.camera
        data = export_scene(depsgraph, camera_object.evaluated_get(depsgraph) if camera_object else None,
                            size=(width, height))
        export_ms = (time.perf_counter() - started) * 1000.0
        for warning in data.warnings:
            engine.report({'WARNING'}, f"{STATS_PREFIX}: {warning}")
        summary = data.summary()
        last_frame.update(strands=data.strand_count, points=data.point_count, segments=data.segment_count,
                          triangles=data.triangle_count, lights=len(data.lights), hair_objects=len(data.hair),
                          meshes=len(data.meshes), warnings=list(data.warnings), export_ms=export_ms)
        print(f"{STATS_PREFIX}: frame {scene.frame_current}: exported {summary} in {export_ms:.0f} ms")
        engine.update_progress(0.1)
        if engine.test_break():
            last_frame["cancelled"] = True
            return
        if data.is_empty:
            last_frame["warnings"].append("nothing to render (no hair and no meshes)")
            engine.report({'WARNING'}, f"{STATS_PREFIX}: nothing to render (no hair and no meshes)")
            write_result(engine, empty_frame(width, height), layer_name, background, region)
            return

        last_update = [0.0]

        def on_wait(seconds):  # throttled: in background mode every update_stats prints a line
            if seconds - last_update[0] >= 1.0:
                last_update[0] = seconds
                engine.update_stats("", f"{STATS_PREFIX} | Rendering {summary} | {seconds:.0f} s")

        frame = render_frame(data, settings, should_stop=engine.test_break, on_wait=on_wait)
        engine.update_progress(0.9)
        write_result(engine, frame, layer_name, background, region)
        engine.update_progress(1.0)
        stats = frame.stats
        message = (f"frame {scene.frame_current}: {width}x{height}, {summary}; export {export_ms:.0f} ms, "
                   f"shadows {stats.get('shadow_ms', 0.0):.0f} ms, camera {stats.get('camera_ms', 0.0):.0f} ms "
                   f"({stats.get('camera_backend', 'cpu')}), "
                   f"total {(time.perf_counter() - started) * 1000.0:.0f} ms")
        engine.update_stats("", f"{STATS_PREFIX} | {message}")
        last_frame.update(shadow_ms=stats.get("shadow_ms"), camera_ms=stats.get("camera_ms"),
                          camera_backend=stats.get("camera_backend"),
                          total_ms=(time.perf_counter() - started) * 1000.0)
        print(f"{STATS_PREFIX}: {message}")
    except native.HSError as e:
        if e.status == native.Status.CANCELLED:
            last_frame["cancelled"] = True
            engine.update_stats("", f"{STATS_PREFIX} | Cancelled")
            print(f"{STATS_PREFIX}: render cancelled after {(time.perf_counter() - started) * 1000.0:.0f} ms")
            return
        _report_error(engine, str(e))
        _end_cleanly(engine, width, height, layer_name, background, region)
    except (CameraError, ValueError, native.NativeLibraryError) as e:
        _report_error(engine, str(e))
        _end_cleanly(engine, width, height, layer_name, background, region)
    except ReferenceError as e:
        # Blender freed this engine while render() ran (a .blend loaded from a handler during a
        # background render): nothing of it may be touched again, not even to report. Leaving the
        # `with` in render_frame released the context, which cancels the worker's render.
        last_frame.update(error=f"{STATS_PREFIX}: the render engine was freed during the render", cancelled=True)
        print(f"{STATS_PREFIX}: render abandoned: Blender freed the render engine during the render ({e})")
    except Exception as e:  # a bug of ours: report it, never let it take the render down
        traceback.print_exc()
        _report_error(engine, f"internal error: {type(e).__name__}: {e}")
        _end_cleanly(engine, width, height, layer_name, background, region)


def _end_cleanly(engine, width, height, layer_name, background, region):
    """After an error, an empty frame rather than stale pixels."""
    try:
        write_result(engine, empty_frame(width, height), layer_name, background, region)
    except Exception:
        traceback.print_exc()
