"""Bake Indirect Spotlights: the N-panel button, with progress and Esc to cancel."""

from __future__ import annotations

import bpy

from ..bake.core.clustering import drain
from ..bake.core.errors import BakeError
from ..bake.blender import capture
from ..bake.blender.pipeline import bake_steps
from ..properties import scene_has_sun

_STAGE_TEXT = {"capture": "Capturing the sun's view", "cluster": "Grouping surfaces into lights",
               "emit": "Emitting lights", "bounce": "Simulating further bounces"}


def _interactive(context) -> bool:
    """Whether the operator runs in a window that delivers timer events (not in background
    mode, nor in the bpy module, whose context has a window but no event loop)."""
    return context.window is not None and not bpy.app.background


def per_texel_estimate(context) -> tuple[int, bool]:
    """How many lights Per Texel will make (one per lit texel): (the lit texels of the last
    bake, True) where it baked at this resolution and these bounces, else (an upper bound,
    False): resolution² texels for each sun that is baked, before further bounces."""
    settings = context.scene.indirect_spotlights
    if (settings.last_texels > 0 and settings.last_resolution == settings.resolution
            and settings.last_max_bounces == settings.max_bounces):
        return settings.last_texels, True
    try:
        suns = len(capture.find_suns(context.view_layer, context.evaluated_depsgraph_get(),
                                     settings.sun.name if settings.sun else ""))
    except BakeError:
        suns = 1
    return suns * settings.resolution ** 2, False


def per_texel_warning(context) -> str:
    """The confirmation's words: how many lights Per Texel will make, and which estimate."""
    count, measured = per_texel_estimate(context)
    settings = context.scene.indirect_spotlights
    if measured:
        told = f"About {count:,} lights: one for each point of the sun's view the last bake lit"
    else:
        told = (f"Up to {count:,} lights: one for each lit point of the sun's view, at most "
                f"{settings.resolution}² a sun"
                + (", and more for further bounces" if settings.max_bounces > 1 else ""))
    return told + ". Deleting tens of thousands of lights takes minutes"


_running: set[int] = set()
"""The modal bakes and evaluations under way (their operators' ids): while one runs, no
other may start, and Clear, Select and Show wait, so that none acts on half-made lights."""
RUNNING_MESSAGE = "A bake or an evaluation is running: wait for it, or press Esc"


def is_running() -> bool:
    """Whether a modal bake or evaluation is under way."""
    return bool(_running)


class _BakeOperator:
    """Shared by Bake, Re-bake All and Evaluate: run now (execute), or step by step (modal)
    after a dialog where _dialog shows one. Each gives its steps (_new_steps: a generator of
    (stage, fraction done) that returns the result, and that changes nothing if closed
    early) and what to do with the result (_finish)."""

    keep_edits = True
    _steps = None
    _timer = None
    _asked = False  # invoke showed a dialog: its OK calls execute, which then runs modal

    @classmethod
    def poll(cls, context):
        if context.scene is None or context.view_layer is None:
            return False
        if is_running():
            cls.poll_message_set(RUNNING_MESSAGE)
            return False
        if not scene_has_sun(context.scene):  # cheap: the panel polls on every redraw
            cls.poll_message_set("The scene has no sun lamp: add one, and its light "
                                 "bounces into lights")
            return False
        return True

    def _finish(self, context, report):
        settings = context.scene.indirect_spotlights
        settings.store_report(report)
        self.report({"INFO"}, report.summary())
        return {"FINISHED"}

    def _new_steps(self, context):
        return bake_steps(context, context.scene.indirect_spotlights.to_bake_settings(),
                          keep_edits=self.keep_edits)

    def _dialog(self, context, event):
        """The dialog invoke shows first (its result), or None. Per Texel asks: it can make
        tens of thousands of lights."""
        if context.scene.indirect_spotlights.mode != "texel":
            return None
        return context.window_manager.invoke_confirm(
            self, event, title="Bake Per Texel?", message=per_texel_warning(context),
            confirm_text="Bake", icon="WARNING")

    def execute(self, context):
        asked, self._asked = self._asked, False
        if asked:  # the dialog's OK (invoke): on as invoke goes without one
            return self._run_modal(context)
        steps = self._new_steps(context)
        try:
            result = drain(steps, None)
        except BakeError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        finally:
            steps.close()
        return self._finish(context, result)

    def invoke(self, context, event):
        if not _interactive(context):
            return self.execute(context)
        self._asked = True
        shown = self._dialog(context, event)
        if shown is not None:
            return shown
        self._asked = False
        return self._run_modal(context)

    def _run_modal(self, context):
        """Start the steps: one per timer event, the progress bar and the status bar following
        them, until they end or Esc closes them (modal)."""
        self._steps = self._new_steps(context)
        _running.add(id(self))
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _stop(self, context):
        _running.discard(id(self))
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)
        if self._steps is not None:
            self._steps.close()  # a generator closed early has emitted nothing
            self._steps = None

    def modal(self, context, event):
        if event.type == "ESC":
            self._stop(context)
            self.report({"WARNING"}, "Bake cancelled; the previous lights are unchanged")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            stage, fraction = next(self._steps)
        except StopIteration as finished:
            self._steps = None
            self._stop(context)
            return self._finish(context, finished.value)
        except BakeError as error:
            self._stop(context)
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        except BaseException:
            self._stop(context)  # no timer, progress bar or half-done steps left behind
            raise
        context.window_manager.progress_update(int(100 * fraction))
        if context.workspace is not None:
            context.workspace.status_text_set(
                f"{_STAGE_TEXT.get(stage, stage)}... {fraction:.0%} (Esc to cancel)")
        return {"RUNNING_MODAL"}


class INDIRECT_SPOTLIGHTS_OT_bake(_BakeOperator, bpy.types.Operator):
    """Bake the sun's first diffuse bounce into spot lights in the "Indirect Spotlights"
    collection. Lights you kept, edited or deleted stay as they are"""

    bl_idname = "indirect_spotlights.bake"
    bl_label = "Bake Indirect Spotlights"
    bl_description = ("Bake the sun's bounce light into lights in the \"Indirect Spotlights\" "
                      "collection; lights you kept, edited or deleted stay as they are")
    bl_options = {"REGISTER", "UNDO"}


class INDIRECT_SPOTLIGHTS_OT_rebake_all(_BakeOperator, bpy.types.Operator):
    """Bake everything anew, discarding your edits to generated lights and bringing back
    the ones you deleted"""

    bl_idname = "indirect_spotlights.rebake_all"
    bl_label = "Re-bake All"
    bl_description = ("Bake everything anew: your edits to generated lights are discarded and "
                      "deleted ones come back")
    bl_options = {"REGISTER", "UNDO"}

    keep_edits = False

    def _dialog(self, context, event):
        """Always asks: the artist's edits go. Per Texel's count is added where it is on."""
        message = "Your edits to generated lights are discarded and deleted lights come back"
        if context.scene.indirect_spotlights.mode == "texel":
            message += ". " + per_texel_warning(context)
        return context.window_manager.invoke_confirm(
            self, event, title="Re-bake All?", message=message, confirm_text="Re-bake All",
            icon="WARNING")
