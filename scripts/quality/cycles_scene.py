"""Blender (3.4+) script of the quality study's Cycles comparison: a groom from a cyHair file (every
strand the same point count, radius and transparency in the header, as scripts/quality_study.py
writes it) over a diffuse plane (z = plane_z + plane_slope * x), a sun straight down, an orthographic camera above.
Renders the plane's shadow with Cycles, then the same without the hair.

    blender -b --factory-startup --python cycles_scene.py -- --hair groom.hair --res 256 --samples 64 \
        --out-shadowed a.exr --out-unshadowed b.exr

The hair is invisible to every ray but shadow rays; its material passes 1 - opacity of the light
per crossing (Transparent BSDF mixed with a black diffuse at the opacity), drawn as ribbons: one
crossing per strand, as our screen-aligned ribbons count it.
"""
import argparse
import math
import struct
import sys

import bpy
import numpy as np


def read_hair(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] != b"HAIR":
        raise ValueError(f"{path}: not a cyHair file")
    n, n_points, flags, segments = struct.unpack_from("<4I", data, 4)
    thickness, transparency = struct.unpack_from("<2f", data, 20)
    if flags != 2 or n_points != n * (segments + 1):
        raise ValueError(f"{path}: expected points only, {segments + 1} per strand")
    pts = np.frombuffer(data, np.float32, n_points * 3, 128).reshape(n, segments + 1, 3)
    return pts, 0.5 * thickness, 1.0 - transparency


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hair", required=True)
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--out-shadowed", required=True)
    ap.add_argument("--out-unshadowed", required=True)
    ap.add_argument("--plane-z", type=float, default=0.0, help="the plane's height at x = 0")
    ap.add_argument("--plane-slope", type=float, default=0.0, help="dz/dx of the plane (tilted about y)")
    a = ap.parse_args(sys.argv[sys.argv.index("--") + 1:])
    pts, radius, opacity = read_hair(a.hair)

    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    scene = bpy.context.scene

    # The strands as a mesh of edges (renders nothing itself), turned into hair curves by geometry
    # nodes on a Curves object: what Cycles renders as curves.
    n, m, _ = pts.shape
    mesh = bpy.data.meshes.new("strand_edges")
    idx = np.arange(n * m).reshape(n, m)
    edges = np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1)
    mesh.vertices.add(n * m)
    mesh.vertices.foreach_set("co", pts.reshape(-1).astype(np.float32))
    mesh.edges.add(len(edges))
    mesh.edges.foreach_set("vertices", edges.reshape(-1).astype(np.int32))
    mesh.update()
    edges_obj = bpy.data.objects.new("strand_edges", mesh)
    scene.collection.objects.link(edges_obj)

    curves = bpy.data.hair_curves.new("groom")
    hair = bpy.data.objects.new("groom", curves)
    scene.collection.objects.link(hair)
    tree = bpy.data.node_groups.new("EdgesToHair", 'GeometryNodeTree')
    tree.inputs.new("NodeSocketGeometry", "Geometry")
    tree.outputs.new("NodeSocketGeometry", "Geometry")
    out = tree.nodes.new("NodeGroupOutput")
    info = tree.nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = edges_obj
    info.transform_space = 'RELATIVE'
    to_curve = tree.nodes.new("GeometryNodeMeshToCurve")
    set_radius = tree.nodes.new("GeometryNodeSetCurveRadius")
    set_radius.inputs["Radius"].default_value = radius
    set_material = tree.nodes.new("GeometryNodeSetMaterial")  # the new geometry carries none
    tree.links.new(info.outputs["Geometry"], to_curve.inputs["Mesh"])
    tree.links.new(to_curve.outputs["Curve"], set_radius.inputs["Curve"])
    tree.links.new(set_radius.outputs["Curve"], set_material.inputs["Geometry"])
    tree.links.new(set_material.outputs["Geometry"], out.inputs[0])
    hair.modifiers.new("EdgesToHair", 'NODES').node_group = tree
    hair.visible_camera = hair.visible_diffuse = hair.visible_glossy = False
    hair.visible_transmission = hair.visible_volume_scatter = False
    hair.visible_shadow = True

    mat = bpy.data.materials.new("strand")
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    transparent = nt.nodes.new("ShaderNodeBsdfTransparent")
    transparent.inputs["Color"].default_value = (1, 1, 1, 1)
    black = nt.nodes.new("ShaderNodeBsdfDiffuse")
    black.inputs["Color"].default_value = (0, 0, 0, 1)
    mix = nt.nodes.new("ShaderNodeMixShader")
    mix.inputs["Fac"].default_value = opacity  # 0: transparent, 1: the black diffuse
    nt.links.new(transparent.outputs[0], mix.inputs[1])
    nt.links.new(black.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], nt.nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    curves.materials.append(mat)
    set_material.inputs["Material"].default_value = mat

    # z = plane_z + plane_slope * x, wide enough to fill the camera's 1 m square after the tilt.
    bpy.ops.mesh.primitive_plane_add(size=1.25, location=(0, 0, a.plane_z))
    plane = bpy.context.object
    plane.rotation_euler = (0.0, -math.atan(a.plane_slope), 0.0)
    pmat = bpy.data.materials.new("plane")
    pmat.use_nodes = True
    pmat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.8, 0.8, 0.8, 1)
    pmat.node_tree.nodes["Principled BSDF"].inputs["Specular"].default_value = 0.0
    pmat.node_tree.nodes["Principled BSDF"].inputs["Roughness"].default_value = 1.0
    plane.data.materials.append(pmat)

    sun_data = bpy.data.lights.new("sun", 'SUN')
    sun_data.energy = 3.0
    sun_data.angle = 0.0
    sun = bpy.data.objects.new("sun", sun_data)  # default orientation: light travels along -Z
    scene.collection.objects.link(sun)

    cam_data = bpy.data.cameras.new("camera")
    cam_data.type = 'ORTHO'
    cam_data.ortho_scale = 1.0
    cam_data.clip_end = 10.0
    cam = bpy.data.objects.new("camera", cam_data)
    cam.location = (0, 0, 2)
    scene.collection.objects.link(cam)
    scene.camera = cam

    world = scene.world or bpy.data.worlds.new("world")
    scene.world = world
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0

    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.device = 'CPU'
    c.samples = a.samples
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = 0
    c.pixel_filter_type = 'BOX'
    c.filter_width = 1.0
    c.max_bounces = 0
    c.transparent_max_bounces = 1024  # the default 8 would make every deeper shadow ray opaque
    scene.cycles_curves.shape = 'RIBBONS'
    scene.render.resolution_x = scene.render.resolution_y = a.res
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.view_settings.view_transform = 'Standard'
    scene.view_settings.look = 'None'
    scene.view_settings.exposure = 0.0
    scene.render.image_settings.file_format = 'OPEN_EXR'
    scene.render.image_settings.color_depth = '32'
    scene.render.image_settings.exr_codec = 'ZIP'
    scene.render.image_settings.color_mode = 'RGB'

    for path, with_hair in ((a.out_shadowed, True), (a.out_unshadowed, False)):
        hair.hide_render = not with_hair
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        print(f"cycles_scene: wrote {path}", flush=True)


main()
