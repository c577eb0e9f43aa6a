"""Haze Preview: renders the active scene's volume through a haze-server and shows it in an
Image datablock named "Haze Preview". Panels: the 3D viewport's sidebar (tab "Haze") and the
render properties. docs/DCC.md describes what is translated and how."""
bl_info = {
    "name": "Haze Preview",
    "author": "Haze",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport > Sidebar > Haze, and Properties > Render > Haze Preview",
    "description": "Preview the scene's volume with a Haze render server",
    "category": "Render",
}

import os
import tempfile
import threading

import bpy

from . import haze_client, translate

IMAGE_NAME = "Haze Preview"


class HazeSettings(bpy.types.PropertyGroup):
    server_url: bpy.props.StringProperty(name="Server", default="http://127.0.0.1:8080")
    token: bpy.props.StringProperty(name="Token", subtype='PASSWORD', default="")
    preset: bpy.props.EnumProperty(name="Quality", default='preview', items=[
        ('draft', "Draft", "Fastest, for framing"),
        ('preview', "Preview", "Within 3% of the converged image"),
        ('final', "Final", "Within 1% of the converged image"),
    ])
    width: bpy.props.IntProperty(name="Width", default=0, min=0, max=8192, description="0: the scene's render size")
    height: bpy.props.IntProperty(name="Height", default=0, min=0, max=8192, description="0: the scene's render size")


def _request(settings, haze_scene, vdb_path, out_path, result):
    """Runs off Blender's UI thread: upload (skipped when the server has the bytes) and render."""
    try:
        client = haze_client.Client(settings["server_url"], token=settings["token"] or None)
        result["render"] = client.render_to_file(haze_scene, out_path, volume=vdb_path)
    except haze_client.HazeError as e:
        result["error"] = str(e)
    except OSError as e:
        result["error"] = f"{vdb_path}: {e}"


def _show(image):
    """Puts the image in the first Image Editor, when the UI is up."""
    for window in getattr(bpy.context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type == 'IMAGE_EDITOR':
                area.spaces.active.image = image
                return


def _store_image(path):
    old = bpy.data.images.get(IMAGE_NAME)
    if old is not None:
        bpy.data.images.remove(old)
    image = bpy.data.images.load(path)
    image.name = IMAGE_NAME
    image.pack()
    image.filepath = ""
    return image


class HAZE_OT_preview(bpy.types.Operator):
    """Render the active scene's volume with the Haze server"""
    bl_idname = "haze.preview"
    bl_label = "Preview with Haze"

    def _start(self, context):
        settings = context.scene.haze
        try:
            haze_scene, vdb_path, notes = translate.translate(context.scene, settings, context.active_object)
        except translate.TranslationError as e:
            self.report({'ERROR'}, str(e))
            return False
        for note in notes:
            self.report({'WARNING'}, note)
        self._dir = tempfile.TemporaryDirectory()
        self._out = os.path.join(self._dir.name, "haze-preview.exr")
        self._result = {}
        plain = {"server_url": settings.server_url, "token": settings.token}
        self._thread = threading.Thread(target=_request, args=(plain, haze_scene, vdb_path, self._out, self._result),
                                        daemon=True)
        self._thread.start()
        return True

    def _finish(self):
        try:
            if "error" in self._result:
                self.report({'ERROR'}, "Haze: " + self._result["error"])
                return {'CANCELLED'}
            image = _store_image(self._out)
            _show(image)
            render = self._result["render"]
            self.report({'INFO'}, f"Haze: {image.size[0]}x{image.size[1]}, AFM cache {render.afm_cache}")
            return {'FINISHED'}
        finally:
            self._dir.cleanup()

    def execute(self, context):
        # Without a UI (blender -b) there is no event loop for a modal operator: wait here.
        if not self._start(context):
            return {'CANCELLED'}
        self._thread.join()
        return self._finish()

    def invoke(self, context, event):
        if not self._start(context):
            return {'CANCELLED'}
        self._timer = context.window_manager.event_timer_add(0.1, window=context.window)
        context.window_manager.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        if event.type != 'TIMER' or self._thread.is_alive():
            return {'PASS_THROUGH'}
        context.window_manager.event_timer_remove(self._timer)
        return self._finish()


def _draw(layout, context):
    settings = context.scene.haze
    layout.prop(settings, "server_url")
    layout.prop(settings, "token")
    layout.prop(settings, "preset")
    row = layout.row(align=True)
    row.prop(settings, "width")
    row.prop(settings, "height")
    layout.operator(HAZE_OT_preview.bl_idname, icon='RENDER_STILL')


class HazePanel:
    """The same panel in two places; Blender needs one Panel class per place."""
    bl_label = "Haze Preview"

    def draw(self, context):
        _draw(self.layout, context)


class HAZE_PT_sidebar(HazePanel, bpy.types.Panel):
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Haze"


class HAZE_PT_render(HazePanel, bpy.types.Panel):
    bl_space_type = 'PROPERTIES'
    bl_region_type = 'WINDOW'
    bl_context = "render"


classes = (HazeSettings, HAZE_OT_preview, HAZE_PT_sidebar, HAZE_PT_render)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.haze = bpy.props.PointerProperty(type=HazeSettings)


def unregister():
    del bpy.types.Scene.haze
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
