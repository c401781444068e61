"""Re-bake All and Evaluate run as the Bake does (operators/bake.py _BakeOperator): modal, a
progress bar, Esc cancels and leaves nothing half-done; Evaluate asks its size and samples
first and remembers them; Per Texel asks before it makes a light per texel.

Blender makes operator instances only for its own calls, and the bpy module has no event
loop, so these tests run the operators' own methods on a plain object (the operator's
class's methods over the same base) with a window manager that records what Blender would
be asked, and drive modal() with timer and Esc events, as a window would."""

from __future__ import annotations

import glob
import os
import tempfile
import types

import bpy
import pytest

import builders
from indirect_spotlights.bake.blender import edits, emit
from indirect_spotlights.demo import cornell_box
from indirect_spotlights.operators import bake as bake_operators
from indirect_spotlights.operators.bake import (INDIRECT_SPOTLIGHTS_OT_bake,
                                                INDIRECT_SPOTLIGHTS_OT_rebake_all,
                                                _BakeOperator)
from indirect_spotlights.operators.evaluate import INDIRECT_SPOTLIGHTS_OT_evaluate

TIMER, ESC = types.SimpleNamespace(type="TIMER"), types.SimpleNamespace(type="ESC")


class _WindowManager:
    """Records what the operator asks of Blender's window manager; a dialog answers
    `answer` (Blender's is {'RUNNING_MODAL'} while it waits for the OK)."""

    answer = {"RUNNING_MODAL"}

    def __init__(self):
        self.asked, self.handler, self.timers, self.progress = None, None, [], []

    @staticmethod
    def _check(function, words):
        """The words are parameters that Blender's own function takes, with valid values."""
        parameters = bpy.types.WindowManager.bl_rna.functions[function].parameters
        assert set(words) <= {parameter.identifier for parameter in parameters}, words
        if "icon" in words:
            assert words["icon"] in {item.identifier
                                     for item in parameters["icon"].enum_items}

    def invoke_confirm(self, operator, event, **words):
        self._check("invoke_confirm", words)
        self.asked = ("confirm", words)
        return self.answer

    def invoke_props_dialog(self, operator, **words):
        self._check("invoke_props_dialog", words)
        self.asked = ("properties", words)
        return self.answer

    def operator_properties_last(self, idname):
        return bpy.context.window_manager.operator_properties_last(idname)

    def modal_handler_add(self, operator):
        self.handler = operator
        return True

    def event_timer_add(self, step, window=None):
        self.timers.append("timer")
        return "timer"

    def event_timer_remove(self, timer):
        self.timers.remove(timer)

    def progress_begin(self, low, high):
        self.progress.append("begin")

    def progress_update(self, value):
        self.progress.append(value)

    def progress_end(self):
        self.progress.append("end")


class _Context:
    """bpy.context with a window that has this window manager and no workspace."""

    def __init__(self, window_manager):
        self.window_manager, self.window, self.workspace = window_manager, object(), None

    def __getattr__(self, name):
        return getattr(bpy.context, name)


def _stand_in(operator_class, **attributes):
    """A plain object with operator_class's methods over _BakeOperator, and a report list."""
    own = {name: value for name, value in vars(operator_class).items()
           if not name.startswith("__") and name != "bl_rna"}
    kind = type("StandIn", (_BakeOperator,), own | attributes)
    operator = kind()
    operator.messages = []
    operator.report = lambda kinds, text: operator.messages.append(text)
    return operator


@pytest.fixture
def in_a_window(monkeypatch):
    """A window manager that records, in a window (the bpy module has neither)."""
    monkeypatch.setattr(bake_operators, "_interactive", lambda context: True)
    window_manager = _WindowManager()
    return window_manager, _Context(window_manager)


def _run_to_the_end(operator, context) -> set:
    for _ in range(100_000):
        result = operator.modal(context, TIMER)
        if result != {"RUNNING_MODAL"}:
            return result
    raise AssertionError("the steps never ended")


def _lights_state(scene):
    return sorted((ob.name, ob.data.energy, tuple(ob.location), ob.indirect_spotlight.bake_id,
                   edits.is_edited(ob)) for ob in emit.generated_lights(scene))


@pytest.fixture
def cornell(addon):
    scene = cornell_box.build()
    scene.indirect_spotlights.resolution = 32
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    return scene


