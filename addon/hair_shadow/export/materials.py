"""Hair and mesh material values from Blender materials (values only: node inputs with links, such
as a texture into the colour, fall back to the socket's own default value)."""
from .. import compat
from ..core import materials as core_materials

HAIR_NODE = "ShaderNodeBsdfHairPrincipled"
MIX_NODE = "ShaderNodeMixShader"
TRANSPARENT_NODE = "ShaderNodeBsdfTransparent"
DEFAULT_MESH_COLOR = (0.8, 0.8, 0.8)


def _linked_node(socket):
    """The node feeding a socket, through reroutes; None if unlinked."""
    while socket is not None and socket.is_linked:
        node = socket.links[0].from_node
        if node.bl_idname != "NodeReroute":
            return node
        socket = node.inputs[0] if node.inputs else None
    return None


def _value(node, name, default):
    socket = node.inputs.get(name)
    if socket is None or not hasattr(socket, "default_value"):
        return default
    value = socket.default_value
    return tuple(value) if hasattr(value, "__len__") else float(value)


def surface_node(material):
    """The shader node plugged into the active Material Output's Surface, or None."""
    tree = compat.material_node_tree(material)
    if tree is None:
        return None
    output = compat.material_output(tree)
    if output is None or "Surface" not in output.inputs:
        return None
    return _linked_node(output.inputs["Surface"])


def _principled_hair(node):
    return core_materials.principled_hair(
        node.parametrization, color=_value(node, "Color", (0.6, 0.4, 0.25)),
        melanin=_value(node, "Melanin", 0.8), melanin_redness=_value(node, "Melanin Redness", 1.0),
        tint=_value(node, "Tint", (1.0, 1.0, 1.0)),
        absorption=_value(node, "Absorption Coefficient", (0.245531, 0.52, 1.365)),
        roughness=_value(node, "Roughness", 0.3), radial_roughness=_value(node, "Radial Roughness", 0.3))


def hair_material(material):
    """(core HairMaterial, strand opacity, where each came from) for a hair material (or None).

    Colour: a Principled Hair BSDF on the surface (directly, or as the non-transparent input of a
    Mix Shader), else any Principled Hair BSDF in the tree, else the viewport display colour.
    Opacity: material.hair_shadow.opacity, unless the surface is Mix Shader(Transparent, BSDF) and
    the user has not ticked "Override Mix": then the mix factor's weight of the other shader.
    """
    settings = getattr(material, "hair_shadow", None) if material is not None else None
    opacity = float(settings.opacity) if settings is not None else core_materials.DEFAULT_STRAND_OPACITY
    sources = {"color": "default", "opacity": "setting"}
    if material is None:
        return core_materials.HairMaterial(), opacity, sources
    result = core_materials.HairMaterial(base_color=tuple(material.diffuse_color[:3]))
    sources["color"] = "viewport display colour"
    surface = surface_node(material)
    hair_node = None
    if surface is not None and surface.bl_idname == MIX_NODE:
        a, b = _linked_node(surface.inputs[1]), _linked_node(surface.inputs[2])
        transparent = [n is not None and n.bl_idname == TRANSPARENT_NODE for n in (a, b)]
        if transparent[0] != transparent[1]:
            transparent_input = 1 if transparent[0] else 2
            other = b if transparent[0] else a
            if settings is None or not settings.override_mix:
                opacity = core_materials.opacity_from_mix(surface.inputs[0].default_value, transparent_input)
                sources["opacity"] = "mix factor"
            if other is not None and other.bl_idname == HAIR_NODE:
                hair_node = other
        else:
            hair_node = next((n for n in (a, b) if n is not None and n.bl_idname == HAIR_NODE), None)
    elif surface is not None and surface.bl_idname == HAIR_NODE:
        hair_node = surface
    if hair_node is None:
        tree = compat.material_node_tree(material)
        hair_node = next((n for n in tree.nodes if n.bl_idname == HAIR_NODE), None) if tree else None
    if hair_node is not None:
        result = _principled_hair(hair_node)
        sources["color"] = f"Principled Hair BSDF ({hair_node.parametrization.lower()})"
    return result, opacity, sources


def mesh_color(material):
    """A mesh's linear base colour: Principled or Diffuse BSDF colour, else viewport display colour."""
    if material is None:
        return DEFAULT_MESH_COLOR
    surface = surface_node(material)
    if surface is not None:
        if surface.bl_idname == "ShaderNodeBsdfPrincipled":
            return _value(surface, "Base Color", DEFAULT_MESH_COLOR)[:3]
        if surface.bl_idname == "ShaderNodeBsdfDiffuse":
            return _value(surface, "Color", DEFAULT_MESH_COLOR)[:3]
    return tuple(material.diffuse_color[:3])


def slot_material(obj, index):
    """The material in an object's slot `index` (0-based), honouring object/data links; or None."""
    slots = obj.material_slots
    if 0 <= index < len(slots):
        return slots[index].material
    return None

