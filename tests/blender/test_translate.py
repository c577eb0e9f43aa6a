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

check.finish("blender translation")
