"""The scene-to-JSON translation on scenes built here, against hand-computed expectations.
    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_translate.py -- SOURCE_DIR ADDON_ZIP"""
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(__file__))
import common  # noqa: E402

source, zip_path = common.args()
addon = common.install_addon(zip_path)
translate = addon.translate
TORUS = os.path.join(source, "tests", "data", "Autodesk_arnold-usd_torus01.vdb")
VOXEL = 0.4032309651374817  # the torus grid's voxel size (its OpenVDB transform)
check = common.Checks()


class Settings:
    preset, width, height = "draft", 0, 0


def run(scene):
    bpy.context.view_layer.update()  # object matrices as Blender evaluates them
    return translate.translate(scene, Settings())


# 1. Lens, sensor and sensor fit -> vertical field of view.
for (w, h, lens, fit, sensor_w, sensor_h, expected) in [
    (1920, 1080, 50, 'AUTO', 36, 24, 2 * math.degrees(math.atan(18 / 50 * 1080 / 1920))),  # landscape: width fits
    (1080, 1920, 50, 'AUTO', 36, 24, 2 * math.degrees(math.atan(18 / 50))),                # portrait: height fits
    (1920, 1080, 35, 'VERTICAL', 36, 24, 2 * math.degrees(math.atan(12 / 35))),
    (1000, 1000, 50, 'HORIZONTAL', 36, 24, 2 * math.degrees(math.atan(18 / 50))),
    (800, 400, 85, 'HORIZONTAL', 30, 20, 2 * math.degrees(math.atan(15 / 85 / 2))),
]:
    scene = common.empty_scene()
    common.volume(scene, TORUS, "voxel_fog_density")
    common.camera(scene, (0, 0, 10), lens=lens, sensor_width=sensor_w, sensor_height=sensor_h, fit=fit)
    common.resolution(scene, w, h)
    haze, _, _ = run(scene)
    check.close(f"fov {w}x{h} {fit} {lens}mm", haze["camera"]["fov_y_deg"], expected, 1e-4)
    check.true(f"size {w}x{h}", (haze["output"]["width"], haze["output"]["height"]) == (w, h))

# 2. The half voxel: identity object, camera 10 up looking down -Z with +Y up.
scene = common.empty_scene()
common.volume(scene, TORUS, "voxel_fog_density")
common.camera(scene, (0, 0, 10))
common.resolution(scene, 64, 64)
haze, path, notes = run(scene)
half = VOXEL / 2
check.close("half voxel: position", haze["camera"]["position"], (-half, -half, 10 - half))
check.close("half voxel: look_at", haze["camera"]["look_at"], (-half, -half, 9 - half))
check.close("camera up", haze["camera"]["up"], (0, 1, 0))
check.true("vdb path", path == os.path.normpath(TORUS), path)
check.true("grid", haze["grid"] == "voxel_fog_density", haze["grid"])

# 3. Object transform: moved to (1, 2, 3) and scaled 2; a camera rotated 90 degrees about X
# (looking along +Y, up +Z in Blender); lights of every type.
scene = common.empty_scene()
common.volume(scene, TORUS, "voxel_fog_density", density=5, color=(0.8, 0.7, 0.6), anisotropy=0.3,
              location=(1, 2, 3), scale=2)
common.camera(scene, (1, -8, 3), rotation=(90, 0, 0))
common.resolution(scene, 64, 64)
common.light(scene, 'SUN', rotation=(0, 0, 0), energy=3, angle=0.0)
common.light(scene, 'POINT', location=(1, 2, 5), energy=100, shadow_soft_size=0.0)
common.light(scene, 'SPOT', location=(1, 2, 13), rotation=(0, 0, 0), energy=50, spot_size=math.radians(60),
             spot_blend=0.5, shadow_soft_size=0.0)
common.light(scene, 'AREA', location=(0, 0, 5))
haze, _, notes = run(scene)
cam = haze["camera"]
check.close("moved: position", cam["position"], (0 - half, -5 - half, 0 - half))  # ((1,-8,3) - (1,2,3)) / 2
check.close("moved: forward", [a - b for a, b in zip(cam["look_at"], cam["position"])], (0, 1, 0))
check.close("moved: up", cam["up"], (0, 0, 1))
sun, point, spot = haze["lights"]
check.true("sun type", sun["type"] == "directional")
check.close("sun direction", sun["direction"], (0, 0, -1))
check.close("sun intensity (irradiance, W/m^2)", sun["intensity"], 3)
check.true("point type", point["type"] == "point")
check.close("point position", point["position"], (0 - half, 0 - half, 1 - half))
check.close("point intensity: P / (4 pi) / scale^2", point["intensity"], 100 / (4 * math.pi) / 4)
check.true("spot type", spot["type"] == "spot")
check.close("spot direction", spot["direction"], (0, 0, -1))
check.close("spot outer half-angle", spot["outer_deg"], 30, 1e-4)
check.close("spot inner half-angle", spot["inner_deg"],
            math.degrees(math.acos(math.cos(math.radians(30)) + (1 - math.cos(math.radians(30))) * 0.5)), 1e-4)
