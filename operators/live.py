"""Live: the toggle that turns it on and off, and Esc to stop it (bake/blender/live.py)."""

from __future__ import annotations

import bpy

from ..bake.blender import live
from ..properties import scene_has_sun
from .bake import RUNNING_MESSAGE, is_running
from .bake import _interactive


class INDIRECT_SPOTLIGHTS_OT_live(bpy.types.Operator):
    """Turn Live on or off: while it is on, the bounce lights follow the sun as you turn it
    (a quick draft, then the chosen quality once you stop); Esc stops it"""

    bl_idname = "indirect_spotlights.live"
    bl_label = "Live"
    bl_description = ("Turn Live on or off: the bounce lights follow the sun as you turn it, "
                      "a quick draft and then the chosen quality; Esc stops it")
    # No UNDO: Live pushes no undo step of its own (bake/blender/live.py says why).
    bl_options = {"REGISTER"}

    _watched = None  # the Live session whose Esc this operator listens for

    @classmethod
    def poll(cls, context):
        if context.scene is None or context.view_layer is None:
            return False
        if live.is_running(context.scene):
            return True  # stopping is always possible
        if is_running():
            cls.poll_message_set(RUNNING_MESSAGE)
            return False
        if not scene_has_sun(context.scene):
            cls.poll_message_set("The scene has no sun lamp: add one, and its light "
                                 "bounces into lights")
            return False
        return True

    def execute(self, context):
        if live.is_running(context.scene):
            live.stop()
            self.report({"INFO"}, "Live is off")
        else:
            live.start(context)
            self.report({"INFO"}, "Live is on: turn the sun; Esc stops it")
        return {"FINISHED"}

    def invoke(self, context, event):
        result = self.execute(context)
        if not (live.is_running() and _interactive(context)):
            return result
        self._watched = live.session()
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        """Listens for Esc while its Live session runs; every event passes on."""
        if live.session() is not self._watched:
            return {"CANCELLED"}  # Live stopped (the toggle, an error) or started anew
        if event.type == "ESC" and event.value == "PRESS":
            live.stop()
            self.report({"INFO"}, "Live is off")
            return {"CANCELLED"}
        return {"PASS_THROUGH"}
