"""Shared by the Blender test scripts: installs the add-on zip, builds test scenes, renders them
with Cycles and compares images."""
import math
import os
import sys
import tempfile

import addon_utils
import bpy


def args():
    """The script's own arguments: blender -b ... --python SCRIPT -- ARGS."""
    return sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []


def install_addon(zip_path):
    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    addon_utils.enable("haze_preview", default_set=True, handle_error=None)
    import haze_preview  # noqa: F401  (importable once enabled)
    return sys.modules["haze_preview"]


def empty_scene():
    """A new empty scene with a black world. It reads the factory settings, which also disables
    add-ons: install the add-on after it."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.world = bpy.data.worlds.new("black")
    scene.world.use_nodes = False
    scene.world.color = (0, 0, 0)
    return scene


def volume(scene, vdb, grid, density=1.0, color=(1, 1, 1), anisotropy=0.0, location=(0, 0, 0), scale=1.0):
    data = bpy.data.volumes.new(os.path.basename(vdb))
    data.filepath = vdb
    obj = bpy.data.objects.new("volume", data)
    obj.location = location
    obj.scale = (scale, scale, scale)
    scene.collection.objects.link(obj)
    material = bpy.data.materials.new("volume")
    material.use_nodes = True
    nodes = material.node_tree.nodes
    nodes.clear()
    shader = nodes.new("ShaderNodeVolumePrincipled")
    shader.inputs["Density"].default_value = density
    shader.inputs["Color"].default_value = (*color, 1)
    shader.inputs["Anisotropy"].default_value = anisotropy
    shader.inputs["Density Attribute"].default_value = grid
    output = nodes.new("ShaderNodeOutputMaterial")
    material.node_tree.links.new(shader.outputs["Volume"], output.inputs["Volume"])
    data.materials.append(material)
    return obj


def principled(obj):
    """The Principled Volume node of a volume made by volume()."""
    return next(n for n in obj.active_material.node_tree.nodes if n.type == 'PRINCIPLED_VOLUME')


def camera(scene, location, rotation=(0, 0, 0), lens=50.0, sensor_width=36.0, sensor_height=24.0, fit='AUTO'):
    data = bpy.data.cameras.new("camera")
    data.lens, data.sensor_width, data.sensor_height, data.sensor_fit = lens, sensor_width, sensor_height, fit
    data.clip_start, data.clip_end = 1e-4, 1e6
    obj = bpy.data.objects.new("camera", data)
    obj.location = location
    obj.rotation_euler = [math.radians(a) for a in rotation]
    scene.collection.objects.link(obj)
    scene.camera = obj
    return obj


def light(scene, kind, location=(0, 0, 0), rotation=(0, 0, 0), energy=1.0, **settings):
    data = bpy.data.lights.new(kind.lower(), kind)
    data.energy = energy
    for key, value in settings.items():
        setattr(data, key, value)
    obj = bpy.data.objects.new(kind.lower(), data)
    obj.location = location
    obj.rotation_euler = [math.radians(a) for a in rotation]
    scene.collection.objects.link(obj)
    return obj


def resolution(scene, width, height):
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = width, height, 100


def cycles(scene, samples, seed):
    """Cycles on the CPU, single scattering (no volume bounces, transparent bounces left on), as
    Haze renders: linear RGBA pixels, bottom row first."""
    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.device = 'CPU'
    c.samples = samples
    c.seed = seed
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.max_bounces = 8
    c.volume_bounces = 0
    c.transparent_max_bounces = 8
    c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = 0
    c.volume_step_rate = 0.25
    c.filter_width = 0.01  # Haze traces one ray through each pixel's centre: no pixel filter
    scene.view_settings.view_transform = 'Standard'
    for volume_data in bpy.data.volumes:
        volume_data.render.precision = 'FULL'  # float voxels, as Haze reads them
        volume_data.render.clipping = 0.0      # no density cut-off
    scene.render.image_settings.file_format = 'OPEN_EXR'
    scene.render.image_settings.color_depth = '32'
    path = os.path.join(tempfile.mkdtemp(), f"cycles-{seed}.exr")
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    loaded = bpy.data.images.load(path)
    pixels = list(loaded.pixels)
    bpy.data.images.remove(loaded)
    return pixels


def relative_rmse(a, b):
    """Over the RGB channels of two RGBA pixel lists, relative to b."""
    num = sum((a[i + c] - b[i + c]) ** 2 for i in range(0, len(a), 4) for c in range(3))
    den = sum(b[i + c] ** 2 for i in range(0, len(b), 4) for c in range(3))
    return math.sqrt(num / den)


def channel_sum(pixels, channel):
    return sum(pixels[i + channel] for i in range(0, len(pixels), 4))


def save_png(pixels, width, height, path):
    """For a person to look at."""
    png = bpy.data.images.new(os.path.basename(path), width, height, float_buffer=True)
    png.pixels = pixels
    png.filepath_raw = path
    png.file_format = 'PNG'
    png.save()
    bpy.data.images.remove(png)


class Checks:
    def __init__(self):
        self.passed, self.failed = 0, 0

    def close(self, name, actual, expected, tolerance=1e-5):
        actual = list(actual) if hasattr(actual, "__len__") else [actual]
        expected = list(expected) if hasattr(expected, "__len__") else [expected]
        ok = len(actual) == len(expected) and all(abs(a - e) <= tolerance for a, e in zip(actual, expected))
        self.true(name, ok, f"{actual} != {expected}")

    def true(self, name, ok, detail=""):
        if ok:
            self.passed += 1
        else:
            self.failed += 1
            print(f"FAIL: {name}: {detail}")

    def finish(self, what):
        print(f"{what}: {self.passed} passed, {self.failed} failed")
        if self.failed:
            raise SystemExit(1)
