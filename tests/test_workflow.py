"""The artist's workflow through real operators on the Cornell box (CC BY 3.0, Williams
College; see demo/cornell_box/copyright.txt): bake, edit a few lights, re-bake, tune."""

from __future__ import annotations

import math
import types

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights.bake.blender import edits, emit
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake, bake_steps
from indirect_spotlights.demo import cornell_box
from indirect_spotlights.operators.bake import INDIRECT_SPOTLIGHTS_OT_bake


@pytest.fixture
def baked(addon):
    scene = cornell_box.build()
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    return scene


def _lights(scene):
    return sorted(emit.generated_lights(scene), key=lambda ob: ob.name)


def _flux(lights):
    return np.sum([np.array(ob.indirect_spotlight.flux_w) for ob in lights], axis=0)


def test_hand_edits_and_keep_survive_a_rebake(baked):
    lights = _lights(baked)
    total_before = _flux(lights)
    moved, rotated, recoloured, repowered, marked = lights[:5]
    moved.location.x += 0.3
    rotated.rotation_quaternion = (0.9, 0.1, 0.0, 0.0)
    recoloured.data.color = (0.2, 0.3, 1.0)
    repowered.data.energy *= 3.0
    marked.indirect_spotlight.keep = True
    assert [edits.is_edited(ob) for ob in lights[:5]] == [True, True, True, True, False]
    assert not any(edits.is_edited(ob) for ob in lights[5:])
    hand = {ob.name: (tuple(ob.location), tuple(ob.rotation_quaternion), tuple(ob.data.color),
                      ob.data.energy) for ob in lights[:5]}
    texels_before = baked.indirect_spotlights.last_texels

    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    for name, values in hand.items():
        ob = baked.objects[name]
        assert (tuple(ob.location), tuple(ob.rotation_quaternion), tuple(ob.data.color),
                ob.data.energy) == values
    # No doubling: the kept lights' texels were not emitted again, so the kept flux and the
    # new flux add up to the full bake's (the level is unchanged: every kept cluster's
    # texels are found again from its record).
    after = _lights(baked)
    np.testing.assert_allclose(_flux(after), total_before, rtol=1e-6)
    # The kept lights' texels are theirs: the re-bake clusters the others only.
    assert baked.indirect_spotlights.last_texels < texels_before


def test_deleted_light_stays_deleted_until_rebake_all(baked):
    lights = _lights(baked)
    count, total_before = len(lights), _flux(lights)
    victim = lights[7]
    source = np.array(victim.matrix_world.translation)
    victim_flux = np.array(victim.indirect_spotlight.flux_w)
    bpy.data.batch_remove(ids=[victim, victim.data])

    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    after = _lights(baked)
    nearest = min(np.linalg.norm(np.array(ob.matrix_world.translation) - source) for ob in after)
    assert nearest > 0.05  # nothing was put back where the artist deleted
    np.testing.assert_allclose(_flux(after) + victim_flux, total_before, rtol=1e-6)

    assert bpy.ops.indirect_spotlights.rebake_all() == {"FINISHED"}
    fresh = _lights(baked)
    assert len(fresh) == count and not any(edits.is_protected(ob) for ob in fresh)
    np.testing.assert_allclose(_flux(fresh), total_before, rtol=1e-6)


@pytest.mark.parametrize("mode, model", [("adaptive", "AREA"), ("thesis", "SPOT")])
def test_kept_lights_keep_exactly_their_texels_through_rebakes_and_a_reload(addon, tmp_path,
                                                                             mode, model):
    # Adaptive clusters have no shape the thesis's limits describe; each light's record
    # holds its texels' positions, so a re-bake of the unchanged level leaves the kept lights
    # exactly their own texels, also after the file was saved and opened again and after a
    # second re-bake (which carries the kept records over).
    cornell_box.build()
    settings = BakeSettings(resolution=128, mode=mode, light_model=model)
    bake(bpy.context, settings)
    scene = bpy.context.scene
    total_before = _flux(_lights(scene))
    for ob in _lights(scene)[3::10]:
        ob.indirect_spotlight.keep = True
    kept_names = {ob.name for ob in edits.protected_lights(scene)}
    first = bake(bpy.context, settings)
    np.testing.assert_allclose(_flux(_lights(scene)), total_before, rtol=1e-6)
    path = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    second = bake(bpy.context, settings)
    np.testing.assert_allclose(_flux(_lights(scene)), total_before, rtol=1e-6)
    assert {ob.name for ob in edits.protected_lights(scene)} == kept_names
    owned = [report.suns[0]["texels_owned_by_kept_lights"] for report in (first, second)]
    assert owned[0] == owned[1] > 0


def test_intensity_updates_lights_without_a_rebake(baked):
    settings = baked.indirect_spotlights
    lights = _lights(baked)
    lights[0].data.energy = 123.0  # taken over by the artist: intensity leaves it alone
    energies = [ob.data.energy for ob in lights]
    last = settings.last_seconds
    settings.bounce_intensity = 2.0
    np.testing.assert_allclose([ob.data.energy for ob in lights[1:]],
                               np.array(energies[1:]) * 2.0, rtol=1e-6)
    assert lights[0].data.energy == 123.0
    baked.objects["Sun"].indirect_sun.bounce_intensity = 0.5
    np.testing.assert_allclose([ob.data.energy for ob in lights[1:]], energies[1:], rtol=1e-6)
    assert not any(edits.is_edited(ob) for ob in lights[1:])
    assert settings.last_seconds == last  # no bake ran
    # A re-bake at that intensity carries the texels' flux times the intensity.
    report = bake(bpy.context, settings.to_bake_settings())
    np.testing.assert_allclose(report.flux_lights_w, report.flux_texels_w, rtol=1e-5)


