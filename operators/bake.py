"""Bake Indirect Spotlights: the N-panel button."""

from __future__ import annotations

import bpy

from ..bake.errors import BakeError
from ..bake.pipeline import bake


class INDIRECT_SPOTLIGHTS_OT_bake(bpy.types.Operator):
    """Bake the sun's first diffuse bounce into spot lights in the "Indirect Spotlights"
    collection, replacing the previous bake's lights"""

    bl_idname = "indirect_spotlights.bake"
    bl_label = "Bake Indirect Spotlights"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.scene is not None and context.view_layer is not None

    def execute(self, context):
        settings = context.scene.indirect_spotlights
        try:
            report = bake(context, settings.to_bake_settings())
        except BakeError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        settings.store_report(report)
        self.report({"INFO"}, report.summary())
        return {"FINISHED"}
