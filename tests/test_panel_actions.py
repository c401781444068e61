"""The panel's actions (issue #37): each sun's lights selected, shown, hidden or soloed from
its own row, and every action greyed out where it cannot work."""

from __future__ import annotations

import bpy

import builders
from test_panel import draw
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.ui import panel


def _two_sun_level(scene):
    builders.small_level(scene)  # lit by "Sun"
    builders.sun(scene, direction=(-0.6, 0.1, -0.8), strength=1.0, name="Evening")
    scene.indirect_spotlights.resolution = 32
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}


def _of(scene, name):
    return [ob for ob in emit.generated_lights(scene) if ob.indirect_spotlight.sun.name == name]


def test_each_sun_s_row_selects_shows_hides_and_solos_that_sun_s_lights(empty_scene):
    _two_sun_level(empty_scene)
    results = draw(panel.VIEW3D_PT_indirect_spotlights_results)
    rows = [call for call in results.calls if call[0] == "operator" and not call[2]
            and getattr(call[3], "sun", "")]
    by_sun = {}
    for call in rows:
        by_sun.setdefault(call[3].sun, []).append(call)
    assert sorted(by_sun) == ["Evening", "Sun"]
    for calls in by_sun.values():  # select, show, hide, solo
        assert [call[1] for call in calls] == ["indirect_spotlights.select"] + [
            "indirect_spotlights.show"] * 3
        assert [getattr(call[3], "show", None) for call in calls[1:3]] == [True, False]
        assert getattr(calls[3][3], "solo", False)
    noon, evening = _of(empty_scene, "Sun"), _of(empty_scene, "Evening")
    assert noon and evening
    bpy.ops.indirect_spotlights.show(sun="Evening", solo=True)
    assert all(ob.hide_render and ob.hide_get() for ob in noon)
    assert not any(ob.hide_render or ob.hide_get() for ob in evening)
    bpy.ops.indirect_spotlights.select(sun="Evening")
    assert {ob.name for ob in bpy.context.selected_objects} == {ob.name for ob in evening}
    bpy.ops.indirect_spotlights.show(sun="Evening", show=False)
    assert all(ob.hide_render for ob in evening)


def test_actions_that_cannot_work_are_greyed_out_and_say_why(empty_scene):
    builders.plane(empty_scene, size=8.0, rgb=(0.8, 0.8, 0.8))
    builders.camera(empty_scene)
    bpy.context.view_layer.update()
    for action in (bpy.ops.indirect_spotlights.clear, bpy.ops.indirect_spotlights.select,
                   bpy.ops.indirect_spotlights.show, bpy.ops.indirect_spotlights.evaluate):
        assert not action.poll()  # no lights yet; Evaluate: no sun
    builders.sun(empty_scene, direction=(0.3, 0.2, -1.0))
    bpy.context.view_layer.update()
    assert bpy.ops.indirect_spotlights.evaluate.poll()
    empty_scene.indirect_spotlights.resolution = 32
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    assert bpy.ops.indirect_spotlights.clear.poll() and bpy.ops.indirect_spotlights.show.poll()
    assert bpy.ops.indirect_spotlights.clear() == {"FINISHED"}
    assert not bpy.ops.indirect_spotlights.clear.poll()  # no "Removed 0" undo step


def test_nothing_else_starts_while_a_bake_runs(empty_scene):
    # Issue #36: a second Bake or a Clear could start while a modal bake ran. A modal run
    # needs a window, so this test marks one as running the way _run_modal does.
    from indirect_spotlights.operators import bake as bake_operators

    builders.small_level(empty_scene)
    empty_scene.indirect_spotlights.resolution = 32
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    actions = (bpy.ops.indirect_spotlights.bake, bpy.ops.indirect_spotlights.rebake_all,
               bpy.ops.indirect_spotlights.clear, bpy.ops.indirect_spotlights.select,
               bpy.ops.indirect_spotlights.show, bpy.ops.indirect_spotlights.live)
    assert all(action.poll() for action in actions)
    bake_operators._running.add(0)
    try:
        assert not any(action.poll() for action in actions)
    finally:
        bake_operators._running.discard(0)
    assert all(action.poll() for action in actions)