def test_light_budget_conserves_flux(addon):
    scene = cornell_box.build()
    settings = scene.indirect_spotlights
    settings.light_budget = 10
    report = bake(bpy.context, settings.to_bake_settings())
    assert report.lights == 10
    np.testing.assert_allclose(report.flux_lights_w, report.flux_texels_w, rtol=1e-6)


@pytest.mark.parametrize("mode", ["ON", "OFF"])
def test_shadow_modes_on_and_off(addon, mode):
    scene = cornell_box.build()
    scene.indirect_spotlights.shadows = mode
    bpy.ops.indirect_spotlights.bake()
    assert {ob.data.use_shadow for ob in emit.generated_lights(scene)} == {mode == "ON"}


def test_automatic_shadows_only_lights_whose_light_would_pass_through(empty_scene):
    # A 12 m floor, a 3 m screen across it at x = 0 and a block behind the screen. The sun
    # comes from +x: the floor lights in front of the screen would light the block and the
    # floor behind it through the screen, so they need shadows. The screen's own lights see
    # only the floor in front of them, and the block's top lights only the sky.
    builders.plane(empty_scene, size=12.0)
    screen = builders.plane(empty_scene, name="Screen", size=3.0, location=(0.0, 0.0, 1.5))
    screen.rotation_euler = (0.0, math.radians(90.0), 0.0)
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(-1.5, 0.0, 0.5))
    builders.sun(empty_scene, direction=(-0.3, 0.2, -1.0))
    empty_scene.indirect_spotlights.shadows = "AUTO"
    # The thesis's few large lights all reach past the screen. (Adaptive's many small ones
    # reach less far, and some in front of the screen stop before anything behind it.)
    empty_scene.indirect_spotlights.mode = "thesis"
    bpy.ops.indirect_spotlights.bake()
    lights = emit.generated_lights(empty_scene)
    shadowed = [ob for ob in lights if ob.data.use_shadow]
    assert 0 < len(shadowed) < len(lights)
    in_front = [ob for ob in lights if 0.0 < ob.location.x < 1.0 and abs(ob.location.y) < 1.0
                and ob.location.z < 0.2]
    assert in_front and all(ob.data.use_shadow for ob in in_front)
    open_view = [ob for ob in lights if ob.location.z > 0.3 and (
        0.0 < ob.location.x < 0.3 or ob.location.z > 0.9 and ob.location.x < -0.9)]
    assert open_view and not any(ob.data.use_shadow for ob in open_view)


def test_cancel_midway_changes_nothing(baked):
    before = [(ob.name, ob.data.energy) for ob in _lights(baked)]
    objects = len(bpy.data.objects)
    baked.indirect_spotlights.resolution = 128
    steps = bake_steps(bpy.context, baked.indirect_spotlights.to_bake_settings())
    while next(steps)[0] != "cluster":
        pass
    steps.close()
    assert [(ob.name, ob.data.energy) for ob in _lights(baked)] == before
    assert len(bpy.data.objects) == objects


def test_modal_operator_steps_and_esc(baked):
    """The modal operator's own modal(): timer events advance the bake, Esc cancels it."""
    before = [(ob.name, ob.data.energy) for ob in _lights(baked)]
    messages = []
    operator = types.SimpleNamespace(
        keep_edits=True, _timer=None,
        _steps=bake_steps(bpy.context, baked.indirect_spotlights.to_bake_settings()),
        report=lambda kind, text: messages.append((kind, text)))
    operator._stop = lambda context: INDIRECT_SPOTLIGHTS_OT_bake._stop(operator, context)
    timer, esc = types.SimpleNamespace(type="TIMER"), types.SimpleNamespace(type="ESC")
    assert INDIRECT_SPOTLIGHTS_OT_bake.modal(operator, bpy.context, timer) == {"RUNNING_MODAL"}
    assert INDIRECT_SPOTLIGHTS_OT_bake.modal(operator, bpy.context, esc) == {"CANCELLED"}
    assert operator._steps is None and "cancelled" in messages[-1][1]
    assert [(ob.name, ob.data.energy) for ob in _lights(baked)] == before


def test_presets_set_quality_and_custom_follows_edits(addon):
    scene = cornell_box.build()
    settings = scene.indirect_spotlights
    settings.preset = "HIGH"
    assert (settings.resolution, settings.distance_m) == (512, pytest.approx(0.5))
    settings.resolution = 300
    assert settings.preset == "CUSTOM" and settings.resolution == 300
    settings.preset = "DRAFT"
    assert settings.resolution == 128 and settings.preset == "DRAFT"


def test_select_and_show_generated_lights(baked):
    baked.objects["Camera"].select_set(True)
    assert bpy.ops.indirect_spotlights.select() == {"FINISHED"}
    selected = {ob.name for ob in baked.objects if ob.select_get()}
    assert selected == {ob.name for ob in emit.generated_lights(baked)}
    bpy.ops.indirect_spotlights.select(sun="Sun")
    assert {ob.name for ob in baked.objects if ob.select_get()} == selected
    bpy.ops.indirect_spotlights.show(show=False)
    assert all(ob.hide_render and ob.hide_get() for ob in emit.generated_lights(baked))
    bpy.ops.indirect_spotlights.show(show=True)
    assert not any(ob.hide_render for ob in emit.generated_lights(baked))