def test_rebake_all_asks_then_runs_modal_and_esc_leaves_the_lights_as_they_were(
        cornell, in_a_window):
    window_manager, context = in_a_window
    lights = sorted(emit.generated_lights(cornell), key=lambda ob: ob.name)
    baked_count = len(lights)
    lights[0].location.x += 0.25  # an edit Re-bake All would discard
    deleted = lights[1].name
    bpy.data.objects.remove(lights[1])  # a deletion it would bring back
    before = (_lights_state(cornell), len(cornell.indirect_spotlights.sources),
              cornell.indirect_spotlights.next_bake_id)

    operator = _stand_in(INDIRECT_SPOTLIGHTS_OT_rebake_all)
    assert operator.invoke(context, None) == {"RUNNING_MODAL"}
    kind, words = window_manager.asked
    assert kind == "confirm" and "discarded" in words["message"]
    assert window_manager.handler is None  # nothing runs before the OK
    assert operator.execute(context) == {"RUNNING_MODAL"}  # the OK
    assert window_manager.handler is operator and window_manager.timers == ["timer"]
    for _ in range(3):
        assert operator.modal(context, TIMER) == {"RUNNING_MODAL"}
    assert window_manager.progress[0] == "begin" and len(window_manager.progress) == 4
    assert operator.modal(context, ESC) == {"CANCELLED"}
    assert operator._steps is None and window_manager.timers == []
    assert window_manager.progress[-1] == "end" and "cancelled" in operator.messages[-1]
    assert (_lights_state(cornell), len(cornell.indirect_spotlights.sources),
            cornell.indirect_spotlights.next_bake_id) == before

    # Let run, it replaces everything: the edit is gone and the deleted light is back.
    operator = _stand_in(INDIRECT_SPOTLIGHTS_OT_rebake_all)
    operator.invoke(context, None)
    operator.execute(context)
    assert _run_to_the_end(operator, context) == {"FINISHED"}
    after = emit.generated_lights(cornell)
    assert len(after) == baked_count and not edits.protected_lights(cornell)
    assert deleted in {ob.name for ob in after}
    assert window_manager.timers == [] and window_manager.progress[-1] == "end"


def _evaluation_leftovers():
    return {"scenes": sorted(scene.name for scene in bpy.data.scenes),
            "counts": {name: len(getattr(bpy.data, name)) for name in
                       ("objects", "lights", "collections", "worlds", "cameras", "materials",
                        "meshes", "images")},
            "folders": sorted(glob.glob(os.path.join(tempfile.gettempdir(),
                                                     "indirect_spotlights_evaluate_*"))),
            "lamps": sorted((ob.name, ob.hide_render) for ob in bpy.data.objects
                            if ob.type == "LIGHT")}


def test_evaluate_asks_its_settings_remembers_them_and_esc_leaves_nothing(
        cornell, in_a_window):
    window_manager, context = in_a_window
    settings = cornell.indirect_spotlights
    before, lights = _evaluation_leftovers(), _lights_state(cornell)

    operator = _stand_in(INDIRECT_SPOTLIGHTS_OT_evaluate, image_px=24, samples=4)
    assert operator.invoke(context, None) == {"RUNNING_MODAL"}
    assert window_manager.asked[0] == "properties" and window_manager.handler is None
    assert operator.execute(context) == {"RUNNING_MODAL"}  # the dialog's OK
    remembered = bpy.context.window_manager.operator_properties_last(
        INDIRECT_SPOTLIGHTS_OT_evaluate.bl_idname)
    assert (remembered.image_px, remembered.samples) == (24, 4)
    assert operator.modal(context, TIMER) == {"RUNNING_MODAL"}  # the evaluation scene is made
    assert operator.modal(context, TIMER) == {"RUNNING_MODAL"}  # the truth's first render
    assert "IndirectSpotlights evaluate" in bpy.data.scenes  # half-way: cancelling has work
    assert operator.modal(context, ESC) == {"CANCELLED"}
    assert "cancelled" in operator.messages[-1] and window_manager.timers == []
    assert _evaluation_leftovers() == before and _lights_state(cornell) == lights
    assert not settings.eval_done

    window_manager.progress = []
    operator = _stand_in(INDIRECT_SPOTLIGHTS_OT_evaluate, image_px=24, samples=4)
    operator.invoke(context, None)
    operator.execute(context)
    assert _run_to_the_end(operator, context) == {"FINISHED"}
    assert settings.eval_done and settings.eval_lights > 5
    assert _evaluation_leftovers() == before and _lights_state(cornell) == lights
    progress = [value for value in window_manager.progress if isinstance(value, int)]
    assert progress == sorted(progress) and progress[-1] > 50


def test_per_texel_asks_first_and_says_how_many_lights(empty_scene, in_a_window):
    window_manager, context = in_a_window
    builders.small_level(empty_scene)
    settings = empty_scene.indirect_spotlights
    settings.resolution, settings.mode = 32, "texel"

    # No bake yet: the upper bound, resolution² for the one sun.
    operator = _stand_in(INDIRECT_SPOTLIGHTS_OT_bake)
    window_manager.answer = {"CANCELLED"}  # the dialog's result is the operator's
    assert operator.invoke(context, None) == {"CANCELLED"}
    kind, words = window_manager.asked
    assert kind == "confirm" and "Up to 1,024 lights" in words["message"]
    assert window_manager.handler is None and not emit.generated_lights(empty_scene)

    # After a bake at this resolution: the texels it lit, as many as Per Texel's lights.
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}  # scripts are not asked
    count = len(emit.generated_lights(empty_scene))
    assert count == settings.last_texels > 100
    operator.invoke(context, None)
    assert f"About {count:,} lights" in window_manager.asked[1]["message"]
    rebake = _stand_in(INDIRECT_SPOTLIGHTS_OT_rebake_all)
    rebake.invoke(context, None)
    message = window_manager.asked[1]["message"]
    assert "discarded" in message and f"About {count:,} lights" in message

    # The other modes start at once.
    window_manager.asked = None
    settings.mode = "thesis"
    operator = _stand_in(INDIRECT_SPOTLIGHTS_OT_bake)
    assert operator.invoke(context, None) == {"RUNNING_MODAL"}
    assert window_manager.asked is None and window_manager.handler is operator
    assert operator.modal(context, ESC) == {"CANCELLED"}
    assert len(emit.generated_lights(empty_scene)) == count
