"""Delete the generated lights; the user's own lights stay."""

from __future__ import annotations

import bpy

from ..bake.emit import remove_generated


class INDIRECT_SPOTLIGHTS_OT_clear(bpy.types.Operator):
    """Delete every generated bounce light in this scene"""

    bl_idname = "indirect_spotlights.clear"
    bl_label = "Clear Indirect Spotlights"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        removed = remove_generated(context.scene)
        settings = context.scene.indirect_spotlights
        settings.last_lights = 0
        self.report({"INFO"}, f"Removed {removed} generated lights")
        return {"FINISHED"}
