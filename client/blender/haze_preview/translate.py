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
        grids = {g.name: g for g in obj.data.grids}
        if grid_name not in grids:
            raise TranslationError(f"volume '{obj.name}' has no grid '{grid_name}' (it has {', '.join(grids) or 'none'})")
        linear = grids[grid_name].matrix_object.to_3x3()
        self.inverse = obj.matrix_world.inverted()
        self.inverse3 = self.inverse.to_3x3()
        self.half_voxel = linear @ Vector((0.5, 0.5, 0.5))
        self.length_scale = abs(self.inverse3.determinant()) ** (1.0 / 3.0)
        scales = obj.matrix_world.to_scale()
        self.uniform = max(scales) - min(scales) <= 1e-6 * max(abs(s) for s in scales)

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


def medium(obj, notes):
    """Density, albedo and anisotropy from a Principled Volume (or Volume Scatter) shader."""
    out = {"density_scale": 1.0, "albedo": [1.0, 1.0, 1.0], "anisotropy": 0.0}
    material = obj.active_material
    if material is None or not material.use_nodes:
        notes.append("no volume material: density 1, white albedo (Blender's default volume)")
        return out, "density"
    output = next((n for n in material.node_tree.nodes if n.type == 'OUTPUT_MATERIAL' and n.is_active_output), None)
    links = output.inputs['Volume'].links if output else []
    shader = links[0].from_node if links else None
    if shader is None or shader.type not in ('PRINCIPLED_VOLUME', 'VOLUME_SCATTER'):
        kind = shader.bl_label if shader else "nothing"
        notes.append(f"material '{material.name}': the volume output is {kind}, not a Principled Volume; defaults used")
        return out, "density"

    def value(name, default):
        socket = shader.inputs.get(name)
        if socket is None:
            return default
        if socket.is_linked:
            notes.append(f"material '{material.name}': {name} is driven by nodes; its default value is used")
        return socket.default_value

    out["density_scale"] = float(value("Density", 1.0))
    out["albedo"] = [min(max(float(c), 0.0), 1.0) for c in list(value("Color", (1, 1, 1, 1)))[:3]]
    out["anisotropy"] = max(-0.999, min(0.999, float(value("Anisotropy", 0.0))))
    grid = "density"
    if shader.type == 'PRINCIPLED_VOLUME':
        grid = shader.inputs.get("Density Attribute").default_value if "Density Attribute" in shader.inputs else "density"
        if any(c > 0 for c in list(value("Absorption Color", (0, 0, 0, 1)))[:3]):
            notes.append("Absorption Color is not translated (Haze: extinction = density, albedo = Color)")
        if value("Emission Strength", 0.0) > 0 or value("Blackbody Intensity", 0.0) > 0:
            notes.append("emission and blackbody are not translated")
    return out, grid or "density"


def lights(scene, frame, notes):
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
    if not out:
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
    medium_fields, grid = medium(obj, notes)
    frame = Frame(obj, grid)
    if not frame.uniform:
        notes.append(f"volume '{obj.name}' is scaled non-uniformly: light intensities and density use the mean scale")
    if obj.data.render.space == 'WORLD':
        # Density per world unit; Haze measures in the VDB's (object) units.
        medium_fields["density_scale"] /= frame.length_scale
    width, height = output_size(scene, settings)
    if world_is_lit(scene.world):
        notes.append("world lighting is not translated (Haze renders the lights only)")
    haze = {
        "grid": grid,
        "camera": camera(scene, frame, width, height, notes),
        "lights": lights(scene, frame, notes),
        "medium": medium_fields,
        "quality": settings.preset,
        "output": {"width": width, "height": height, "format": "exr"},
    }
    return haze, path, notes
