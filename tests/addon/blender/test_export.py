"""Export: the arrays handed to the library against co_hair and foreach_get references computed the
plain way, and what is honoured (steps, children, display percentage, visibility, materials)."""
import math
import unittest

import bpy
import numpy as np

import helpers
from hair_shadow import native
from hair_shadow.core import hair as core_hair
from hair_shadow.export import particle_cache, particles, scene as scene_export
from hair_shadow.export.materials import hair_material


def export_viewport():
    return scene_export.export_scene(bpy.context.evaluated_depsgraph_get())


def strands_of(hair):
    return [hair.points[a:b] for a, b in zip(hair.offsets[:-1], hair.offsets[1:])]


class ParticleHairTest(unittest.TestCase):
    def setUp(self):
        helpers.new_scene()
        helpers.add_camera()

    def check_against_co_hair(self, obj, expect_children):
        depsgraph, obj_eval = helpers.evaluated(obj)
        psys = obj_eval.particle_systems[0]
        first, count, per_strand = particles.strand_range(psys, render=False)
        parents = len(psys.particles)
        self.assertEqual(first, parents if expect_children else 0)
        reference = helpers.co_hair_reference(obj_eval, psys, first, count, per_strand)
        data = export_viewport()
        self.assertEqual(len(data.hair), 1)
        hair = data.hair[0]
        self.assertEqual(hair.strand_count, len(reference))
        for got, ref in zip(strands_of(hair), reference):
            np.testing.assert_allclose(got, np.array(ref, np.float32), atol=1e-6)
        return hair, psys, per_strand

    def test_parents_only(self):
        obj = helpers.add_hair_emitter(parents=150, display_step=3)
        hair, psys, per_strand = self.check_against_co_hair(obj, expect_children=False)
        self.assertEqual(hair.strand_count, 150)
        self.assertEqual(per_strand, 2 ** 3 + 1)
        self.assertEqual(len(hair.points), 150 * 9)
        self.assertIsNone(hair.transform)  # co_hair is world space already

    def test_interpolated_children_replace_parents(self):
        obj = helpers.add_hair_emitter(parents=60, children=5, render_children=20)
        s = obj.particle_systems[0].settings
        s.clump_factor = 0.5
        s.kink = 'CURL'
        s.kink_amplitude = 0.1
        hair, psys, _ = self.check_against_co_hair(obj, expect_children=True)
        self.assertEqual(hair.strand_count, 60 * 5)

    def test_simple_children(self):
        obj = helpers.add_hair_emitter(parents=40, children=4)
        obj.particle_systems[0].settings.child_type = 'SIMPLE'
        hair, _, _ = self.check_against_co_hair(obj, expect_children=True)
        self.assertEqual(hair.strand_count, 40 * 4)

    def test_display_percentage_filters_zero_strands(self):
        for children in (0, 6):
            with self.subTest(children=children):
                helpers.new_scene()
                helpers.add_camera()
                obj = helpers.add_hair_emitter(parents=200, children=children)
                obj.particle_systems[0].settings.display_percentage = 50
                hair, _, _ = self.check_against_co_hair(obj, expect_children=bool(children))
                expected = 200 * max(children, 1) // 2
                self.assertLess(abs(hair.strand_count - expected), 0.2 * expected)
                lengths = np.array([np.abs(s).sum() for s in strands_of(hair)])
                self.assertTrue(np.all(lengths > 0), "an all-zero strand was exported")

    def test_bulk_path_cache_read_equals_co_hair_bit_for_bit(self):
        """particle_cache reads the path cache directly; it must give co_hair's exact floats (zeros
        included) in every layout the export meets, and the whole export must equal the one made
        with one co_hair call per point."""
        def emitter_moved(obj):
            obj.location, obj.rotation_euler, obj.scale = (0.3, -0.2, 0.5), (0.3, 0.2, 0.1), (1.2, 1.2, 1.2)

        def kinked(obj):
            s = obj.particle_systems[0].settings
            s.kink, s.kink_amplitude, s.clump_factor, s.roughness_2 = 'CURL', 0.1, 0.5, 0.1

        def simple(obj):
            obj.particle_systems[0].settings.child_type = 'SIMPLE'

        def percent(obj):
            obj.particle_systems[0].settings.display_percentage = 40

        cases = [("parents", dict(parents=150, display_step=3), [emitter_moved]),
                 ("interpolated children", dict(parents=60, children=6), [emitter_moved, kinked]),
                 ("simple children", dict(parents=40, children=4), [simple]),
                 ("parents 40 %", dict(parents=200), [percent]),
                 ("children 40 %", dict(parents=100, children=8), [percent, kinked])]
        for name, kwargs, edits in cases:
            with self.subTest(case=name):
                helpers.new_scene()
                helpers.add_camera()
                obj = helpers.add_hair_emitter(**kwargs)
                for edit in edits:
                    edit(obj)
                depsgraph, obj_eval = helpers.evaluated(obj)
                psys = obj_eval.particle_systems[0]
                first, count, per_strand = particles.strand_range(psys, render=False)
                bulk = particle_cache.co_hair_bulk(obj_eval, psys, first, count, per_strand,
                                                   len(psys.particles), len(psys.child_particles))
                self.assertIsNotNone(bulk, "the path cache read fell back to co_hair")
                slow = particles.co_hair_points_per_call(obj_eval, psys, first, count, per_strand)
                self.assertTrue(np.array_equal(bulk, slow), f"max |difference| {np.abs(bulk - slow).max()}")
                fast_export = export_viewport().hair[0]
                original = particle_cache.co_hair_bulk
                particle_cache.co_hair_bulk = lambda *args: None  # forces the per-call path
                try:
                    slow_export = export_viewport().hair[0]
                finally:
                    particle_cache.co_hair_bulk = original
                for field in ("points", "offsets", "radius"):
                    a, b = getattr(fast_export, field), getattr(slow_export, field)
                    self.assertEqual(a.dtype, b.dtype, field)
                    self.assertTrue(np.array_equal(a, b), field)

    def test_bulk_read_refuses_a_layout_it_cannot_check(self):
        """A system whose cache does not match what RNA says (here: counts asked beyond it) is not
        read; the caller then uses co_hair."""
        obj = helpers.add_hair_emitter(parents=50, children=3)
        depsgraph, obj_eval = helpers.evaluated(obj)
        psys = obj_eval.particle_systems[0]
        first, count, per_strand = particles.strand_range(psys, render=False)
        self.assertIsNone(particle_cache.co_hair_bulk(obj_eval, psys, first, count + 1, per_strand,
                                                      len(psys.particles), len(psys.child_particles)))
        self.assertIsNone(particle_cache.co_hair_bulk(obj_eval, psys, first, count, per_strand + 1,
                                                      len(psys.particles), len(psys.child_particles)))

    def test_radius_profile_as_cycles(self):
        obj = helpers.add_hair_emitter(parents=20, display_step=3)
        obj.scale = (2.0, 2.0, 2.0)
        s = obj.particle_systems[0].settings
        s.root_radius, s.tip_radius, s.radius_scale, s.shape, s.use_close_tip = 1.5, 0.25, 0.02, 0.4, True
        hair = export_viewport().hair[0]
        for strand, (a, b) in zip(strands_of(hair), zip(hair.offsets[:-1], hair.offsets[1:])):
            seg = [0.0] + [float(np.linalg.norm(strand[i] - strand[i - 1])) for i in range(1, len(strand))]
            total = sum(seg)
            along = 0.0
            for i in range(len(strand)):
                along += seg[i]
                t = along / total
                r = (1.0 - t) ** (1.0 / (1.0 - 0.4))  # Cycles shaperadius, shape > 0
                half = 0.5 * 0.02 * 2.0                # radius_scale / 2, times the object's scale
                expected = r * (half * 1.5 - half * 0.25) + half * 0.25
                if i == len(strand) - 1:
                    expected = 0.0                     # close tip
                self.assertAlmostEqual(float(hair.radius[a + i]), expected, places=6)

    def test_render_mode_uses_render_step_and_children(self):
        helpers.add_hair_emitter(parents=30, children=2, render_children=7, display_step=2, render_step=3)
        helpers.add_light('SUN')
        helpers.render()
        info = helpers.last_frame()
        self.assertEqual(info["mode"], 'RENDER')
        self.assertEqual(info["strands"], 30 * 7)
        self.assertEqual(info["points"], 30 * 7 * (2 ** 3 + 1))
        self.assertIsNone(info["error"])

    def test_show_emitter_and_modifier_toggle(self):
        obj = helpers.add_hair_emitter(parents=50)
        helpers.add_light('SUN')
        helpers.render()
        self.assertGreater(helpers.last_frame()["triangles"], 0)
        obj.show_instancer_for_render = False
        helpers.render()
        self.assertEqual(helpers.last_frame()["triangles"], 0)   # emitter hidden
        self.assertEqual(helpers.last_frame()["strands"], 50)    # its hair still renders
        obj.modifiers["Hair"].show_render = False
        helpers.render()
        self.assertEqual(helpers.last_frame()["strands"], 0)

    def test_instanced_emitter_hair_follows_instance(self):
        obj = helpers.add_hair_emitter(parents=30, location=(0.0, 0.0, 0.0))
        collection = bpy.data.collections.new("Groom")
        bpy.context.scene.collection.children.link(collection)
        bpy.context.scene.collection.objects.unlink(obj)
        collection.objects.link(obj)
        bpy.context.view_layer.layer_collection.children["Groom"].exclude = True
        empty = helpers.link(bpy.data.objects.new("Instance", None))
        empty.instance_type = 'COLLECTION'
        empty.instance_collection = collection
        empty.location = (3.0, 0.0, 0.0)
        data = export_viewport()
        self.assertEqual(len(data.hair), 1)
        hair = data.hair[0]
        world = hair.points.astype(np.float64)
        if hair.transform is not None:
            world = world @ hair.transform[:3, :3].T + hair.transform[:3, 3]
        # Roots lie on the unit sphere around the instance's origin, tips within the hair length.
        roots = world[hair.offsets[:-1]]
        np.testing.assert_allclose(np.linalg.norm(roots - (3.0, 0.0, 0.0), axis=1), 1.0, atol=0.02)
        self.assertEqual(len(data.meshes), 1)
        np.testing.assert_allclose(data.meshes[0].transform[:3, 3], (3.0, 0.0, 0.0), atol=1e-6)


