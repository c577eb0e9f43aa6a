"""Cycles cross-check of a fire: the Pixar density + heat file, previewed through the add-on and
a running haze-server, then rendered by Cycles (two seeds) and compared, as test_addon.py does
for the lit smoke. Two emissions of the Principled Volume: the blackbody from the heat grid,
then Emission Strength driven by the heat attribute.
    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_fire.py -- \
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
REC709_LUMINANCE = (0.2126, 0.7152, 0.0722)

# The scene: tests/scenes/fire.json in Blender (the file is Z-up), the object moved and scaled by
# 0.1 so that emission per object unit is exercised, no light. The smoke absorbs and does not
# scatter (Color black): with volume bounces 0, Cycles still gathers emission on the path's last
# segment (PATH_RAY_TERMINATE_IN_NEXT_VOLUME), so a scattering smoke would add emitted light
# scattered once, which Haze leaves out by SPEC section 1 (docs/DCC.md).
scene = common.empty_scene()
fire = common.volume(scene, os.path.join(source, "tests", "data", "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb"),
                     "density", density=1.5, color=(0, 0, 0), location=(0.3, -0.2, 0.1), scale=0.1)
shader = common.principled(fire)
common.camera(scene, (0.3, -1.8, 0.45), rotation=(90, 0, 0), lens=37)  # fire.json's 40 degrees, on the hot core
common.resolution(scene, width, height)
bpy.context.view_layer.update()
common.install_addon(zip_path)  # after the scene: reading factory settings disables add-ons
scene.haze.server_url = server
scene.haze.preset = 'final'


def preview(name):
    scene.render.engine = 'BLENDER_EEVEE'  # the preview does not depend on it; Cycles sets its own
    result = bpy.ops.haze.preview()
    check.true(f"{name}: operator finished", result == {'FINISHED'}, str(result))
    image = bpy.data.images.get("Haze Preview")
    check.true(f"{name}: image datablock", image is not None and tuple(image.size) == (width, height))
    if image is None:
        return None
    pixels = list(image.pixels)
    check.true(f"{name}: finite pixels", all(math.isfinite(p) for p in pixels))
    glowing = sum(1 for i in range(0, len(pixels), 4) if pixels[i] > 1e-2)
    check.true(f"{name}: the fire glows and is in frame", glowing > 0.05 * width * height, f"{glowing} glowing pixels")
    return pixels


def compare(name, haze):
    """Haze against the mean of two Cycles seeds: relative RMSE, and Haze / Cycles of each
    channel's sum and of the luminance's. Cycles keeps negative pixels (the blackbody's negative
    blue, and green below 965 K); Haze's camera pass clamps its pixels at 0, so the
    comparison is with Cycles' pixels clamped at 0 as well, and the unclamped ratios are printed
    beside it."""
    first, second = common.cycles(scene, samples, 1), common.cycles(scene, samples, 2)
    raw = [(x + y) / 2 for x, y in zip(first, second)]
    mean = [max(v, 0.0) for v in raw]
    sums = [[common.channel_sum(pixels, c) for c in range(3)] for pixels in (haze, mean, raw)]
    luminance = [sum(w * s for w, s in zip(REC709_LUMINANCE, channel)) for channel in sums]

    def ratios(cycles_sums, cycles_luminance):
        return [h / c if abs(c) > 1e-6 * cycles_luminance else float("nan") for h, c in zip(sums[0], cycles_sums)]

    out = {"cycles_seed_rmse": common.relative_rmse(first, second), "haze_vs_cycles_rmse": common.relative_rmse(haze, mean),
           "luminance_ratio": luminance[0] / luminance[1], "rgb_ratio": ratios(sums[1], luminance[1]),
           "unclamped_luminance_ratio": luminance[0] / luminance[2], "unclamped_rgb_ratio": ratios(sums[2], luminance[2]),
           "cycles_rgb_sum": sums[2], "cycles_peak": max(max(raw[i:i + 3]) for i in range(0, len(raw), 4))}
    print(f"fire cross-check, {name}: {width}x{height}, {samples} samples: Cycles seed-to-seed relative RMSE "
          f"{out['cycles_seed_rmse']:.4f}, Haze against the mean of the seeds clamped at 0 {out['haze_vs_cycles_rmse']:.4f}, "
          f"Haze / Cycles luminance {out['luminance_ratio']:.4f}, R {out['rgb_ratio'][0]:.4f} G {out['rgb_ratio'][1]:.4f} "
          f"B {out['rgb_ratio'][2]:.4f}; unclamped luminance {out['unclamped_luminance_ratio']:.4f}, "
          f"R {out['unclamped_rgb_ratio'][0]:.4f} G {out['unclamped_rgb_ratio'][1]:.4f} (Cycles' sum of B {sums[2][2]:.3f}), "
          f"Cycles peak {out['cycles_peak']:.3f}")
    if report:
        for label, pixels in (("haze", haze), ("cycles", mean)):
            common.save_png(pixels, width, height, os.path.splitext(report[0])[0] + f"-{name}-{label}.png")
    return out


results = {}

# 1. Blackbody, Temperature 2600 on heat (up to 0.76: up to about 1980 K), Blackbody Intensity 1.
shader.inputs["Blackbody Intensity"].default_value = 1.0
shader.inputs["Temperature"].default_value = 2600.0
shader.inputs["Temperature Attribute"].default_value = "heat"
haze = preview("blackbody")
if haze is not None:
    r = results["blackbody"] = compare("blackbody", haze)
    # Haze's colour(T) is Cycles' measured colour (renderer/blackbody.cpp), so against Cycles'
    # pixels clamped at 0 the fire agrees as the colour mode does: measured luminance 1.0001,
    # R 1.0005, G 0.9990 and the image 0.13% (seed noise 0.11%). The luminance checks the T^4
    # law, the units and the emission through the smoke: a temperature_scale 5% off (T^4: 22% in
    # brightness) or a wrong unit fails it. 1% on the channels leaves room for the noise; the
    # image has the smoke's bound (test_addon.py), about 1.5% here.
    check.true("blackbody: luminance as Cycles' within 1%", abs(r["luminance_ratio"] - 1) <= 0.01, f"ratio {r['luminance_ratio']:.4f}")
    check.true("blackbody: red as Cycles' within 1%", abs(r["rgb_ratio"][0] - 1) <= 0.01, f"R {r['rgb_ratio'][0]:.4f}")
    check.true("blackbody: green as Cycles' within 1%", abs(r["rgb_ratio"][1] - 1) <= 0.01, f"G {r['rgb_ratio'][1]:.4f}")
    bound = 1.5 * math.sqrt(0.01 ** 2 + (r["cycles_seed_rmse"] / 2) ** 2)
    check.true("blackbody: image within Cycles' noise", r["haze_vs_cycles_rmse"] <= bound,
               f"Haze vs Cycles {r['haze_vs_cycles_rmse']:.4f}, bound {bound:.4f}")

# 2. Emission Strength from the heat attribute, Emission Color orange, no blackbody: Haze's colour
# mode, no colour fit involved, so it must agree as the smoke does.
shader.inputs["Blackbody Intensity"].default_value = 0.0
shader.inputs["Emission Color"].default_value = (1.0, 0.45, 0.12, 1)
attribute = shader.id_data.nodes.new("ShaderNodeAttribute")
attribute.attribute_name = "heat"
shader.id_data.links.new(attribute.outputs["Fac"], shader.inputs["Emission Strength"])
haze = preview("attribute")
if haze is not None:
    r = results["attribute"] = compare("attribute", haze)
    bound = 1.5 * math.sqrt(0.01 ** 2 + (r["cycles_seed_rmse"] / 2) ** 2)  # as the smoke's (test_addon.py)
    check.true("attribute: within Cycles' noise", r["haze_vs_cycles_rmse"] <= bound,
               f"Haze vs Cycles {r['haze_vs_cycles_rmse']:.4f}, bound {bound:.4f}")
    check.true("attribute: as bright as Cycles", abs(r["luminance_ratio"] - 1) <= max(0.02, r["cycles_seed_rmse"]),
               f"ratio {r['luminance_ratio']:.4f}")

if report:
    with open(report[0], "w") as f:
        json.dump({"width": width, "height": height, "samples": samples, **results}, f)
check.finish("blender fire")
