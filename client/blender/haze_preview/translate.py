"""The active Blender scene as a Haze scene (../shared/SPEC.md section 2), with the notes of
what could not be translated. Pure data in, data out: no network, no UI.

Frames. Haze renders in the VDB file's own world frame; Blender places the file's world in
its own through the volume object's matrix M, and draws voxel (i, j, k) at G (i+1/2, j+1/2,
k+1/2) where OpenVDB puts it at G (i, j, k) (G: the grid's index-to-world transform). So a
Blender world point x maps to Haze as M^-1 x - L (1/2, 1/2, 1/2), L being G's linear part, and
a direction d as M^-1 d. Lengths in that frame are k times Blender's world lengths, k = the cube
root of |det M^-1|, so point intensities are multiplied by k^2 (exact for uniform scale only).
Density: Blender's volume render space 'OBJECT' (the default) measures it per object unit,
which is the VDB's unit, so it passes unchanged; 'WORLD' measures it per world unit, so it is
divided by k.

Units (Blender's conventions, docs/DCC.md):
- Sun: `energy` is irradiance in W/m^2, Haze's directional intensity (irradiance).
- Point and spot: `energy` P is radiant flux in W, emitted uniformly over the sphere, so the
  radiant intensity is I = P / (4 pi) W/sr (a spot is a masked point light: no cone
  normalisation).
- Spot cone: outer half-angle = spot_size / 2; Blender's blend smooths the cosine from
  cos(outer) over (1 - cos(outer)) * spot_blend, so cos(inner) = cos(outer) + (1 - cos(outer)) * blend.
- Principled Volume (absorption colour black): extinction = Density, albedo = Color,
  anisotropy = Anisotropy.
- Its emission, as Cycles computes it (svm_node_principled_volume), per unit length and
  independent of the density: Emission Strength * Emission Color, plus Blackbody Tint *
  sigma_SB / pi * 1e-6 * mix(1, T^4, Blackbody Intensity) * colour(T), T = Temperature *
  max(Temperature Attribute, 0). Haze's one `emission` object takes the blackbody as mode
  "blackbody" (intensity = Blackbody Intensity times a grey tint, temperature_scale =
  Temperature, grid = the Temperature Attribute), else an Emission Strength driven by an
  Attribute node (optionally times a constant, Math Multiply) as mode "color". A constant
  Emission Strength glows uniformly over the volume's domain in Cycles, which a grid-driven
  emission cannot express: it is reported, as is a coloured tint. Like the density, emission
  is per object unit in render space 'OBJECT' and per world unit (divided by k) in 'WORLD'.
"""
import math
import os

import bpy
from mathutils import Vector


class TranslationError(Exception):
    """The scene cannot be previewed at all (no volume object, no camera, ...)."""


def volume_object(scene, active=None):
    """The active object when it is a volume, else the scene's first visible volume."""
    if active is not None and active.type == 'VOLUME':
        return active
    for obj in scene.objects:
        if obj.type == 'VOLUME' and not obj.hide_render:
            return obj
    raise TranslationError("the scene has no Volume object")


def vdb_file(obj):
    path = bpy.path.abspath(obj.data.filepath)
    if not path:
        raise TranslationError(f"volume '{obj.name}' has no .vdb file")
    if not os.path.isfile(path):
        raise TranslationError(f"volume '{obj.name}': {path} does not exist")
    return os.path.normpath(path)


class Frame:
    """Blender world to the VDB's world (see the module comment)."""

    def __init__(self, obj, grid_name):
        obj.data.grids.load()
        self.grids = {g.name: g for g in obj.data.grids}
        self.linear = self.grid_linear(obj, grid_name)
        self.inverse = obj.matrix_world.inverted()
        self.inverse3 = self.inverse.to_3x3()
        self.half_voxel = self.linear @ Vector((0.5, 0.5, 0.5))
        self.length_scale = abs(self.inverse3.determinant()) ** (1.0 / 3.0)
        scales = obj.matrix_world.to_scale()
        self.uniform = max(scales) - min(scales) <= 1e-6 * max(abs(s) for s in scales)

    def grid_linear(self, obj, grid_name, purpose=""):
        """The grid's index-to-object linear part; a missing grid is an error naming the file's grids."""
        if grid_name not in self.grids:
            raise TranslationError(f"volume '{obj.name}' has no grid '{grid_name}'{purpose} "
                                   f"(it has {', '.join(self.grids) or 'none'})")
        return self.grids[grid_name].matrix_object.to_3x3()

    def point(self, x):
        return self.inverse @ Vector(x) - self.half_voxel

    def direction(self, d):
        return (self.inverse3 @ Vector(d)).normalized()


