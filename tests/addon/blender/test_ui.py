"""Panels: background Blender cannot draw, so each panel's draw() runs against a recording layout
that checks every property it shows exists on its data (a renamed property fails here, not in a
user's Properties editor)."""
import types
import unittest

import bpy

import helpers
from hair_shadow import ui


class RecordingLayout:
    def __init__(self, test, shown):
        self.test, self.shown = test, shown
        self.use_property_split = self.use_property_decorate = False

    def prop(self, data, name, **kwargs):
        self.test.assertIn(name, data.bl_rna.properties, f"{type(data).__name__} has no property {name}")
        self.shown.append(name)

    def label(self, **kwargs):
        pass

    def column(self, **kwargs):
        return self

    row = box = column


class PanelsTest(unittest.TestCase):
    def test_every_panel_draws_existing_properties(self):
        scene = helpers.new_scene()
        light = helpers.add_light('SPOT').data
        material = bpy.data.materials.new("M")
        context = types.SimpleNamespace(scene=scene, light=light, material=material, view_layer=scene.view_layers[0],
                                        engine=helpers.ENGINE)
        for panel in ui.classes:
            with self.subTest(panel=panel.__name__):
                self.assertTrue(panel.poll(context))
                shown = []
                panel.draw(types.SimpleNamespace(layout=RecordingLayout(self, shown)), context)
                self.assertTrue(shown)
        for method, backend in (('dc', 'vulkan'), ('uniform', 'cpu'), ('osm', 'auto'), ('dom', 'auto'),
                                ('depth', 'auto')):
            scene.hair_shadow.method, scene.hair_shadow.backend = method, backend
            shown = []
            ui.RENDER_PT_hair_shadow.draw(types.SimpleNamespace(layout=RecordingLayout(self, shown)), context)
            self.assertIn("method", shown)
        for kind in ('SUN', 'POINT', 'AREA'):
            light.type = kind
            light = bpy.data.lights[light.name]  # a type change gives the data-block another RNA type
            context.light = light
            shown = []
            ui.DATA_PT_hair_shadow_light.draw(types.SimpleNamespace(layout=RecordingLayout(self, shown)), context)
            self.assertIn("shadow_resolution", shown)

    def test_panels_hidden_for_other_engines(self):
        scene = helpers.new_scene()
        context = types.SimpleNamespace(scene=scene, light=None, material=None, engine='CYCLES')
        self.assertFalse(ui.RENDER_PT_hair_shadow.poll(context))