class CurvesTest(unittest.TestCase):
    def setUp(self):
        helpers.new_scene()
        helpers.add_camera()
        emitter = helpers.add_hair_emitter(parents=80)
        bpy.ops.curves.convert_from_particle_system()
        self.curves = bpy.context.object
        emitter.hide_render = emitter.hide_viewport = True
        self.assertEqual(self.curves.type, 'CURVES')

    def add_radius_nodes(self, radius):
        tree = bpy.data.node_groups.new("SubdivideAndRadius", 'GeometryNodeTree')
        tree.inputs.new("NodeSocketGeometry", "Geometry")
        tree.outputs.new("NodeSocketGeometry", "Geometry")
        group_in, group_out = tree.nodes.new("NodeGroupInput"), tree.nodes.new("NodeGroupOutput")
        subdivide = tree.nodes.new("GeometryNodeSubdivideCurve")
        subdivide.inputs["Cuts"].default_value = 2
        set_radius = tree.nodes.new("GeometryNodeSetCurveRadius")
        set_radius.inputs["Radius"].default_value = radius
        tree.links.new(group_in.outputs[0], subdivide.inputs["Curve"])
        tree.links.new(subdivide.outputs[0], set_radius.inputs["Curve"])
        tree.links.new(set_radius.outputs[0], group_out.inputs[0])
        self.curves.modifiers.new("GN", 'NODES').node_group = tree

    def test_positions_offsets_against_foreach_get(self):
        self.curves.location = (0.5, -1.0, 2.0)
        self.curves.scale = (2.0, 2.0, 2.0)
        depsgraph, curves_eval = helpers.evaluated(self.curves)
        n = len(curves_eval.data.points)
        ref_points = np.empty(n * 3, np.float32)
        curves_eval.data.position_data.foreach_get("vector", ref_points)
        ref_offsets = np.empty(len(curves_eval.data.curves) + 1, np.int32)
        curves_eval.data.curve_offset_data.foreach_get("value", ref_offsets)
        data = export_viewport()
        self.assertEqual(len(data.hair), 1)
        hair = data.hair[0]
        np.testing.assert_array_equal(hair.points, ref_points.reshape(-1, 3))
        np.testing.assert_array_equal(hair.offsets, ref_offsets)
        np.testing.assert_allclose(hair.transform, np.array(self.curves.matrix_world), atol=1e-6)
        self.assertIsNone(hair.radius)  # no radius attribute: Cycles' default, in object space
        self.assertAlmostEqual(hair.default_radius, 0.005, places=6)
        # The library scales it with the transform (hairshadow.h): twice as thick, as Cycles draws it.
        self.assertAlmostEqual(hair.default_radius * core_hair.uniform_scale(hair.transform), 0.005 * 2.0, places=6)

    def test_geometry_nodes_output_and_radius(self):
        self.add_radius_nodes(0.02)
        original_points = len(self.curves.data.points)
        depsgraph, curves_eval = helpers.evaluated(self.curves)
        n = len(curves_eval.data.points)
        self.assertGreater(n, original_points)  # subdivided by the modifier
        ref_radius = np.empty(n, np.float32)
        curves_eval.data.attributes["radius"].data.foreach_get("value", ref_radius)
        hair = export_viewport().hair[0]
        self.assertEqual(len(hair.points), n)
        np.testing.assert_allclose(hair.radius, ref_radius)
        np.testing.assert_allclose(hair.radius, 0.02, rtol=1e-6)


