"""Builds the Hair Shadow example scene in background Blender and saves it as a .blend:

    blender -b --factory-startup --python examples/blender/make_example_scene.py -- --output scene.blend

A head-like mesh (a UV sphere on a neck cylinder) with Blender's own hair particle system on the
scalp: guide hairs with interpolated children, clumping and curl (kink), a Principled Hair BSDF
(melanin). A key light (area, front left) and a rim light (spot, behind), a camera, and a slow
turn of the head over the frame range so that `-a` renders a short animation that re-exports
the hair every frame. If the add-on is enabled, the scene's engine is set to Hair Shadow;
otherwise render it with `-E HAIR_SHADOW`.

Options (after `--`): --output PATH, --parents N, --children N (per parent, in renders),
--size W H, --shadow-resolution N, --frames N.
"""
import argparse
import math
import sys

import bpy

HEAD_RADIUS = 0.1  # metres: a human-sized head, so light and camera distances read naturally


def parse_args(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else []
    p = argparse.ArgumentParser(prog="make_example_scene.py")
    p.add_argument("--output", required=True, help="the .blend to write")
    p.add_argument("--parents", type=int, default=500, help="guide hairs")
    p.add_argument("--children", type=int, default=40, help="interpolated children per guide in renders")
    p.add_argument("--size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    p.add_argument("--shadow-resolution", type=int, default=1024)
    p.add_argument("--frames", type=int, default=3, help="frames in the animation range")
    return p.parse_args(argv)


def set_child_counts(settings, display, render):
    # child_nbr became child_percent in 4.x (the add-on's compat.py has the same switch).
    if hasattr(settings, "child_percent"):
        settings.child_percent = display
    else:
        settings.child_nbr = display
    settings.rendered_child_count = render


def make_material(name, build):
    material = bpy.data.materials.new(name)
    material.use_nodes = True
    build(material, material.node_tree)
    return material


def skin_material():
    def build(material, tree):
        bsdf = tree.nodes.get("Principled BSDF")
        bsdf.inputs["Base Color"].default_value = (0.80, 0.56, 0.46, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.6
        material.diffuse_color = (0.80, 0.56, 0.46, 1.0)
    return make_material("Skin", build)


def hair_material():
    def build(material, tree):
        for node in list(tree.nodes):
            if node.bl_idname != "ShaderNodeOutputMaterial":
                tree.nodes.remove(node)
        output = tree.nodes.get("Material Output")
        hair = tree.nodes.new("ShaderNodeBsdfHairPrincipled")
        hair.parametrization = 'MELANIN'
        hair.inputs["Melanin"].default_value = 0.55
        hair.inputs["Melanin Redness"].default_value = 0.45
        hair.inputs["Roughness"].default_value = 0.3
        tree.links.new(hair.outputs[0], output.inputs["Surface"])
        material.diffuse_color = (0.35, 0.2, 0.1, 1.0)
        # The add-on's strand opacity, stored as the ID property its PointerProperty reads, so it
        # applies whether or not the add-on is enabled while building.
        material["hair_shadow"] = {"opacity": 0.5}
    return make_material("Hair", build)


def make_head():
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24, radius=HEAD_RADIUS, location=(0, 0, 0))
    head = bpy.context.object
    head.name = "Head"
    head.scale = (0.9, 1.0, 1.08)  # a little narrower than deep, a little taller than wide
    bpy.ops.object.shade_smooth()
    bpy.ops.mesh.primitive_cylinder_add(vertices=32, radius=0.045, depth=0.14, location=(0, 0.01, -0.13))
    neck = bpy.context.object
    neck.name = "Neck"
    bpy.ops.object.shade_smooth()
    skin = skin_material()
    for obj in (head, neck):
        obj.data.materials.append(skin)
    return head, neck


def add_scalp_group(head):
    """A vertex group weighting the scalp: the top and back, fading out above the face."""
    group = head.vertex_groups.new(name="scalp")
    for v in head.data.vertices:
        x, y, z = v.co / HEAD_RADIUS
        # The face looks down -Y: keep the forehead line high at the front, low at the back.
        hairline = 0.25 - 0.55 * max(0.0, y) + 0.35 * max(0.0, -y)
        w = min(1.0, max(0.0, (z - hairline) * 4.0))
        if w > 0.0:
            group.add([v.index], w, 'REPLACE')
    return group


def add_hair(head, parents, children):
    head.modifiers.new("Hair", 'PARTICLE_SYSTEM')
    psys = head.particle_systems[0]
    psys.name = "Hair"
    psys.vertex_group_density = "scalp"
    s = psys.settings
    s.name = "Hair"
    s.type = 'HAIR'
    s.count = parents
    s.emit_from = 'FACE'
    s.use_even_distribution = True
    s.display_step = 3
    s.render_step = 4
    # Growth: along the normal, swept back (+Y) and down a little. These are velocities; the
    # hair length is 4 x normal_factor, and the object-aligned part adds to it.
    s.use_advanced_hair = True
    s.normal_factor = 0.02
    s.object_align_factor = (0.0, 0.006, -0.008)
    s.length_random = 0.3
    s.child_type = 'INTERPOLATED'
    set_child_counts(s, display=min(children, 10), render=children)
    s.child_radius = 0.02
    s.clump_factor = 0.55
    s.clump_shape = -0.2
    s.kink = 'CURL'
    s.kink_amplitude = 0.006
    s.kink_frequency = 4.0
    s.kink_shape = 0.2
    s.roughness_1 = 0.003
    s.roughness_endpoint = 0.004
    s.root_radius = 1.0
    s.tip_radius = 0.0
    s.radius_scale = 0.0012  # Cycles: radius = radius_scale / 2 at the root (0.6 mm, a thick strand)
    s.use_close_tip = True
    s.material = 2  # 1-based slot index: Skin is slot 1, Hair slot 2
    return psys


def add_lights():
    key_data = bpy.data.lights.new("Key", 'AREA')
    key_data.energy = 12.0
    key_data.size = 0.4
    key_data.color = (1.0, 0.96, 0.9)
    key = bpy.data.objects.new("Key", key_data)
    key.location = (-0.6, -0.7, 0.6)
    rim_data = bpy.data.lights.new("Rim", 'SPOT')
    rim_data.energy = 25.0
    rim_data.spot_size = math.radians(35.0)
    rim_data.spot_blend = 0.3
    rim_data.color = (0.85, 0.9, 1.0)
    rim = bpy.data.objects.new("Rim", rim_data)
    rim.location = (0.5, 0.9, 0.45)
    for obj in (key, rim):
        bpy.context.scene.collection.objects.link(obj)
        aim(obj, (0.0, 0.0, 0.02))
    return key, rim


def aim(obj, target):
    from mathutils import Vector
    direction = Vector(target) - obj.location
    obj.rotation_euler = direction.to_track_quat('-Z', 'Y').to_euler()


def add_camera(width, height):
    data = bpy.data.cameras.new("Camera")
    data.lens = 85.0
    data.clip_start = 0.05
    data.clip_end = 20.0
    camera = bpy.data.objects.new("Camera", data)
    camera.location = (0.4, -1.1, 0.15)
    bpy.context.scene.collection.objects.link(camera)
    aim(camera, (0.0, 0.0, 0.02))
    scene = bpy.context.scene
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    return camera


def animate(head, frames):
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, max(1, frames)
    head.rotation_euler = (0.0, 0.0, math.radians(-10.0))
    head.keyframe_insert("rotation_euler", frame=1)
    head.rotation_euler = (0.0, 0.0, math.radians(10.0))
    head.keyframe_insert("rotation_euler", frame=max(2, frames))
    scene.frame_set(1)


def build(args):
    bpy.ops.wm.read_homefile(use_empty=True)  # keeps enabled add-ons (read_factory_settings would not)
    scene = bpy.context.scene
    head, _ = make_head()
    head.data.materials.append(hair_material())
    add_scalp_group(head)
    add_hair(head, args.parents, args.children)
    add_lights()
    add_camera(*args.size)
    animate(head, args.frames)
    world = bpy.data.worlds.new("World")
    world.color = (0.02, 0.022, 0.025)
    scene.world = world
    scene.view_settings.view_transform = 'Standard'  # predictable 8-bit previews; EXRs stay linear
    scene.view_layers[0].use_pass_z = True
    scene["hair_shadow"] = {"shadow_resolution": args.shadow_resolution}  # read by Scene.hair_shadow
    try:
        scene.render.engine = 'HAIR_SHADOW'
    except TypeError:
        print("make_example_scene: the Hair Shadow add-on is not enabled; render with -E HAIR_SHADOW")
    bpy.ops.wm.save_as_mainfile(filepath=args.output)
    print(f"make_example_scene: wrote {args.output} ({args.parents} guides x {args.children} children)")


if __name__ == "__main__":
    build(parse_args(sys.argv))
