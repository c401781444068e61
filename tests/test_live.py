"""Live: turn the sun and the bounce lights follow, through the handler and the timer that
Blender calls (headless, timers do not fire and nothing redraws: the tests call the
registered timer and update the view layer, as Blender's event loop would)."""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from mathutils import Quaternion

import builders
from indirect_spotlights.bake.blender import emit, live, render_scene
from indirect_spotlights.bake.blender.pipeline import bake

FINAL_RESOLUTION = 40
DRAFT_RESOLUTION = 24


@pytest.fixture
def level(empty_scene, monkeypatch):
    """The small level, baked once at the final resolution; Live's drafts at 24 texels."""
    builders.small_level(empty_scene)
    empty_scene.indirect_spotlights.resolution = FINAL_RESOLUTION
    monkeypatch.setattr(live, "DRAFT_RESOLUTION", DRAFT_RESOLUTION)
    bpy.context.view_layer.update()
    bake(bpy.context, empty_scene.indirect_spotlights.to_bake_settings())
    yield empty_scene
    live.stop()


def _handlers() -> dict[str, list[str]]:
    return {name: [handler.__name__ for handler in getattr(bpy.app.handlers, name)]
            for name in dir(bpy.app.handlers)
            if isinstance(getattr(bpy.app.handlers, name), list)}


def _data() -> dict[str, list[str]]:
    """The file's datablocks by kind, the generated lights left out (and lamps' data: a
    deleted light's data stays, renamed when a bake names a new light as it was)."""
    generated = {ob.name for ob in bpy.data.objects if ob.type == "LIGHT"
                 and ob.indirect_spotlight.generated}
    return {kind: sorted(block.name for block in getattr(bpy.data, kind)
                         if block.name not in generated)
            for kind in ("objects", "scenes", "worlds", "cameras", "collections",
                         "meshes", "materials", "images", "node_groups")}


def _lights(scene) -> np.ndarray:
    """Location, rotation, energy and colour of every generated light, in that order."""
    rows = np.array([(*ob.location, *ob.rotation_quaternion, ob.data.energy, *ob.data.color)
                     for ob in emit.generated_lights(scene)])
    return rows[np.lexsort(rows.T[::-1])]


