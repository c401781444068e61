"""Evaluate: measure the current bake settings against Cycles' one-bounce ground truth."""

from __future__ import annotations

import bpy

from ..bake.evaluation.evaluate import EvaluateSettings, evaluate_steps
from ..properties import scene_has_sun
from ..properties.table_properties import table_property
from .bake import _BakeOperator


class INDIRECT_SPOTLIGHTS_OT_evaluate(_BakeOperator, bpy.types.Operator):
    """Bake with the current settings into a temporary copy of the scene and compare its
    lights with Cycles' path-traced bounce light from the scene camera. Renders several
    images, so it takes a while; the scene and its lights are left as they are"""

    bl_idname = "indirect_spotlights.evaluate"
    bl_label = "Evaluate Accuracy"
    bl_description = ("Compare the current settings' lights with Cycles' path-traced bounce "
                      "light from the scene camera, in a temporary copy of the scene; takes "
                      "a while")
    bl_options = {"REGISTER"}

    # Not SKIP_SAVE: Blender gives the dialog the last values chosen (_run_modal).
    image_px: table_property("image_px")
    samples: table_property("samples")

    @classmethod
    def poll(cls, context):
        if context.scene is None or context.scene.camera is None:
            cls.poll_message_set("Needs a scene camera: Evaluate renders the level from it")
            return False
        if not scene_has_sun(context.scene):
            cls.poll_message_set("Needs a sun lamp: Evaluate measures its bounce light")
            return False
        return True

    # Run as the Bake runs (_BakeOperator): at once from scripts, modal with a progress bar
    # and Esc from the panel, after a dialog that asks the image size and the samples.

    def _new_steps(self, context):
        settings = context.scene.indirect_spotlights
        # The panel's check is quick: no one-light-per-texel reference, one render per engine.
        request = EvaluateSettings(bake=settings.to_bake_settings(), image_px=self.image_px,
                                   truth_samples=self.samples, light_samples=self.samples,
                                   texel_resolution=0, light_noise=False)
        return evaluate_steps(context, request)

    def _dialog(self, context, event):
        return context.window_manager.invoke_props_dialog(
            self, title="Evaluate Accuracy", confirm_text="Evaluate")

    def _run_modal(self, context):
        # The dialog's choice is the next dialog's, even if this evaluation is cancelled.
        remembered = context.window_manager.operator_properties_last(self.bl_idname)
        remembered.image_px, remembered.samples = self.image_px, self.samples
        return _BakeOperator._run_modal(self, context)

    def _finish(self, context, evaluation):
        context.scene.indirect_spotlights.store_evaluation(evaluation)
        self.report({"INFO"}, f"{evaluation.baked.report.lights} lights are off from Cycles' "
                              f"own bounce by {evaluation.error:.1%} (its noise "
                              f"{evaluation.truth.noise.block_relative_l1:.1%})")
        return {"FINISHED"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._stop(context)  # closing the steps removes the evaluation's scene and files
            self.report({"WARNING"}, "Evaluation cancelled; the scene is as it was")
            return {"CANCELLED"}
        return _BakeOperator.modal(self, context, event)
