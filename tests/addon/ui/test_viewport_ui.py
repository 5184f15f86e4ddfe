"""The viewport preview in Blender's real UI, under Xvfb (run by run_ui_tests.py, which builds the
scene first with `--build`):

    blender --factory-startup -p 0 0 1280 800 scene.blend --python test_viewport_ui.py -- --out DIR

The scene: a 3 m plane growing 2500 straight particle hairs, a sun from above (tilted), an opaque
plate above the left half of the hair (it shadows the hair under it), and a small cube in front of
the hair that casts no shadow (the overlay's occluder). Checks, all on screenshots of the 3D view:

1. Rendered shading draws our frame: hair under the plate is darker than hair beside it, by the
   same geometry and shading otherwise (Kajiya-Kay has no facing term: only the shadow differs).
2. An orbit changes the image; going back gives the first image again (same maps, same view).
3. A moved light moves the shadows: the hair under the plate comes into the light.
4. The overlay over Solid shading draws hair (differs from plain Solid where hair is), and is hidden
   behind the cube (equals plain Solid there).
5. A groom edit (hair length) re-exports it; deleting the hair while its frame renders: no error.
6. 50 enter/leave cycles of Rendered shading: no viewport threads left, sessions all closed, memory
   bounded.
7. Disabling the add-on, and loading another file straight from Rendered shading, end the thread.
A screenshot without our frame fails 1, 2 and 3 (a uniform background has no brighter side) and
4 (plain Solid equals plain Solid).
"""
import os
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ui_driver as ui  # noqa: E402

FRAME_TIMEOUT = 60.0  # seconds for one full frame on the shared 2-core machine (typical: 1-3 s)

# Where things are (world, metres), for projecting sample boxes.
SHADOWED = (-0.85, 1.45, 0.6)     # back-row hair under the plate's shadow (seen against the sky)
LIT = (0.85, 1.45, 0.6)           # back-row hair beside it
CUBE = (0.0, -2.3, 0.6)           # the cube's centre (z 0.4 .. 0.8), 0.6 m in front of the hair
CUBE_FACE = (0.0, -2.5, 0.6)      # on its front face: the line of sight crosses ~0.9 m of hair behind
MID_LEFT, MID_RIGHT = (-0.85, 0.0, 0.45), (0.85, 0.0, 0.45)  # dense hair, no mesh in front


def build_scene(path):
    """Run in background Blender: writes the test scene to `path`."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = 'HAIR_SHADOW'
    scene.view_settings.view_transform = 'Standard'
    scene.hair_shadow.viewport_shadow_resolution = 256
    scene.hair_shadow.threads = 2
    bpy.ops.mesh.primitive_plane_add(size=3.0, location=(0, 0, 0))
    floor = bpy.context.object
    floor.name = "Groom"
    floor.modifiers.new("Hair", 'PARTICLE_SYSTEM')
    psys = floor.particle_systems[0]
    s = psys.settings
    s.type = 'HAIR'
    s.count = 2500
    s.hair_length = 0.8
    s.display_step = 2
    s.render_step = 2
    bpy.ops.mesh.primitive_plane_add(size=1.0, location=(-0.9, 0.0, 1.6))
    plate = bpy.context.object
    plate.name = "Plate"
    plate.scale = (1.4, 4.0, 1.0)
    bpy.ops.mesh.primitive_cube_add(size=0.4, location=CUBE)
    cube = bpy.context.object
    cube.name = "Cube"
    cube.visible_shadow = False
    sun = bpy.data.lights.new("Sun", 'SUN')
    sun.energy = 4.0
    light = bpy.data.objects.new("Sun", sun)
    scene.collection.objects.link(light)
    light.location = (0, 0, 5)
    light.rotation_euler = (np.radians(-15.0), np.radians(15.0), 0.0)  # travels toward +X, +Y, down
    bpy.ops.wm.save_as_mainfile(filepath=path)


def frame_for_current_view(view):
    """The newest full frame made for the view's current key and already uploaded (drawn)."""
    frame = view.session.latest()
    return (frame is not None and frame.full and frame.view.key == view.view_key
            and view.textures.serial == frame.serial and frame.generation == view.session.generation)