def output_size(scene, settings):
    r = scene.render
    width = settings.width or round(r.resolution_x * r.resolution_percentage / 100)
    height = settings.height or round(r.resolution_y * r.resolution_percentage / 100)
    return max(1, int(width)), max(1, int(height))


def vertical_fov_deg(camera_data, width, height, pixel_aspect=1.0):
    """Blender's pinhole: lens and sensor, with the sensor fit, for a width x height image."""
    aspect = width * pixel_aspect / height
    fit = camera_data.sensor_fit
    if fit == 'AUTO':
        fit = 'HORIZONTAL' if aspect >= 1 else 'VERTICAL'
        sensor = camera_data.sensor_width
    else:
        sensor = camera_data.sensor_width if fit == 'HORIZONTAL' else camera_data.sensor_height
    half = math.atan(sensor / 2 / camera_data.lens)
    if fit == 'HORIZONTAL':
        half = math.atan(math.tan(half) / aspect)
    return math.degrees(2 * half)


def _vec(v):
    return [float(c) for c in v]


def volume_shader(obj, notes):
    """(material, shader): the shader on the active output's Volume socket, None (with a note)
    when it is not a Principled Volume or Volume Scatter."""
    material = obj.active_material
    if material is None or not material.use_nodes:
        notes.append("no volume material: density 1, white albedo (Blender's default volume)")
        return material, None
    output = next((n for n in material.node_tree.nodes if n.type == 'OUTPUT_MATERIAL' and n.is_active_output), None)
    links = output.inputs['Volume'].links if output else []
    shader = links[0].from_node if links else None
    if shader is None or shader.type not in ('PRINCIPLED_VOLUME', 'VOLUME_SCATTER'):
        kind = shader.bl_label if shader else "nothing"
        notes.append(f"material '{material.name}': the volume output is {kind}, not a Principled Volume; defaults used")
        return material, None
    return material, shader


def _value(material, shader, name, default, notes):
    """An input's own value; a linked (textured) input is reported and its default value used."""
    socket = shader.inputs.get(name)
    if socket is None:
        return default
    if socket.is_linked:
        notes.append(f"material '{material.name}': {name} is driven by nodes; its default value is used")
    return socket.default_value


def medium(material, shader, notes):
    """Density, albedo and anisotropy from a Principled Volume (or Volume Scatter) shader."""
    out = {"density_scale": 1.0, "albedo": [1.0, 1.0, 1.0], "anisotropy": 0.0}
    if shader is None:
        return out, "density"
    out["density_scale"] = float(_value(material, shader, "Density", 1.0, notes))
    out["albedo"] = [min(max(float(c), 0.0), 1.0) for c in list(_value(material, shader, "Color", (1, 1, 1, 1), notes))[:3]]
    out["anisotropy"] = max(-0.999, min(0.999, float(_value(material, shader, "Anisotropy", 0.0, notes))))
    grid = "density"
    if shader.type == 'PRINCIPLED_VOLUME':
        grid = shader.inputs["Density Attribute"].default_value
        if any(c > 0 for c in list(_value(material, shader, "Absorption Color", (0, 0, 0, 1), notes))[:3]):
            notes.append("Absorption Color is not translated (Haze: extinction = density, albedo = Color)")
    return out, grid or "density"


def _source(socket):
    """The node output that feeds an input socket, through reroutes; None when unlinked or muted."""
    while socket.is_linked:
        link = socket.links[0]
        if link.is_muted or not link.is_valid or link.from_node.mute:
            return None
        if link.from_node.type != 'REROUTE':
            return link.from_socket
        socket = link.from_node.inputs[0]
    return None


def _grid_attribute(output):
    """The grid an Attribute node's output reads (its Fac, Color or Vector: a scalar grid gives
    its value through each), else None."""
    node = output.node if output is not None else None
    if node is None or node.type != 'ATTRIBUTE' or node.attribute_type != 'GEOMETRY':
        return None
    return node.attribute_name if output.name in ('Fac', 'Color', 'Vector') and node.attribute_name else None


def _attribute_times_constant(socket):
    """(grid, factor) when the socket is fed by an Attribute node, or by a Math Multiply (not
    clamped) of one with a constant; else None."""
    output = _source(socket)
    grid = _grid_attribute(output)
    if grid:
        return grid, 1.0
    node = output.node if output is not None else None
    if node is None or node.type != 'MATH' or node.operation != 'MULTIPLY' or node.use_clamp:
        return None
    a, b = node.inputs[0], node.inputs[1]
    for attribute, constant in ((a, b), (b, a)):
        grid = _grid_attribute(_source(attribute))
        if grid and not constant.is_linked:
            return grid, float(constant.default_value)
    return None