class MeshLightCameraTest(unittest.TestCase):
    def setUp(self):
        helpers.new_scene()

    def test_mesh_triangles_world_space_and_instancing(self):
        bpy.ops.mesh.primitive_monkey_add()
        monkey = bpy.context.object
        monkey.location = (1.0, 2.0, 3.0)
        depsgraph, monkey_eval = helpers.evaluated(monkey)
        mesh = monkey_eval.to_mesh()
        mesh.calc_loop_triangles()
        ref_tris = np.empty(len(mesh.loop_triangles) * 3, np.int32)
        mesh.loop_triangles.foreach_get("vertices", ref_tris)
        ref_co = np.empty(len(mesh.vertices) * 3, np.float32)
        mesh.vertices.foreach_get("co", ref_co)
        monkey_eval.to_mesh_clear()
        helpers.add_camera()
        data = export_viewport()
        self.assertEqual(len(data.meshes), 1)
        m = data.meshes[0]
        np.testing.assert_array_equal(m.indices, ref_tris)
        np.testing.assert_array_equal(m.positions.ravel(), ref_co)
        np.testing.assert_allclose(m.transform, np.array(monkey.matrix_world), atol=1e-6)
        # Instancing on the vertices of a 4-vertex plane: 4 instances of the one monkey.
        bpy.ops.mesh.primitive_plane_add(size=4.0)
        plane = bpy.context.object
        monkey.parent = plane
        plane.instance_type = 'VERTS'
        depsgraph = bpy.context.evaluated_depsgraph_get()
        expected = sorted(tuple(np.round(np.array(i.matrix_world)[:3, 3], 4)) for i in depsgraph.object_instances
                          if i.object.name.startswith("Suzanne"))
        data = export_viewport()
        monkeys = [m for m in data.meshes if m.name.startswith("Suzanne")]
        self.assertGreaterEqual(len(monkeys), 4)  # four instances (plus the original, as Blender draws it)
        self.assertEqual(sorted(tuple(np.round(m.transform[:3, 3], 4)) for m in monkeys), expected)
        self.assertIs(monkeys[0].positions, monkeys[-1].positions)  # geometry read once

    def test_material_slots_split_mesh(self):
        bpy.ops.mesh.primitive_cube_add()
        cube = bpy.context.object
        red, blue = bpy.data.materials.new("Red"), bpy.data.materials.new("Blue")
        red.diffuse_color, blue.diffuse_color = (1, 0, 0, 1), (0, 0, 1, 1)
        cube.data.materials.append(red)
        cube.data.materials.append(blue)
        cube.data.polygons[0].material_index = 1
        helpers.add_camera()
        data = export_viewport()
        self.assertEqual(sorted(m.triangle_count for m in data.meshes), [2, 10])
        colors = {m.triangle_count: m.color for m in data.meshes}
        np.testing.assert_allclose(colors[10], (1, 0, 0))
        np.testing.assert_allclose(colors[2], (0, 0, 1))

    def test_lights(self):
        helpers.add_camera()
        helpers.add_light('SUN', location=(0, 0, 5), energy=4.0, angle=math.radians(5.0))
        helpers.add_light('SPOT', location=(3, 0, 0), energy=800.0, spot_size=math.radians(40.0),
                                 spot_blend=0.3, shadow_soft_size=0.2)
        helpers.add_light('POINT', location=(0, 3, 0), energy=100.0, color=(1.0, 0.5, 0.25))
        area = helpers.add_light('AREA', location=(0, -3, 0), energy=50.0, shape='RECTANGLE', size=1.0, size_y=3.0)
        area.data.hair_shadow.shadow_resolution = 2048
        lights = {l.name: l for l in export_viewport().lights}
        self.assertEqual(set(lights), {"Sun", "Spot", "Point", "Area"})
        self.assertEqual(lights["Sun"].type, native.LightType.SUN)
        np.testing.assert_allclose(lights["Sun"].direction, (0, 0, -1), atol=1e-6)  # aimed at the origin
        self.assertAlmostEqual(lights["Sun"].power, 4.0)
        self.assertAlmostEqual(lights["Sun"].angle, math.radians(5.0), places=6)
        self.assertEqual(lights["Spot"].type, native.LightType.SPOT)
        np.testing.assert_allclose(lights["Spot"].position, (3, 0, 0), atol=1e-6)
        np.testing.assert_allclose(lights["Spot"].direction, (-1, 0, 0), atol=1e-6)
        self.assertAlmostEqual(lights["Spot"].spot_size, math.radians(40.0), places=6)
        self.assertAlmostEqual(lights["Spot"].spot_blend, 0.3, places=6)
        self.assertAlmostEqual(lights["Spot"].size, 0.2, places=6)
        np.testing.assert_allclose(lights["Point"].color, (1.0, 0.5, 0.25))
        self.assertAlmostEqual(lights["Area"].size, 2.0, places=6)
        self.assertEqual(lights["Area"].shadow_resolution, 2048)
        self.assertEqual(lights["Sun"].shadow_resolution, 0)

    def test_camera_values(self):
        camera = helpers.add_camera(location=(1, -5, 2), lens=35.0, sensor_fit='VERTICAL', sensor_height=20.0,
                                    shift_x=0.1, shift_y=-0.05, clip_start=0.5, clip_end=50.0)
        camera.scale = (3.0, 3.0, 3.0)  # renders unscaled
        c = export_viewport().camera
        self.assertEqual(c.type, native.CameraType.PERSPECTIVE)
        self.assertEqual(c.sensor_fit, native.SensorFit.VERTICAL)
        self.assertAlmostEqual(c.lens_mm, 35.0, places=5)
        self.assertAlmostEqual(c.sensor_height_mm, 20.0, places=5)
        self.assertAlmostEqual(c.shift_x, 0.1, places=6)
        self.assertAlmostEqual(c.shift_y, -0.05, places=6)
        self.assertAlmostEqual(c.clip_start, 0.5, places=6)
        np.testing.assert_allclose(c.camera_to_world, np.array(camera.matrix_world.normalized()), atol=1e-6)
        camera.data.type = 'PANO'
        with self.assertRaises(ValueError):
            export_viewport()

    def test_visibility_flags(self):
        helpers.add_camera()
        bpy.ops.mesh.primitive_cube_add(location=(0, 0, 0))
        cube = bpy.context.object
        bpy.ops.mesh.primitive_cube_add(location=(3, 0, 0))
        hidden = bpy.context.object
        hidden.hide_render = True  # the viewport depsgraph keeps it; a render leaves it out
        helpers.add_light('SUN')
        helpers.render()
        self.assertEqual(helpers.last_frame()["meshes"], 1)
        cube.visible_camera = cube.visible_shadow = False
        helpers.render()
        self.assertEqual(helpers.last_frame()["meshes"], 0)
        cube.visible_camera, cube.visible_shadow = True, False
        helpers.render()
        self.assertEqual(helpers.last_frame()["meshes"], 1)  # drawn; flagged as not casting
        self.assertFalse(any("visibility" in w for w in helpers.last_frame()["warnings"]))
        from hair_shadow.export import scene as scene_export
        data = scene_export.export_scene(bpy.context.evaluated_depsgraph_get())
        flags = [(m.visible_camera, m.casts_shadow) for m in data.meshes if m.name.startswith(cube.name + "[")]
        self.assertEqual(flags, [(True, False)])