check.close("spot intensity", spot["intensity"], 50 / (4 * math.pi) / 4)
check.true("area light reported", any("area lights are not translated" in n for n in notes), notes)
medium = haze["medium"]
check.close("density in object space (Blender's default) passes unchanged", medium["density_scale"], 5)
check.close("albedo", medium["albedo"], (0.8, 0.7, 0.6))
check.close("anisotropy", medium["anisotropy"], 0.3)

bpy.data.volumes[0].render.space = 'WORLD'  # density per world unit: Haze's unit is half of it
haze, _, _ = run(scene)
check.close("density in world space, object scaled 2", haze["medium"]["density_scale"], 10)

# 4. What cannot be translated is said plainly.
scene = common.empty_scene()
common.volume(scene, TORUS, "voxel_fog_density")
cam_obj = common.camera(scene, (0, 0, 10))
cam_obj.data.shift_x = 0.1
common.resolution(scene, 64, 64)
haze, _, notes = run(scene)
check.true("lens shift reported", any("lens shift" in n for n in notes), notes)
check.true("no light reported", any("lit by nothing" in n for n in notes), notes)
cam_obj.data.type = 'ORTHO'
try:
    run(scene)
    check.true("orthographic refused", False, "no error")
except translate.TranslationError as e:
    check.true("orthographic refused", "perspective" in str(e), str(e))
scene.camera = None
try:
    run(scene)
    check.true("no camera refused", False, "no error")
except translate.TranslationError as e:
    check.true("no camera refused", "camera" in str(e), str(e))

# 5. Emission (Cycles' svm_node_principled_volume) on the Pixar file, grids density and heat.
FIRE = os.path.join(source, "tests", "data", "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb")


def fire_scene(**inputs):
    """The fire file with the Principled Volume's inputs set by name (underscores for spaces)."""
    scene = common.empty_scene()
    obj = common.volume(scene, FIRE, "density")
    common.camera(scene, (0, -48, 14), rotation=(90, 0, 0))
    common.resolution(scene, 64, 48)
    shader = common.principled(obj)
    for name, value in inputs.items():
        shader.inputs[name.replace("_", " ")].default_value = value
    return scene, obj, shader


def attribute_into(shader, socket, grid, times=None):
    """An Attribute node reading `grid` into the shader's socket, through a reroute and a Math
    Multiply by `times` (the attribute on its second input) when given."""
    tree = shader.id_data
    attribute = tree.nodes.new("ShaderNodeAttribute")
    attribute.attribute_name = grid
    if times is None:
        tree.links.new(attribute.outputs["Fac"], shader.inputs[socket])
        return
    reroute = tree.nodes.new("NodeReroute")
    multiply = tree.nodes.new("ShaderNodeMath")
    multiply.operation = 'MULTIPLY'
    multiply.inputs[0].default_value = times
    tree.links.new(attribute.outputs["Fac"], reroute.inputs[0])
    tree.links.new(reroute.outputs[0], multiply.inputs[1])
    tree.links.new(multiply.outputs["Value"], shader.inputs[socket])


def emission_notes(notes):
    return [n for n in notes if "mission" in n or "lackbody" in n]


def expect_emission(name, haze, expected):
    actual = haze.get("emission")
    check.true(f"{name}: emission", actual is not None and set(actual) == set(expected), str(actual))
    if actual is None:
        return
    for key, value in expected.items():
        if isinstance(value, str):
            check.true(f"{name}: emission.{key}", actual[key] == value, actual[key])
        else:
            check.close(f"{name}: emission.{key}", actual[key], value)


# No emission asked for: none sent, nothing reported.
scene, obj, shader = fire_scene()
haze, _, notes = run(scene)
check.true("no emission: none sent", "emission" not in haze, str(haze.get("emission")))
check.true("no emission: nothing reported", not emission_notes(notes), notes)

# Blackbody: b = 0.8, Temperature 2600 on the heat grid, white tint: Haze's blackbody with
# intensity b (Cycles' mix(1, T^4, b) = b T^4 + (1 - b)), temperature_scale = Temperature. The
# fire needs no light: no "lit by nothing" note.
scene, obj, shader = fire_scene(Blackbody_Intensity=0.8, Temperature=2600.0, Temperature_Attribute="heat")
haze, _, notes = run(scene)
expect_emission("blackbody", haze, {"grid": "heat", "mode": "blackbody", "intensity": 0.8, "temperature_scale": 2600})
check.true("blackbody: nothing reported", not emission_notes(notes), notes)
check.true("blackbody: no light needed", not any("lit by nothing" in n for n in notes), notes)

