"""Operators on the generated lights: clear, select, show/hide, keep."""

from __future__ import annotations

import bpy

from ..bake.blender.edits import generated_lights, record_visibility
from ..bake.blender.emit import remove_generated
from ..properties import has_generated_lights
from .bake import RUNNING_MESSAGE, is_running


class _OnGeneratedLights:
    """Enabled only where the scene has generated lights to act on."""

    @classmethod
    def poll(cls, context):
        if is_running():
            cls.poll_message_set(RUNNING_MESSAGE)
            return False
        if context.scene is None or not has_generated_lights(context.scene):
            cls.poll_message_set("No bounce lights in this scene: bake first")
            return False
        return True


class INDIRECT_SPOTLIGHTS_OT_clear(_OnGeneratedLights, bpy.types.Operator):
    """Delete every generated bounce light in this scene, kept ones too, and forget what was
    deleted"""

    bl_idname = "indirect_spotlights.clear"
    bl_label = "Clear Indirect Spotlights"
    bl_description = ("Delete every generated bounce light in this scene, kept ones too, and "
                      "forget what was deleted")
    bl_options = {"REGISTER", "UNDO"}

    def invoke(self, context, event):
        count = context.scene.indirect_spotlights.light_count
        return context.window_manager.invoke_confirm(
            self, event, title="Clear Bounce Lights?", confirm_text="Clear", icon="WARNING",
            message=f"Delete the scene's {count:,} bounce lights, kept and edited ones too")

    def execute(self, context):
        removed = remove_generated(context.scene)
        context.scene.indirect_spotlights.clear_report()
        self.report({"INFO"}, f"Removed {removed} generated lights")
        return {"FINISHED"}


def _of_sun(context, sun_name: str):
    return [ob for ob in generated_lights(context.scene)
            if not sun_name or (ob.indirect_spotlight.sun is not None
                                and ob.indirect_spotlight.sun.name == sun_name)]


class INDIRECT_SPOTLIGHTS_OT_select(_OnGeneratedLights, bpy.types.Operator):
    """Select the generated lights (of one sun, or all)"""

    bl_idname = "indirect_spotlights.select"
    bl_label = "Select Generated Lights"
    bl_options = {"REGISTER", "UNDO"}

    sun: bpy.props.StringProperty(name="Sun", description="Only this sun's lights; empty: all")
    extend: bpy.props.BoolProperty(name="Extend", default=False)

    def execute(self, context):
        if not self.extend:
            for ob in context.view_layer.objects:
                ob.select_set(False)
        lights = [ob for ob in _of_sun(context, self.sun) if ob.visible_get()]
        for ob in lights:
            ob.select_set(True)
        if lights:
            context.view_layer.objects.active = lights[0]
        self.report({"INFO"}, f"Selected {len(lights)} generated lights")
        return {"FINISHED"}


class INDIRECT_SPOTLIGHTS_OT_show(_OnGeneratedLights, bpy.types.Operator):
    """Show or hide the generated lights in the viewport and in renders"""

    bl_idname = "indirect_spotlights.show"
    bl_label = "Show Generated Lights"
    bl_options = {"REGISTER", "UNDO"}

    show: bpy.props.BoolProperty(name="Show", default=True)
    sun: bpy.props.StringProperty(name="Sun", description="Only this sun's lights; empty: all")
    solo: bpy.props.BoolProperty(
        name="Solo", default=False,
        description="Show only this sun's lights and hide the other suns' bounce lights")

    @classmethod
    def description(cls, context, properties):
        whose = f"{properties.sun}'s" if properties.sun else "every"
        if properties.solo:
            return f"Show only {whose} bounce lights, in the viewport and in renders"
        verb = "Show" if properties.show else "Hide"
        return f"{verb} {whose} bounce lights in the viewport and in renders"

    def execute(self, context):
        shown = set(_of_sun(context, self.sun))
        lights = generated_lights(context.scene) if self.solo else shown
        for ob in lights:
            visible = ob in shown if self.solo else self.show
            ob.hide_set(not visible)
            ob.hide_render = not visible
            record_visibility(ob)  # hiding them all is no edit: re-bakes replace them
        return {"FINISHED"}