def _saved(tmp_path) -> str:
    path = str(tmp_path / "before_live.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, copy=True)
    return path


def _plain_bake_from(path: str, rotation) -> np.ndarray:
    """The lights of the saved file after turning its sun to `rotation` and pressing Bake:
    what the artist would have had without Live."""
    bpy.ops.wm.open_mainfile(filepath=path)
    bpy.data.objects["Sun"].rotation_quaternion = rotation
    bpy.context.view_layer.update()
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    return _lights(bpy.context.scene)


def _turn(sun, degrees: float) -> None:
    """Turn the sun about the vertical, and let the depsgraph hear of it (a redraw)."""
    sun.rotation_quaternion = Quaternion((0.0, 0.0, 1.0), math.radians(degrees)) \
        @ sun.rotation_quaternion
    bpy.context.view_layer.update()


def _tick() -> float | None:
    """One call of Live's timer, as Blender makes it."""
    assert bpy.app.timers.is_registered(live.tick)
    return live.tick()


def _settle(monkeypatch) -> None:
    """Timer calls until the final bake is out, the quiet time taken as passed."""
    monkeypatch.setattr(live, "QUIET_S", 0.0)
    session = live.session()
    finals = session.finals
    for _ in range(500):
        _tick()
        if session.finals > finals:
            return
    raise AssertionError("the final bake did not finish")


def _edit_some(scene) -> tuple[dict, int]:
    """Keep one light, re-power another and delete a third: (name: values to stay, the
    deleted light's bake ID)."""
    first, second, third = sorted(emit.generated_lights(scene), key=lambda ob: ob.name)[:3]
    first.indirect_spotlight.keep = True
    second.data.energy *= 2.0
    deleted = third.indirect_spotlight.bake_id
    bpy.data.objects.remove(third)
    bpy.context.view_layer.update()
    stay = {ob.name: (tuple(ob.location), ob.data.energy) for ob in (first, second)}
    return stay, deleted


def test_the_lights_follow_three_turns_and_the_final_is_a_plain_bake(level, monkeypatch,
                                                                      tmp_path):
    stay, deleted = _edit_some(level)
    handlers, data = _handlers(), _data()
    before_live = _saved(tmp_path)
    sun = bpy.data.objects["Sun"]
    assert bpy.ops.indirect_spotlights.live() == {"FINISHED"}
    assert level.indirect_spotlights.live and bpy.app.timers.is_registered(live.tick)
    session = live.session()
    _tick()  # the first draft: for the sun as it is
    assert session.drafts == 1
    for turn in range(3):
        before = _lights(level)
        _turn(sun, 15.0)
        assert session.changed
        _tick()
        assert session.drafts == turn + 2 and not session.changed
        after = _lights(level)
        assert before.shape != after.shape or not np.allclose(before, after)
        for name, values in stay.items():  # kept and edited lights stay as they were
            ob = bpy.data.objects[name]
            assert (tuple(ob.location), ob.data.energy) == values
        assert deleted in [record.bake_id for record in level.indirect_spotlights.sources]
        assert deleted not in [ob.indirect_spotlight.bake_id
                               for ob in emit.generated_lights(level)]
    assert math.isnan(session.last_draft.estimated_error)  # drafts skip the self-estimate
    assert session.last_draft.settings["resolution"] == DRAFT_RESOLUTION
    assert session.last_draft.settings["mode"] == "draft"  # grid_clustering's cubes
    _settle(monkeypatch)
    assert level.indirect_spotlights.last_resolution == FINAL_RESOLUTION
    final = _lights(level)
    bpy.ops.indirect_spotlights.live()  # off
    assert not level.indirect_spotlights.live and live.session() is None
    assert not bpy.app.timers.is_registered(live.tick)
    assert _handlers() == handlers and _data() == data
    np.testing.assert_allclose(_plain_bake_from(before_live, sun.rotation_quaternion.copy()),
                               final, rtol=0, atol=1e-9)


def test_a_newer_change_wins_over_the_final_bake_under_way(level, monkeypatch, tmp_path):
    data = _data()
    before_live = _saved(tmp_path)
    sun = bpy.data.objects["Sun"]
    live.start(bpy.context)
    session = live.session()
    _tick()
    monkeypatch.setattr(live, "QUIET_S", 0.0)
    _tick()
    _tick()  # the final bake has captured its sun's view
    assert session.final is not None and session.finals == 0
    _turn(sun, -20.0)
    _tick()  # the draft for the newer sun: the final bake was closed, nothing emitted
    assert session.final is None and session.finals == 0 and session.drafts == 2
    _settle(monkeypatch)
    final = _lights(level)
    live.stop()
    assert _data() == data
    np.testing.assert_allclose(_plain_bake_from(before_live, sun.rotation_quaternion.copy()),
                               final, rtol=0, atol=1e-9)


def test_turning_the_sun_reuses_the_ray_cast_tree_and_geometry_rebuilds_it(level, monkeypatch):
    live.start(bpy.context)
    session = live.session()
    _settle(monkeypatch)
    tree = session.reuse.surfaces
    assert tree is not None and tree.tree  # built by the final bake's ray casts
    _turn(bpy.data.objects["Sun"], 10.0)
    _settle(monkeypatch)
    assert session.reuse.surfaces is tree and session.drafts == 2 and session.finals == 2
    bpy.data.objects["Box"].location.x += 0.5
    bpy.context.view_layer.update()
    assert session.changed and session.reuse.surfaces is None
    _settle(monkeypatch)
    assert session.reuse.surfaces is not tree and session.reuse.surfaces.tree


def test_a_draft_holds_at_most_the_draft_lights_and_the_budget(level, monkeypatch):
    """However large the level, a draft's lights are bounded (grid_clustering.DRAFT_LIGHTS:
    its time is per light), and a light budget below that bounds them as in a bake."""
    from indirect_spotlights.bake.core import grid_clustering

    live.start(bpy.context)
    session = live.session()
    _tick()
    unbounded = session.last_draft.lights
    assert unbounded > 6
    monkeypatch.setattr(grid_clustering, "DRAFT_LIGHTS", 6)
    _turn(bpy.data.objects["Sun"], 5.0)
    _tick()
    assert 1 <= session.last_draft.lights <= 6
    assert len(emit.generated_lights(level)) == session.last_draft.lights
    level.indirect_spotlights.light_budget = 3
    _turn(bpy.data.objects["Sun"], 5.0)
    _tick()
    assert 1 <= session.last_draft.lights <= 3
    assert session.last_draft.flux_relative_error < 1e-5  # the draft carries the texels' flux


def test_its_own_lights_and_edits_to_them_start_no_bake(level):
    live.start(bpy.context)
    session = live.session()
    _tick()
    bpy.context.view_layer.update()
    assert not session.changed  # the draft's own updates are its own
    lights = emit.generated_lights(level)
    for edit in (lambda: setattr(lights[0].data, "energy", lights[0].data.energy * 3.0),
                 lambda: setattr(lights[1].indirect_spotlight, "keep", True),
                 lambda: bpy.data.objects.remove(lights[2])):
        assert session.reuse.previous  # the run's records, read by the draft
        edit()
        bpy.context.view_layer.update()
        # No bake; the next run re-bakes from the lights as the artist left them.
        assert not session.changed and not session.reuse.previous
        session.reuse.previous_sources(level)
    bpy.data.objects["Sun"].data.energy *= 1.5
    bpy.context.view_layer.update()
    assert session.changed


@pytest.mark.parametrize("break_it, message", [
    (lambda sun: bpy.data.objects.remove(sun), "no sun lamp"),
    (lambda sun: setattr(sun, "rotation_quaternion", (0.0, 1.0, 0.0, 0.0)),
     "below the horizon"),
])
def test_an_error_turns_live_off_and_shows_in_the_panel(level, break_it, message):
    from indirect_spotlights.ui import panel

    handlers = _handlers()
    live.start(bpy.context)
    _tick()
    break_it(bpy.data.objects["Sun"])
    bpy.context.view_layer.update()
    assert _tick() is None  # the timer ends: no exception leaves it
    settings = level.indirect_spotlights
    assert not settings.live and live.session() is None and message in settings.live_error
    assert not bpy.app.timers.is_registered(live.tick) and _handlers() == handlers
    from test_panel import draw
    assert any(message in text for text in draw(panel.VIEW3D_PT_indirect_spotlights).texts())


def test_live_off_during_a_final_bake_leaves_no_temporary_scene(level, monkeypatch):
    data, handlers = _data(), _handlers()
    live.start(bpy.context)
    _tick()
    monkeypatch.setattr(live, "QUIET_S", 0.0)
    _tick()
    _tick()
    assert live.session().final is not None
    bpy.ops.indirect_spotlights.live()
    assert _data() == data and _handlers() == handlers
    assert not bpy.app.timers.is_registered(live.tick)


def _temporary_scenes() -> list[str]:
    return [scene.name for scene in bpy.data.scenes if scene.get(render_scene.TAG)]


def test_drafts_render_in_one_held_scene_that_no_saved_file_holds(level, monkeypatch,
                                                                  tmp_path):
    """The drafts of one turn of the sun render in one temporary scene (Cycles' persistent
    data: render_scene.HeldRenderScene). A save while it is held writes a file without it,
    and once the final bake is out none is left."""
    data = _data()
    live.start(bpy.context)
    sun = bpy.data.objects["Sun"]
    _tick()
    held = _temporary_scenes()
    uid = bpy.data.scenes[held[0]].session_uid
    _turn(sun, 3.0)
    _tick()
    assert _temporary_scenes() == held and bpy.data.scenes[held[0]].session_uid == uid
    path = str(tmp_path / "saved_while_live.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, copy=True)
    with bpy.data.libraries.load(path) as (saved, _):
        names = [name for kind in ("scenes", "objects", "collections", "worlds", "cameras")
                 for name in getattr(saved, kind)]
    assert names and not [name for name in names if name.startswith("IndirectSpotlights")]
    _turn(sun, 3.0)
    _tick()  # a draft after the save: held again
    assert len(_temporary_scenes()) == 1
    _settle(monkeypatch)
    assert _temporary_scenes() == [] and _data() == data


def test_undo_brings_a_bake_and_a_file_load_stops_live(level):
    """Undo cannot run headless (no undo stack without a window): what Live does on one is
    driven through its registered handler. Live pushes no undo step of its own: its toggle
    is no undo step either."""
    assert "UNDO" not in bpy.types.INDIRECT_SPOTLIGHTS_OT_live.bl_options
    live.start(bpy.context)
    session = live.session()
    _tick()
    level.indirect_spotlights.live = False  # as an older undo step holds it
    for handler in bpy.app.handlers.undo_post:
        handler(level)
    assert session.changed and session.reuse.surfaces is None
    assert level.indirect_spotlights.live  # Live is on: the flag says so again
    bpy.ops.wm.read_homefile(use_empty=True)
    assert live.session() is None and not bpy.app.timers.is_registered(live.tick)
    assert not bpy.context.scene.indirect_spotlights.live