def _blackbody(material, shader, notes):
    """Cycles: Blackbody Tint * sigma_SB / pi * 1e-6 * mix(1, T^4, b) * colour(T), T = Temperature
    * max(attribute, 0). Haze's blackbody is b * sigma_SB / pi * 1e-6 * T^4 * colour(T): the same
    to within (1 - b) * 1.8e-14 (docs/DCC.md). A grey tint is a factor, folded into intensity."""
    label = f"material '{material.name}'"
    b = float(_value(material, shader, "Blackbody Intensity", 0.0, notes))
    if b <= 0:
        return None
    attribute = shader.inputs["Temperature Attribute"].default_value
    if not attribute:
        notes.append(f"{label}: a blackbody with no Temperature Attribute glows uniformly over the volume's domain "
                     "in Cycles; Haze emits from a grid only, so it is not translated")
        return None
    temperature = float(_value(material, shader, "Temperature", 1000.0, notes))
    tint = [float(c) for c in list(_value(material, shader, "Blackbody Tint", (1, 1, 1, 1), notes))[:3]]
    intensity = b
    if max(tint) - min(tint) <= 1e-6 * max(1.0, max(tint)):
        intensity *= tint[0]
    else:
        notes.append(f"{label}: Blackbody Tint ({', '.join(f'{c:.3g}' for c in tint)}) is not translated "
                     "(Haze's blackbody has no tint; the preview is untinted)")
    if intensity <= 0 or temperature <= 0:
        return None  # Cycles emits nothing either (T = 0 or a black tint)
    return {"grid": attribute, "mode": "blackbody", "intensity": intensity, "temperature_scale": temperature}


def _strength_emission(material, shader, notes):
    """Cycles: Emission Strength * Emission Color, uniform unless the strength is an attribute."""
    label = f"material '{material.name}'"
    strength = shader.inputs["Emission Strength"]
    color = [max(0.0, float(c)) for c in list(_value(material, shader, "Emission Color", (1, 1, 1, 1), notes))[:3]]
    if not strength.is_linked:
        if strength.default_value > 0 and any(c > 0 for c in color):
            notes.append(f"{label}: a constant Emission Strength ({strength.default_value:g}) glows uniformly over "
                         "the volume's domain in Cycles; Haze emits from a grid only, so it is not translated "
                         "(drive Emission Strength by an Attribute node to preview it)")
        return None
    found = _attribute_times_constant(strength)
    if found is None:
        notes.append(f"{label}: Emission Strength is driven by nodes Haze does not translate (it translates an "
                     "Attribute node, or one times a constant by a Math Multiply); emission is left out")
        return None
    grid, factor = found
    if factor < 0:
        notes.append(f"{label}: a negative Emission Strength factor ({factor:g}) is not translated")
        return None
    if factor == 0 or not any(c > 0 for c in color):
        return None
    return {"grid": grid, "mode": "color", "color": color, "intensity": factor}


def emission(material, shader, notes):
    """The Principled Volume's emission as Haze's `emission` object (SPEC section 1), or None.
    Haze has one: with both a blackbody and an Emission Strength emission, the blackbody."""
    if shader is None or shader.type != 'PRINCIPLED_VOLUME':
        return None
    blackbody = _blackbody(material, shader, notes)
    colored = _strength_emission(material, shader, notes)
    if blackbody and colored:
        notes.append(f"material '{material.name}': Haze has one emission; the blackbody is translated, the "
                     f"Emission Strength emission from '{colored['grid']}' is not")
        return blackbody
    return blackbody or colored