class MaterialTest(unittest.TestCase):
    def setUp(self):
        helpers.new_scene()

    def material(self, build):
        material = bpy.data.materials.new("M")
        material.use_nodes = True
        tree = material.node_tree
        for node in list(tree.nodes):
            if node.bl_idname != "ShaderNodeOutputMaterial":
                tree.nodes.remove(node)
        build(material, tree, tree.nodes["Material Output"])
        return material

    def hair_node(self, tree, parametrization):
        node = tree.nodes.new("ShaderNodeBsdfHairPrincipled")
        node.parametrization = parametrization
        return node

    def test_principled_hair_color_and_melanin(self):
        def color(m, tree, out):
            node = self.hair_node(tree, 'COLOR')
            node.inputs["Color"].default_value = (0.2, 0.4, 0.6, 1.0)
            node.inputs["Roughness"].default_value = 0.25
            tree.links.new(node.outputs[0], out.inputs["Surface"])
        result, opacity, sources = hair_material(self.material(color))
        self.assertFalse(result.use_melanin)
        np.testing.assert_allclose(result.base_color, (0.2, 0.4, 0.6), atol=1e-6)
        self.assertAlmostEqual(result.roughness, 0.25, places=6)
        self.assertEqual(sources["opacity"], "setting")

        def melanin(m, tree, out):
            node = self.hair_node(tree, 'MELANIN')
            node.inputs["Melanin"].default_value = 0.3
            node.inputs["Melanin Redness"].default_value = 0.7
            tree.links.new(node.outputs[0], out.inputs["Surface"])
        result, _, _ = hair_material(self.material(melanin))
        self.assertTrue(result.use_melanin)
        self.assertAlmostEqual(result.melanin, 0.3, places=6)
        self.assertAlmostEqual(result.melanin_redness, 0.7, places=6)

    def test_absorption_becomes_its_colour(self):
        from hair_shadow.core.materials import color_from_absorption

        def absorption(m, tree, out):
            node = self.hair_node(tree, 'ABSORPTION')
            node.inputs["Absorption Coefficient"].default_value = (0.5, 1.0, 2.0)
            tree.links.new(node.outputs[0], out.inputs["Surface"])
        result, _, _ = hair_material(self.material(absorption))
        np.testing.assert_allclose(result.base_color, color_from_absorption((0.5, 1.0, 2.0), 0.3), atol=1e-5)

    def test_mix_with_transparent_gives_opacity(self):
        def mix(m, tree, out):
            node = tree.nodes.new("ShaderNodeMixShader")
            node.inputs[0].default_value = 0.3
            transparent = tree.nodes.new("ShaderNodeBsdfTransparent")
            hair = self.hair_node(tree, 'COLOR')
            tree.links.new(transparent.outputs[0], node.inputs[1])
            tree.links.new(hair.outputs[0], node.inputs[2])
            tree.links.new(node.outputs[0], out.inputs["Surface"])
        material = self.material(mix)
        material.hair_shadow.opacity = 0.9
        _, opacity, sources = hair_material(material)
        self.assertAlmostEqual(opacity, 0.3, places=6)  # fac weights the second input: the hair
        self.assertEqual(sources["opacity"], "mix factor")
        self.assertTrue(sources["color"].startswith("Principled Hair"))
        material.hair_shadow.override_mix = True
        _, opacity, _ = hair_material(material)
        self.assertAlmostEqual(opacity, 0.9, places=6)

    def test_viewport_colour_fallback(self):
        material = bpy.data.materials.new("Plain")
        material.diffuse_color = (0.1, 0.2, 0.3, 1.0)
        result, opacity, sources = hair_material(material)
        np.testing.assert_allclose(result.base_color, (0.1, 0.2, 0.3), atol=1e-6)
        self.assertEqual(sources["color"], "viewport display colour")
        self.assertAlmostEqual(opacity, material.hair_shadow.opacity)

    def test_particle_material_slot_reaches_hair(self):
        obj = helpers.add_hair_emitter(parents=10)
        helpers.add_camera()
        obj.data.materials.append(bpy.data.materials.new("Skin"))
        hair_mat = helpers.hair_material(obj, opacity=0.35)
        hair_mat.diffuse_color = (0.9, 0.1, 0.1, 1.0)
        obj.particle_systems[0].settings.material = 2
        hair = export_viewport().hair[0]
        self.assertAlmostEqual(hair.opacity, 0.35, places=6)
        np.testing.assert_allclose(hair.material["base_color"], (0.9, 0.1, 0.1), atol=1e-6)
