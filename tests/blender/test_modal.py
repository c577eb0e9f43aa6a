"""The operator as a person runs it: Blender with its UI (under Xvfb in CI), the operator
invoked from a 3D viewport, the request on a worker thread while the UI keeps running (a
timer counts UI ticks during the request), the result shown in an Image Editor.
    xvfb-run blender --factory-startup --python-exit-code 1 --python tests/blender/test_modal.py -- \
        SOURCE_DIR ADDON_ZIP SERVER_URL"""
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(__file__))
import common  # noqa: E402

source, zip_path, server = common.args()
state = {"ticks": 0, "started": None}
check = common.Checks()


def setup():
    scene = bpy.context.scene
    for obj in list(scene.objects):
        bpy.data.objects.remove(obj)
    common.volume(scene, os.path.join(source, "tests", "data", "ImageEngine_cortex_smoke.vdb"), "density",
                  location=(0.1, -0.2, 0.0), scale=0.05)
    common.camera(scene, (-0.27, 1.8, 12.0))
    common.light(scene, 'SUN', energy=4, angle=0.0)
    common.resolution(scene, 320, 240)  # a render of about a second, long enough to see the UI tick
    common.install_addon(zip_path)
    scene.haze.server_url = server
    scene.haze.preset = 'final'
    # One area becomes an Image Editor, for the result; another stays a 3D viewport to invoke from.
    areas = bpy.context.window.screen.areas
    view3d = next(a for a in areas if a.type == 'VIEW_3D')
    editor = next(a for a in areas if a.type != 'VIEW_3D')
    editor.type = 'IMAGE_EDITOR'
    with bpy.context.temp_override(window=bpy.context.window, area=view3d,
                                   region=next(r for r in view3d.regions if r.type == 'WINDOW')):
        result = bpy.ops.haze.preview('INVOKE_DEFAULT')
    check.true("the operator runs modal", result == {'RUNNING_MODAL'}, str(result))
    state["started"] = time.monotonic()
    bpy.app.timers.register(tick, first_interval=0.01)


def tick():
    """Runs on the UI thread: it keeps ticking while the request is in flight."""
    image = bpy.data.images.get("Haze Preview")
    if image is None:
        state["ticks"] += 1
        if time.monotonic() - state["started"] > 120:
            check.true("the preview arrived", False, "timed out")
            finish()
            return None
        return 0.01
    # A blocking request would leave the UI no tick before the image exists. (Under Xvfb on
    # llvmpipe the UI itself only ticks a few times a second, so a count is all there is.)
    check.true("the UI kept running during the request", state["ticks"] >= 1, f"{state['ticks']} ticks")
    check.true("image size", tuple(image.size) == (320, 240), str(tuple(image.size)))
    shown = [a.spaces.active.image for a in bpy.context.window.screen.areas if a.type == 'IMAGE_EDITOR']
    check.true("shown in the Image Editor", image in shown, str(shown))
    finish()
    return None


def finish():
    print(f"UI ticks during the request: {state['ticks']} in {time.monotonic() - state['started']:.2f} s")
    try:
        check.finish("blender add-on, modal")
        code = 0
    except SystemExit:
        code = 1
    os._exit(code)  # leave Blender with the check's verdict


bpy.app.timers.register(setup, first_interval=0.5)