def lights(scene, frame, notes, emits=False):
    out = []
    for obj in scene.objects:
        if obj.type != 'LIGHT' or obj.hide_render:
            continue
        light = obj.data
        matrix = obj.matrix_world
        color = _vec(light.color)
        axis = frame.direction(matrix.to_3x3() @ Vector((0, 0, -1)))  # Blender lights shine along local -Z
        if light.type == 'SUN':
            out.append({"type": "directional", "direction": _vec(axis), "color": color, "intensity": float(light.energy)})
            if light.angle > 0.02:
                notes.append(f"sun '{obj.name}': its angular diameter (soft shadows) is not translated")
            continue
        if light.type not in ('POINT', 'SPOT'):
            notes.append(f"light '{obj.name}': {light.type.lower()} lights are not translated")
            continue
        intensity = float(light.energy) / (4 * math.pi) * frame.length_scale ** 2
        entry = {"type": "point", "position": _vec(frame.point(matrix.translation)), "color": color, "intensity": intensity}
        if light.type == 'SPOT':
            outer = light.spot_size / 2
            cos_inner = math.cos(outer) + (1 - math.cos(outer)) * light.spot_blend
            entry.update(type="spot", direction=_vec(axis), outer_deg=math.degrees(outer),
                         inner_deg=math.degrees(math.acos(min(1.0, cos_inner))))
        if light.shadow_soft_size > 0:
            notes.append(f"light '{obj.name}': its radius (soft shadows) is not translated")
        out.append(entry)
    if not out and not emits:
        notes.append("no light Haze can use: the preview is lit by nothing")
    return out


def camera(scene, frame, width, height, notes):
    obj = scene.camera
    if obj is None:
        raise TranslationError("the scene has no active camera")
    data = obj.data
    if data.type != 'PERSP':
        raise TranslationError(f"camera '{obj.name}' is {data.type.lower()}; Haze renders perspective cameras only")
    if data.shift_x or data.shift_y:
        notes.append(f"camera '{obj.name}': lens shift is not translated")
    if data.clip_start > 1e-3 or data.clip_end < 1e5:
        notes.append(f"camera '{obj.name}': the clip range is not translated (Haze does not clip)")
    r = scene.render
    pixel_aspect = r.pixel_aspect_x / r.pixel_aspect_y
    if abs(pixel_aspect - 1) > 1e-6:
        notes.append("non-square pixels are not translated")
    matrix = obj.matrix_world
    position = frame.point(matrix.translation)
    forward = frame.direction(matrix.to_3x3() @ Vector((0, 0, -1)))
    up = frame.direction(matrix.to_3x3() @ Vector((0, 1, 0)))
    up = (up - forward * up.dot(forward)).normalized()
    return {"position": _vec(position), "look_at": _vec(position + forward), "up": _vec(up),
            "fov_y_deg": vertical_fov_deg(data, width, height)}


def world_is_lit(world):
    if world is None:
        return False
    if not world.use_nodes:
        return any(c > 0 for c in world.color)
    background = next((n for n in world.node_tree.nodes if n.type == 'BACKGROUND'), None)
    if background is None:
        return False
    color = background.inputs['Color']
    return background.inputs['Strength'].default_value > 0 and (color.is_linked or any(c > 0 for c in list(color.default_value)[:3]))


def translate(scene, settings, active=None):
    """Returns (haze scene without "volume", the .vdb path, notes)."""
    notes = []
    obj = volume_object(scene, active)
    path = vdb_file(obj)
    material, shader = volume_shader(obj, notes)
    medium_fields, grid = medium(material, shader, notes)
    glow = emission(material, shader, notes)
    frame = Frame(obj, grid)
    if glow is not None:
        purpose = " for the Temperature Attribute" if glow["mode"] == "blackbody" else " for the Emission Strength attribute"
        emission_linear = frame.grid_linear(obj, glow["grid"], purpose)
        # Blender draws each grid shifted by its own half voxel; Haze shifts by the density's.
        shift = (emission_linear - frame.linear) @ Vector((0.5, 0.5, 0.5))
        if shift.length > 1e-6 * (frame.linear @ Vector((1, 1, 1))).length:
            notes.append(f"grid '{glow['grid']}' has other voxels than '{grid}': it is previewed "
                         f"{shift.length:.3g} VDB units off its place in Blender (the half-voxel shift is the density's)")
    if not frame.uniform:
        notes.append(f"volume '{obj.name}' is scaled non-uniformly: light intensities, density and emission use the mean scale")
    if obj.data.render.space == 'WORLD':
        # Density and emission per world unit; Haze measures in the VDB's (object) units.
        medium_fields["density_scale"] /= frame.length_scale
        if glow is not None:
            glow["intensity"] /= frame.length_scale
    width, height = output_size(scene, settings)
    if world_is_lit(scene.world):
        notes.append("world lighting is not translated (Haze renders the lights only)")
    haze = {
        "grid": grid,
        "camera": camera(scene, frame, width, height, notes),
        "lights": lights(scene, frame, notes, emits=glow is not None),
        "medium": medium_fields,
        **({"emission": glow} if glow is not None else {}),
        "quality": settings.preset,
        "output": {"width": width, "height": height, "format": "exr"},
    }
    return haze, path, notes
