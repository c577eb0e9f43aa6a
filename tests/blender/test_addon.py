"""End to end in headless Blender: the add-on installed from its zip previews a scene that
imports a real VDB, with a camera and a sun, through a running haze-server; then the same
scene rendered by Cycles (single scattering) is compared with Haze's image, against Cycles'
own noise (two seeds).
    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_addon.py -- \
        SOURCE_DIR ADDON_ZIP SERVER_URL WIDTH HEIGHT SAMPLES [REPORT.json]"""
import json
import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(__file__))
import common  # noqa: E402

source, zip_path, server, width, height, samples, *report = common.args()
width, height, samples = int(width), int(height), int(samples)
check = common.Checks()

# The scene: the Houdini smoke (lying along Blender's Y: Houdini is Y-up and the file keeps its
# frame), scaled by 0.05 so the object transform matters, a camera looking down at it and a sun.
scene = common.empty_scene()
common.volume(scene, os.path.join(source, "tests", "data", "ImageEngine_cortex_smoke.vdb"), "density", density=1.0,
              color=(0.9, 0.9, 0.9), location=(0.1, -0.2, 0.0), scale=0.05)
common.camera(scene, (-0.27, 1.8, 12.0), lens=50)  # above the smoke's centre, (-0.27, 1.8, 0.03)
common.light(scene, 'SUN', rotation=(30, 20, 0), energy=4, angle=0.0)
common.resolution(scene, width, height)
bpy.context.view_layer.update()
common.install_addon(zip_path)  # after the scene: reading factory settings disables add-ons
scene.haze.server_url = server
scene.haze.preset = 'final'

result = bpy.ops.haze.preview()
check.true("operator finished", result == {'FINISHED'}, str(result))
image = bpy.data.images.get("Haze Preview")
check.true("image datablock", image is not None)
haze = None
if image is not None:
    check.true("image size", tuple(image.size) == (width, height), str(tuple(image.size)))
    haze = list(image.pixels)  # RGBA floats, bottom row first, linear
    check.true("finite pixels", all(math.isfinite(p) for p in haze))
    lit = sum(1 for i in range(0, len(haze), 4) if haze[i] > 1e-3)
    check.true("the volume is lit and in frame", lit > 0.05 * width * height, f"{lit} lit pixels")

# An unreachable server is reported with self.report (from a script, bpy.ops turns an ERROR
# report into RuntimeError carrying the message).
scene.haze.server_url = "http://127.0.0.1:9"
try:
    outcome = str(bpy.ops.haze.preview())
except RuntimeError as e:
    outcome = str(e)
check.true("unreachable server reported", "unreachable" in outcome and "127.0.0.1:9" in outcome, outcome)
scene.haze.server_url = server


if haze is not None:
    first, second = common.cycles(scene, samples, 1), common.cycles(scene, samples, 2)
    mean = [(x + y) / 2 for x, y in zip(first, second)]
    noise = common.relative_rmse(first, second)  # two independent Cycles images
    error = common.relative_rmse(haze, mean)     # Haze against the two seeds' mean
    # The mean of two seeds carries noise / 2 of relative RMSE (each image noise / sqrt(2)).
    brightness = common.channel_sum(haze, 0) / max(1e-9, common.channel_sum(mean, 0))
    print(f"cycles cross-check: {width}x{height}, {samples} samples: Cycles seed-to-seed relative RMSE {noise:.4f}, "
          f"Haze against the mean of the seeds {error:.4f} (expected noise floor {noise / 2:.4f}), "
          f"mean red Haze / Cycles {brightness:.4f}")
    if report:
        for name, pixels in (("haze", haze), ("cycles", mean)):
            common.save_png(pixels, width, height, os.path.splitext(report[0])[0] + f"-{name}.png")
        with open(report[0], "w") as f:
            json.dump({"width": width, "height": height, "samples": samples, "cycles_seed_rmse": noise,
                       "haze_vs_cycles_rmse": error, "brightness_ratio": brightness}, f)
    # Within Cycles' own noise plus Haze's own error: the mean of two seeds carries about half
    # the seed-to-seed RMSE, and the final preset aims at 1% (docs/DCC.md); 1.5x that combined
    # figure fails on any wrong frame, scale, unit or density space.
    bound = 1.5 * math.sqrt(0.01 ** 2 + (noise / 2) ** 2)
    check.true("Haze within Cycles' noise", error <= bound, f"Haze vs Cycles {error:.4f}, bound {bound:.4f}")
    check.true("Haze as bright as Cycles", abs(brightness - 1) <= max(0.02, noise), f"ratio {brightness:.4f}")

check.finish("blender add-on")
