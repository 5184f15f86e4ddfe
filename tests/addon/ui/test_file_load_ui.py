"""Loading files from Rendered shading, in Blender's real UI under Xvfb (run by run_ui_tests.py
--script test_file_load_ui.py, which builds the scene first with `--build`):

    blender --factory-startup -p 0 0 1280 800 scene.blend --python test_file_load_ui.py -- --out DIR

Each round: a 3D view in Rendered shading with our engine drawing the hair, then one of
open_mainfile (the scene again), revert_mainfile or read_homefile (then open_mainfile back),
called while the frame may still be rendering. Checks after every load: Blender is alive (the
steps go on: a hang ends the run through the deadline or faulthandler), the old session's worker
thread ends, and the new file's view, in Rendered shading, uploads and draws a full frame of ours
with hair in it (alpha > 0.5 over many pixels of the frame, brighter than the background in the
screenshot where the hair is).

The steps run in a *persistent* timer: a plain bpy.app.timers timer is removed by every file load
(BLI_timer_on_file_load), which would stop the test itself at the first load.
"""
import os
import signal
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ui_driver as ui  # noqa: E402

FRAME_TIMEOUT = 60.0
ROUNDS = 8  # each kind of load twice
HAIR = (0.0, 0.0, 0.35)  # the middle of the groom (world, metres)


def build_scene(path):
    """Run in background Blender: a plane growing 1500 hairs, a sun, saved in Rendered shading is not
    possible from background mode (no screen), so the UI run switches each view itself."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = 'HAIR_SHADOW'
    scene.view_settings.view_transform = 'Standard'
    scene.hair_shadow.viewport_shadow_resolution = 128
    scene.hair_shadow.threads = 2
    bpy.ops.mesh.primitive_plane_add(size=2.0, location=(0, 0, 0))
    floor = bpy.context.object
    floor.name = "Groom"
    floor.modifiers.new("Hair", 'PARTICLE_SYSTEM')
    s = floor.particle_systems[0].settings
    s.type = 'HAIR'
    s.count = 1500
    s.hair_length = 0.7
    s.display_step = 2
    s.render_step = 2
    sun = bpy.data.lights.new("Sun", 'SUN')
    sun.energy = 4.0
    light = bpy.data.objects.new("Sun", sun)
    scene.collection.objects.link(light)
    light.location = (0, 0, 5)
    light.rotation_euler = (np.radians(-15.0), np.radians(15.0), 0.0)
    bpy.ops.wm.save_as_mainfile(filepath=path)


def viewport_module():
    return sys.modules["hair_shadow"].viewport


def engine_view():
    views = list(viewport_module().engine_views.values())
    return views[0] if len(views) == 1 else None


def full_frame_drawn():
    view = engine_view()
    if view is None:
        return False
    frame = view.session.latest()
    return (frame is not None and frame.full and frame.view.key == view.view_key
            and view.textures.serial == frame.serial and frame.generation == view.session.generation)


def enter_rendered(scene_has_hair=True):
    """Sub-generator: the (new) file's first 3D view in Rendered shading with our engine."""
    window, area, region, space, rv3d = ui.view3d()
    bpy.context.scene.render.engine = 'HAIR_SHADOW'
    if scene_has_hair:
        ui.clean_view(space)
        ui.set_view(rv3d, distance=4.0)
    space.shading.type = 'RENDERED'
    area.tag_redraw()
    yield 0.0


def steps(args, results):
    import faulthandler
    # SIGUSR1 (e.g. from a watching shell or gdb) prints every Python thread's stack.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    blend = bpy.data.filepath
    window, area, region, space, rv3d = ui.view3d()
    ui.maximize(window, area)
    yield 0.5
    yield from enter_rendered()
    # The last is the sequence that hung in test_viewport_ui.py: the add-on disabled and enabled
    # again in Rendered shading, then an empty home file.
    loads = ("open_mainfile", "revert_mainfile", "read_homefile", "read_homefile(use_empty) after re-enable")
    survived = drawn_again = threads_ended = 0
    for round_no in range(ROUNDS):
        waited = yield from ui.wait_until(full_frame_drawn, FRAME_TIMEOUT)
        results.check(f"round {round_no}: our frame drawn before the load", waited is not None,
                      f"{waited:.2f} s" if waited is not None else f"none in {FRAME_TIMEOUT} s")
        # Hair in the frame (not an empty frame), and on screen where the hair is.
        frame = engine_view().session.latest()
        hair_pixels = int((frame.rgba[..., 3] > 0.5).sum())
        window, area, region, space, rv3d = ui.view3d()
        shot = ui.region_pixels(ui.screenshot(os.path.join(args.out, f"load_{round_no:02d}.png")), region)
        lum = ui.luminance(shot)
        hair_box = ui.box_mean(lum, ui.project(region, rv3d, HAIR))
        background = float(np.median(lum[-20:, :]))  # the top rows: sky above the groom
        results.check(f"round {round_no}: hair in the drawn frame", hair_pixels > 2000
                      and abs(hair_box - background) > 0.05,
                      f"{hair_pixels} hair pixels, hair {hair_box:.3f}, background {background:.3f}")
        old_threads = ui.viewport_threads()
        # A new request, so the load meets a frame in flight (the racy case).
        ui.orbit(rv3d, 10.0)
        yield 0.05
        how = loads[round_no % len(loads)]
        print(f"round {round_no}: {how} from Rendered shading", flush=True)
        if how == "open_mainfile":
            bpy.ops.wm.open_mainfile(filepath=blend)
        elif how == "revert_mainfile":
            bpy.ops.wm.revert_mainfile()
        elif how == "read_homefile":
            bpy.ops.wm.read_homefile()
        else:
            bpy.ops.preferences.addon_disable(module="hair_shadow")
            bpy.ops.preferences.addon_enable(module="hair_shadow")
            bpy.context.scene.render.engine = 'HAIR_SHADOW'
            yield from enter_rendered()
            yield from ui.wait_until(lambda: engine_view() is not None, 20.0)
            yield 0.3
            old_threads = ui.viewport_threads()
            bpy.ops.wm.read_homefile(use_empty=True)
        survived += 1
        yield 0.2
        waited = yield from ui.wait_until(lambda: not any(t.is_alive() for t in old_threads), 20.0)
        threads_ended += waited is not None
        if how.startswith("read_homefile"):
            # The default cube scene renders too (meshes only); then back to the groom.
            yield from enter_rendered(scene_has_hair=False)
            waited = yield from ui.wait_until(lambda: engine_view() is not None and engine_view().textures.serial
                                              is not None, FRAME_TIMEOUT)
            results.check(f"round {round_no}: the home file renders in Rendered shading", waited is not None)
            bpy.ops.wm.open_mainfile(filepath=blend)
            yield 0.2
        yield from enter_rendered()
        drawn = yield from ui.wait_until(full_frame_drawn, FRAME_TIMEOUT)
        drawn_again += drawn is not None
        results.check(f"round {round_no}: after {how}, the new file's view draws our frame", drawn is not None,
                      f"{drawn:.2f} s" if drawn is not None else f"none in {FRAME_TIMEOUT} s")
    results.figures["file_load"] = {"rounds": ROUNDS, "survived": survived, "drawn_again": drawn_again,
                                    "old_threads_ended": threads_ended}
    results.check("every load: Blender survived, the old worker ended, our frame came back",
                  survived == drawn_again == threads_ended == ROUNDS, results.figures["file_load"])
    results.check("no errors in callbacks", not viewport_module().draw_log["errors"],
                  viewport_module().draw_log["errors"])


ui.test_main(build_scene, steps, "out/file_load_ui", 400.0)