# A grey tint is a factor of the emission: folded into intensity, 0.8 * 0.5.
shader.inputs["Blackbody Tint"].default_value = (0.5, 0.5, 0.5, 1)
haze, _, notes = run(scene)
expect_emission("grey tint", haze, {"grid": "heat", "mode": "blackbody", "intensity": 0.4, "temperature_scale": 2600})
check.true("grey tint: nothing reported", not emission_notes(notes), notes)

# A coloured tint is not in SPEC's blackbody: reported, the preview untinted.
shader.inputs["Blackbody Tint"].default_value = (1.0, 0.6, 0.3, 1)
haze, _, notes = run(scene)
expect_emission("coloured tint", haze, {"grid": "heat", "mode": "blackbody", "intensity": 0.8, "temperature_scale": 2600})
check.true("coloured tint reported", any("Blackbody Tint" in n and "not translated" in n for n in notes), notes)

# Emission per world unit (render space WORLD), object scaled 2: per Haze (VDB) unit it is twice.
shader.inputs["Blackbody Tint"].default_value = (1, 1, 1, 1)
obj.scale = (2, 2, 2)
obj.data.render.space = 'WORLD'
haze, _, _ = run(scene)
check.close("blackbody in world space, object scaled 2", haze["emission"]["intensity"], 1.6)

# Temperature Attribute naming a grid the file lacks: refused, naming the grids it has.
scene, obj, shader = fire_scene(Blackbody_Intensity=1.0, Temperature_Attribute="temperature")
try:
    run(scene)
    check.true("missing temperature grid refused", False, "no error")
except translate.TranslationError as e:
    message = str(e)
    check.true("missing temperature grid refused",
               "'temperature'" in message and "density" in message and "heat" in message, message)

# Emission Strength from an Attribute node: color mode, j = Emission Color * heat.
scene, obj, shader = fire_scene(Emission_Color=(1.0, 0.45, 0.12, 1))
attribute_into(shader, "Emission Strength", "heat")
haze, _, notes = run(scene)
expect_emission("attribute strength", haze, {"grid": "heat", "mode": "color", "color": (1.0, 0.45, 0.12), "intensity": 1})
check.true("attribute strength: nothing reported", not emission_notes(notes), notes)

# ... times 3 by a Math Multiply (through a reroute): intensity 3.
scene, obj, shader = fire_scene(Emission_Color=(1.0, 0.45, 0.12, 1))
attribute_into(shader, "Emission Strength", "heat", times=3.0)
haze, _, notes = run(scene)
expect_emission("attribute x 3", haze, {"grid": "heat", "mode": "color", "color": (1.0, 0.45, 0.12), "intensity": 3})

# ... with a blackbody as well: Haze has one emission, the blackbody; the other is reported.
shader.inputs["Blackbody Intensity"].default_value = 1.0
shader.inputs["Temperature Attribute"].default_value = "heat"
haze, _, notes = run(scene)
check.true("both: the blackbody kept", haze.get("emission", {}).get("mode") == "blackbody", str(haze.get("emission")))
check.true("both: the other reported", any("one emission" in n for n in notes), notes)

# An attribute the file lacks: refused, naming the grids.
scene, obj, shader = fire_scene()
attribute_into(shader, "Emission Strength", "flame")
try:
    run(scene)
    check.true("missing emission grid refused", False, "no error")
except translate.TranslationError as e:
    message = str(e)
    check.true("missing emission grid refused", "'flame'" in message and "heat" in message, message)

# A constant Emission Strength glows over the whole domain in Cycles: not translated, reported.
scene, obj, shader = fire_scene(Emission_Strength=2.0)
haze, _, notes = run(scene)
check.true("constant strength: none sent", "emission" not in haze, str(haze.get("emission")))
check.true("constant strength reported", any("constant Emission Strength" in n for n in notes), notes)

# Emission Strength from other nodes: reported.
scene, obj, shader = fire_scene()
value = shader.id_data.nodes.new("ShaderNodeValue")
shader.id_data.links.new(value.outputs[0], shader.inputs["Emission Strength"])
haze, _, notes = run(scene)
check.true("other nodes: none sent", "emission" not in haze, str(haze.get("emission")))
check.true("other nodes reported", any("Emission Strength is driven by nodes" in n for n in notes), notes)

check.finish("blender translation")
