"""Every Blender-version difference the add-on meets, in one place (3.4.1 measured; 3.6 to 5.x by
feature detection, never by version compares where a property can be asked for directly).

| area                        | 3.4 / 3.6                    | 4.x / 5.x                                          |
|-----------------------------|------------------------------|----------------------------------------------------|
| RenderEngine.__init__       | called without arguments     | 4.4+ passes arguments (engine.py: *args, super)    |
| RenderPass.rect.foreach_set | wants (pixels, channels)     | also a flat array                                  |
| child count setting         | ParticleSettings.child_nbr   | child_percent                                      |
| face smoothing              | MeshPolygon.use_smooth       | 4.1+ `sharp_face` attribute                        |
| loop triangles              | calc_loop_triangles() needed | computed on access                                 |
| Curves positions            | position_data                | attributes["position"] as fallback                 |
| light "Cast Shadow"         | Light.cycles.cast_shadow     | Light.use_shadow                                   |
| light exposure              | absent                       | Light.exposure (4.x): power * 2^exposure           |
| Material.use_nodes          | False ignores the node tree  | deprecated in 5.x (always nodes)                   |
| package name                | "hair_shadow"                | 4.2+ "bl_ext.<repo>.hair_shadow": relative imports |
"""
import bpy
import numpy as np

BLENDER_VERSION = bpy.app.version


# ---- render result ---------------------------------------------------------------------------

def set_pass_rect(render_pass, pixels):
    """Writes (n, channels) float32 pixels into a RenderPass (rect.foreach_set: ~100x faster than
    assigning rect). 3.4 accepts only the shaped array; versions that expect a flat one get it."""
    try:
        render_pass.rect.foreach_set(pixels)
    except (TypeError, ValueError, RuntimeError):
        render_pass.rect.foreach_set(np.ascontiguousarray(pixels).ravel())


# ---- particles ---------------------------------------------------------------------------------

def set_child_counts(settings, display, render):
    """Children per parent in the viewport and in renders (child_nbr became child_percent in 4.x)."""
    if hasattr(settings, "child_percent"):
        settings.child_percent = display
    else:
        settings.child_nbr = display
    settings.rendered_child_count = render


# ---- meshes ------------------------------------------------------------------------------------

def loop_triangles(mesh):
    if hasattr(mesh, "calc_loop_triangles"):
        mesh.calc_loop_triangles()
    return mesh.loop_triangles


def any_smooth_face(mesh):
    """True when some face is smooth-shaded (then vertex normals are worth passing). MeshPolygon.
    use_smooth exists throughout (a view of the `sharp_face` attribute from 4.1)."""
    n = len(mesh.polygons)
    if n == 0:
        return False
    values = np.empty(n, dtype=bool)
    if "use_smooth" in bpy.types.MeshPolygon.bl_rna.properties:
        mesh.polygons.foreach_get("use_smooth", values)
        return bool(values.any())
    sharp = mesh.attributes.get("sharp_face")
    if sharp is None:
        return True
    sharp.data.foreach_get("value", values)
    return not bool(values.all())


def vertex_normals(mesh, out):
    """Per-vertex normals into out (n * 3 float32)."""
    if hasattr(mesh, "vertex_normals"):
        mesh.vertex_normals.foreach_get("vector", out)
    else:
        mesh.vertices.foreach_get("normal", out)


# ---- curves ------------------------------------------------------------------------------------

def curves_positions(curves, out):
    """Evaluated point positions into out (n * 3 float32), object space."""
    if hasattr(curves, "position_data"):
        curves.position_data.foreach_get("vector", out)
    else:
        curves.attributes["position"].data.foreach_get("vector", out)


def curves_offsets(curves, out):
    """curve_offset_data: curves + 1 entries, first 0, last the point count."""
    curves.curve_offset_data.foreach_get("value", out)


# ---- lights --------------------------------------------------------------------------------------

def light_power(light):
    """Energy in Blender's units, with 4.x's exposure (power * 2^exposure) applied."""
    return float(light.energy) * 2.0 ** float(getattr(light, "exposure", 0.0))


def light_casts_shadow(light):
    """Cycles' "Cast Shadow": Light.cycles.cast_shadow in 3.x, Light.use_shadow from 4.0."""
    cycles = getattr(light, "cycles", None)
    if BLENDER_VERSION < (4, 0, 0) and cycles is not None and hasattr(cycles, "cast_shadow"):
        return bool(cycles.cast_shadow)
    return bool(getattr(light, "use_shadow", True))


# ---- objects and materials -----------------------------------------------------------------------

def ray_visibility(obj):
    """(visible_camera, visible_shadow): Cycles' per-object ray visibility (Object.visible_* since 3.0)."""
    return bool(getattr(obj, "visible_camera", True)), bool(getattr(obj, "visible_shadow", True))


def material_node_tree(material):
    """The node tree a render would use, or None (3.x/4.x: only with use_nodes; 5.x: always)."""
    if material is None or material.node_tree is None:
        return None
    if not getattr(material, "use_nodes", True) and BLENDER_VERSION < (5, 0, 0):
        return None
    return material.node_tree


def material_output(node_tree):
    """The active Material Output node for Cycles-like engines, or None."""
    for target in ("CYCLES", "ALL"):
        try:
            node = node_tree.get_output_node(target)
        except (TypeError, AttributeError):
            node = None
        if node is not None:
            return node
    return next((n for n in node_tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"), None)


# ---- registration ---------------------------------------------------------------------------------

def compatible_panels():
    """Blender's own panels that suit this engine (the RenderEngine template's get_panels idiom):
    those listing BLENDER_RENDER, minus ones that would show settings we ignore."""
    exclude = {"VIEWLAYER_PT_filter", "VIEWLAYER_PT_layer_passes", "RENDER_PT_freestyle"}
    panels = []
    for panel in bpy.types.Panel.__subclasses__():
        if "BLENDER_RENDER" in getattr(panel, "COMPAT_ENGINES", ()) and panel.__name__ not in exclude:
            panels.append(panel)
    return panels


# ---- viewport drawing ----------------------------------------------------------------------------

def image_shader():
    """The builtin image shader: 'IMAGE' from 3.4 on (4.0 removed the '2D_IMAGE' alias)."""
    import gpu
    try:
        return gpu.shader.from_builtin('IMAGE')
    except ValueError:
        return gpu.shader.from_builtin('2D_IMAGE')


def shader_depth_write(info):
    """Declares that a create-info shader writes gl_FragDepth where the API asks for it (newer
    versions: GPUShaderCreateInfo.depth_write; 3.4 has none and OpenGL needs none)."""
    if hasattr(info, "depth_write"):
        try:
            info.depth_write('ANY')
        except Exception:
            pass