def engine_view():
    from hair_shadow import viewport
    views = list(viewport.engine_views.values())
    return views[0] if len(views) == 1 else None


def wait_engine_frame(results, what, old_key=None, after_serial=None):
    """Sub-generator: waits for the Rendered view's full frame for the current view (once view_draw
    has seen a view other than `old_key`, and newer than frame `after_serial`), then a redraw."""
    def ready():
        view = engine_view()
        if view is None or (old_key is not None and view.view_key == old_key):
            return False
        if after_serial is not None and (view.session.latest() is None or view.session.latest().serial <= after_serial):
            return False
        return frame_for_current_view(view)
    waited = yield from ui.wait_until(ready, FRAME_TIMEOUT)
    results.check(f"{what}: a full frame arrived", waited is not None,
                  f"{waited:.2f} s" if waited is not None else f"none in {FRAME_TIMEOUT} s")
    yield 0.3  # the upload happened in a draw; let that draw reach the screen
    return waited


def steps(args, results):
    from hair_shadow import viewport
    window, area, region, space, rv3d = ui.view3d()
    ui.maximize(window, area)
    yield 0.5
    window, area, region, space, rv3d = ui.view3d()
    ui.clean_view(space)
    ui.set_view(rv3d)
    space.lens = 50.0
    scene = bpy.context.scene
    yield 0.3

    # ---- 1. Rendered shading: shadowed hair is darker -------------------------------------------
    space.shading.type = 'RENDERED'
    yield from wait_engine_frame(results, "rendered")
    shot1 = ui.region_pixels(ui.screenshot(os.path.join(args.out, "rendered.png")), region)
    lum1 = ui.luminance(shot1)
    shadowed, lit = ui.project(region, rv3d, SHADOWED), ui.project(region, rv3d, LIT)
    s1, l1 = ui.box_mean(lum1, shadowed), ui.box_mean(lum1, lit)
    results.check("rendered: our frame was uploaded and drawn", viewport.draw_log["engine_uploads"] > 0,
                  viewport.draw_log)
    # Luminance of the displayed pixels (hair over the grey theme background). 0.05 (13 of 255
    # levels): a clear shadow (measured: 0.075); without our frame both boxes show the background and
    # the difference is 0. Check 3 shows it is the shadow: moving the light brightens the left box.
    results.check("rendered: hair under the plate is darker than hair beside it", l1 - s1 > 0.05,
                  f"shadowed {s1:.3f}, lit {l1:.3f}")

    # ---- 1b. the banded RGBA16F upload draws the pixels one RGBA32F texture draws --------------
    view = engine_view()
    bands = len(view.textures.bands)
    saved = viewport.BAND_BYTES, viewport.RGBA_FORMAT
    viewport.BAND_BYTES, viewport.RGBA_FORMAT = 1 << 40, 'RGBA32F'  # one float texture, as before the bands
    view.textures.serial = None    # upload the same frame again
    area.tag_redraw()
    yield from ui.wait_until(lambda: view.textures.serial is not None, 10.0)
    yield 0.3
    whole = ui.region_pixels(ui.screenshot(os.path.join(args.out, "rendered_one_texture.png")), region)
    one_texture = len(view.textures.bands)
    viewport.BAND_BYTES, viewport.RGBA_FORMAT = saved
    view.textures.serial = None
    area.tag_redraw()
    yield from ui.wait_until(lambda: view.textures.serial is not None, 10.0)
    yield 0.3
    band_diff = np.abs(whole - shot1)
    # 1/255: one display level (half floats are within 0.05 % of each value, less than half a level
    # at any brightness, so a value can round to the neighbouring level); the band edges, if wrong,
    # show as whole rows off by far more.
    results.check("rendered: the banded RGBA16F upload draws what one RGBA32F texture draws",
                  bands > 1 and one_texture == 1 and float(band_diff.max()) <= 1.0 / 255.0 + 1e-6,
                  f"{bands} bands, max |difference| {band_diff.max():.5f}, mean {band_diff.mean():.6f}")

    # ---- 2. an orbit changes the image; back again gives the same image -------------------------
    key = engine_view().view_key
    ui.orbit(rv3d, 35.0)
    yield from wait_engine_frame(results, "orbit", old_key=key)
    view = engine_view()
    shot2 = ui.region_pixels(ui.screenshot(os.path.join(args.out, "orbit.png")), region)
    diff = float(np.abs(shot2 - shot1).mean())
    results.check("orbit: the image changed", diff > 0.02, f"mean |difference| {diff:.4f}")
    stats = view.session.latest().stats
    results.check("orbit: every light's map was reused",
                  stats.get("maps_reused") == stats.get("lights") and stats.get("lights", 0) > 0, stats)
    key = engine_view().view_key
    ui.orbit(rv3d, -35.0)
    yield from wait_engine_frame(results, "orbit back", old_key=key)
    shot3 = ui.region_pixels(ui.screenshot(os.path.join(args.out, "orbit_back.png")), region)
    back = float(np.abs(shot3 - shot1).mean())
    # The same view and maps give the same frame; 1/255 allows the display's dither noise.
    results.check("orbit back: the first image again", back < 1.0 / 255.0, f"mean |difference| {back:.5f}")

    # ---- 3. a moved light moves the shadows -----------------------------------------------------
    sun = bpy.data.objects["Sun"]
    serial = engine_view().session.latest().serial
    sun.rotation_euler = (np.radians(-15.0), np.radians(-40.0), 0.0)  # now toward -X: the shadow leaves
    yield from wait_engine_frame(results, "light moved", after_serial=serial)
    shot4 = ui.region_pixels(ui.screenshot(os.path.join(args.out, "light_moved.png")), region)
    lum4 = ui.luminance(shot4)
    s4 = ui.box_mean(lum4, shadowed)
    results.check("light moved: the hair under the plate is lit now", s4 - s1 > 0.05, f"before {s1:.3f}, after {s4:.3f}")
    stats = engine_view().session.latest().stats
    results.check("light moved: its map was rebuilt", stats.get("maps_built") == 1, stats)
    sun.rotation_euler = (np.radians(-15.0), np.radians(15.0), 0.0)
    yield 0.2

    # ---- 4. the overlay over Solid shading ------------------------------------------------------
    space.shading.type = 'SOLID'
    yield from ui.wait_until(lambda: not viewport.engine_views, 10.0)
    yield 0.3
    plain = ui.region_pixels(ui.screenshot(os.path.join(args.out, "solid.png")), region)
    scene.hair_shadow.viewport_overlay = True
    area.tag_redraw()

    def overlay_ready():
        views = list(viewport.overlay_views.values())
        return len(views) == 1 and frame_for_current_view(views[0])
    waited = yield from ui.wait_until(overlay_ready, FRAME_TIMEOUT)
    results.check("overlay: a frame arrived", waited is not None, waited)
    yield 0.3
    over = ui.region_pixels(ui.screenshot(os.path.join(args.out, "overlay.png")), region)
    cube = ui.project(region, rv3d, CUBE_FACE)
    # Where Blender's own (grey, depth-writing) strands are dense they still hide ours: the depth
    # bias only wins over them by overlay_depth_bias of the distance. Compare where they are
    # sparse: the back row's upper half, seen against the background.
    mids = ui.project(region, rv3d, MID_LEFT), ui.project(region, rv3d, MID_RIGHT)
    hair_diff = min(float(np.abs(over - plain)[y - 8:y + 9, x - 8:x + 9].mean()) for x, y in (shadowed, lit))
    cube_diff = float(np.abs(over - plain)[cube[1] - 5:cube[1] + 6, cube[0] - 5:cube[0] + 6].mean())
    frame = list(viewport.overlay_views.values())[0].session.latest()

    def frame_at(point, channel):
        x, y = point
        fh, fw = frame.depth.shape
        fx, fy = x * fw // region.width, (region.height - 1 - y) * fh // region.height  # frame rows: top-down
        return frame.rgba[fy, fx, 3] if channel == "alpha" else frame.depth[fy, fx]
    results.figures["overlay_probe"] = {name: (float(frame_at(p, "alpha")), float(frame_at(p, "depth")))
                                        for name, p in (("mid left", mids[0]), ("mid right", mids[1]), ("cube", cube))}
    # Not trivially true: our overlay frame has hair (with a depth to test) where the cube hides it.
    # 0.1: measured 0.18; with the bias turned up to 0.5 that hair shows through the cube (mean
    # difference 0.026), so this much hair is visible when the depth test is wrong.
    results.check("overlay: our frame has hair behind the cube", frame_at(cube, "alpha") > 0.1
                  and frame_at(cube, "depth") < 1e9, results.figures["overlay_probe"])
    # Our hair drawn over Solid: the mean |overlay - plain| over every region pixel where our frame
    # has hair (alpha > 0.5), away from the cube (which hides it). Two 17x17 windows (hair_diff,
    # kept as a figure) read 0.013-0.020 depending on how Blender's own strands fall on them, too
    # close to any bound; over the whole groom the figure does not depend on a few strands.
    fh, fw = frame.depth.shape
    ys, xs = np.mgrid[0:region.height, 0:region.width]
    ours = frame.rgba[(region.height - 1 - ys) * fh // region.height, xs * fw // region.width, 3] > 0.5
    ours[max(0, cube[1] - 80):cube[1] + 80, max(0, cube[0] - 80):cube[0] + 80] = False
    groom_diff = float(np.abs(over - plain).mean(axis=2)[ours].mean()) if ours.any() else 0.0
    results.figures["overlay_difference"] = {"windows": hair_diff, "groom": groom_diff, "pixels": int(ours.sum())}
    # 0.02 (5 levels of 255): Blender's strands cover part of ours, but a frame that is not drawn
    # at all gives 0 (hidden behind the cube below: 0.00000).
    results.check("overlay: our hair drawn over Solid", ours.sum() > 1000 and groom_diff > 0.02,
                  results.figures["overlay_difference"])
    # Behind the cube our hair must not show: the same pixels as plain Solid (1/255: dither).
    results.check("overlay: hidden behind the cube", cube_diff < 1.0 / 255.0, f"mean |difference| {cube_diff:.5f}")
    scene.hair_shadow.viewport_overlay = False
    area.tag_redraw()
    waited = yield from ui.wait_until(lambda: not viewport.overlay_views, 10.0)
    results.check("overlay: turned off, its session closed", waited is not None)

    # ---- 5. an object deleted while its frame renders -------------------------------------------
    space.shading.type = 'RENDERED'
    yield from wait_engine_frame(results, "before delete")
    # A groom edit (hair length: a ParticleSettings and Object update) re-exports that groom.
    shot_before = ui.region_pixels(ui.screenshot(os.path.join(args.out, "before_edit.png")), region)
    serial = engine_view().session.latest().serial
    bpy.data.objects["Groom"].particle_systems[0].settings.hair_length = 0.5
    yield from wait_engine_frame(results, "hair edited", after_serial=serial)
    shot_edit = ui.region_pixels(ui.screenshot(os.path.join(args.out, "hair_edited.png")), region)
    stats = engine_view().session.latest().stats
    # The lit box sits at z 0.6 on the back row: hair there before, background after (measured 0.056;
    # 0.03 = 8 levels, far above the display dither; without the re-export the box is unchanged).
    edit_diff = abs(ui.box_mean(ui.luminance(shot_edit), lit) - ui.box_mean(ui.luminance(shot_before), lit))
    results.check("hair edited: re-exported, maps rebuilt, hair gone above 0.5 m",
                  stats.get("maps_built") == 1 and edit_diff > 0.03, f"{stats.get('maps_built')} built, {edit_diff:.4f}")
    errors_before = len(viewport.draw_log["errors"])
    ui.orbit(rv3d, 20.0)
    yield 0.05  # the orbit's frame is now rendering
    serial = engine_view().session.latest().serial
    groom = bpy.data.objects["Groom"]
    bpy.data.objects.remove(groom, do_unlink=True)
    yield from wait_engine_frame(results, "after delete", after_serial=serial)
    view = engine_view()
    text, error = view.session.status() if view else ("", "no engine view")
    results.check("delete while rendering: no error", error is None and len(viewport.draw_log["errors"]) == errors_before,
                  f"{text} {error} {viewport.draw_log['errors'][errors_before:]}")

    # ---- 6. 50 enter/leave cycles of Rendered shading -------------------------------------------
    space.shading.type = 'SOLID'
    yield from ui.wait_until(lambda: not viewport.engine_views, 10.0)
    yield from ui.wait_until(lambda: not ui.viewport_threads(), 10.0)
    threads_before = len(ui.viewport_threads())
    rss = []
    entered = left = 0
    for cycle in range(50):
        space.shading.type = 'RENDERED'
        if (yield from ui.wait_until(lambda: bool(viewport.engine_views), 10.0)) is not None:
            entered += 1
        space.shading.type = 'SOLID'
        if (yield from ui.wait_until(lambda: not viewport.engine_views, 10.0)) is not None:
            left += 1
        if cycle in (4, 49):
            rss.append(ui.rss_kb())
    waited = yield from ui.wait_until(lambda: not ui.viewport_threads(), 20.0)
    results.check("lifetime: 50 engines created and freed", entered == 50 and left == 50,
                  f"entered {entered}, freed {left}")
    results.check("lifetime: no viewport thread left", waited is not None and threads_before == 0,
                  [t.name for t in ui.viewport_threads()])
    growth_mb = (rss[1] - rss[0]) / 1024.0
    # A leaked context, map or 1280x720 float frame per cycle would add >= 45 x 3.5 MB; 64 MB also
    # absorbs allocator and driver noise over 45 cycles.
    results.check("lifetime: memory bounded over cycles 5..50", growth_mb < 64.0, f"RSS growth {growth_mb:.1f} MB")
    results.check("no errors in callbacks", not viewport.draw_log["errors"], viewport.draw_log["errors"])

    # ---- 7. disabling the add-on and loading a file stop the thread -----------------------------
    def current_viewport():
        return sys.modules["hair_shadow"].viewport if "hair_shadow" in sys.modules else None

    space.shading.type = 'RENDERED'
    yield from ui.wait_until(lambda: bool(ui.viewport_threads()), 10.0)
    started_threads = len(ui.viewport_threads())
    bpy.ops.preferences.addon_disable(module="hair_shadow")
    waited = yield from ui.wait_until(lambda: not ui.viewport_threads(), 20.0)
    results.check("add-on disabled in Rendered shading: its thread ends", started_threads == 1 and waited is not None,
                  f"{started_threads} thread(s) before; left: {[t.name for t in ui.viewport_threads()]}")
    bpy.ops.preferences.addon_enable(module="hair_shadow")
    scene.render.engine = 'HAIR_SHADOW'
    area.tag_redraw()
    waited = yield from ui.wait_until(lambda: current_viewport() is not None and bool(current_viewport().engine_views)
                                      and bool(ui.viewport_threads()), 20.0)
    results.check("add-on enabled again: Rendered shading runs again", waited is not None)
    # Straight from Rendered shading (test_file_load_ui.py loads files from it repeatedly). The
    # steps' timer is persistent: a plain timer is removed by the load, which stopped this test
    # after read_homefile whenever the worker had not ended yet (the "hang" once reported here).
    bpy.ops.wm.read_homefile(use_empty=True)
    waited = yield from ui.wait_until(lambda: not ui.viewport_threads(), 20.0)
    results.check("file closed (new file loaded): the thread ends", waited is not None,
                  [t.name for t in ui.viewport_threads()])


ui.test_main(build_scene, steps, "out/viewport_ui", 420.0)
