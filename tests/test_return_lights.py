"""Return lights through real Blender: a corrugated roof lights itself, and the bake's lights
do too; a flat floor gets none."""

from __future__ import annotations

import math

import bpy
from mathutils import Vector
import pytest

import builders
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake


def _decision(report):
    (found,) = [d for d in report.decisions if d["effect"] == "return light"]
    return found


ADAPTIVE_ONLY = frozenset({"choice"})
"""Return lights belong to the adaptive lights: on the ribbed roof an adaptive bake ships
the thesis clustering, which its estimate and Cycles find better (at RSM 32, 48 px: spots
68% against 93%, area 48% against 56%; bake/core/choice.py), so the roof's tests bake with
that choice fixed."""


@pytest.mark.parametrize("model", ["AREA", "SPOT"])
def test_a_ribbed_roof_gets_return_lights_within_the_budget_and_exact_flux(roof, model):
    report = bake(bpy.context, BakeSettings(resolution=32, mode="adaptive", light_model=model,
                                            fixed_effects=ADAPTIVE_ONLY))
    lights = emit.generated_lights(roof)
    returning = [ob for ob in lights if ob.indirect_spotlight.returns]
    assert returning and report.lights == len(lights) <= math.ceil(0.02 * report.texels)
    assert _decision(report)["figures"]["return_lights"] == len(returning)
    assert report.flux_relative_error < 1e-5
    for twin in returning:
        # Each shares its place with a light facing the other way; together they carry the
        # cluster's flux.
        (partner,) = [ob for ob in lights if not ob.indirect_spotlight.returns
                      and (ob.location - twin.location).length < 1e-6]
        axis = twin.matrix_world.to_quaternion() @ Vector((0.0, 0.0, -1.0))
        partner_axis = partner.matrix_world.to_quaternion() @ Vector((0.0, 0.0, -1.0))
        assert axis.dot(partner_axis) == pytest.approx(-1.0, abs=1e-5)
        assert axis.z < 0.0  # down onto the roof
        assert twin.data.type == partner.data.type == emit.light_models.blender_type(model)
        assert twin.indirect_spotlight.flux_w[1] < partner.indirect_spotlight.flux_w[1]
    none = bake(bpy.context, BakeSettings(resolution=32, mode="adaptive", light_model=model,
                                          fixed_effects=ADAPTIVE_ONLY | {"return"}))
    assert not any(ob.indirect_spotlight.returns for ob in emit.generated_lights(roof))
    assert none.lights == report.lights and not _decision_or_none(none)


def _decision_or_none(report):
    return [d for d in report.decisions if d["effect"] == "return light"]


def test_a_flat_floor_and_the_thesis_mode_get_no_return_light(empty_scene):
    builders.plane(empty_scene, size=8.0, rgb=(0.8, 0.8, 0.8))
    builders.sun(empty_scene, direction=(0.3, 0.2, -1.0))
    bpy.context.view_layer.update()
    report = bake(bpy.context, BakeSettings(resolution=32, mode="adaptive", light_model="AREA"))
    assert _decision(report)["figures"]["return_lights"] == 0
    assert _decision(report)["figures"]["returned_share"] == 0.0
    assert not any(ob.indirect_spotlight.returns for ob in emit.generated_lights(empty_scene))
    thesis = bake(bpy.context, BakeSettings(mode="thesis", resolution=32))
    assert not _decision_or_none(thesis)


def test_return_lights_bring_a_ribbed_roofs_light_closer_to_cycles(roof):
    # The ridges light each other, which lights hovering over the roof and facing away from
    # it cannot do. Shadows On for both, so that only the return lights differ (Automatic
    # leaves a different share of each bake's lights unshadowed). Measured (48 px, 64
    # samples): with return lights 58 % error and 0.42 of the energy, without 81 % and 0.19
    # on bpy 4.5; 61 % / 0.39 and 81 % / 0.20 on 5.3 (the truth's own noise 4 %).
    def measured(fixed):
        return builders.cycles_error(BakeSettings(
            resolution=32, mode="adaptive", light_model="AREA", shadows="ON",
            fixed_effects=ADAPTIVE_ONLY | set(fixed)))

    with_return, without = measured(()), measured(("return",))
    assert with_return.energy_ratio > 1.8 * without.energy_ratio
    assert with_return.block_relative_l1 < without.block_relative_l1 - 0.1


def _facing(ob):
    return ob.matrix_world.to_quaternion() @ Vector((0.0, 0.0, -1.0))


@pytest.mark.parametrize("change", ["dim", "delete"])
def test_editing_or_deleting_a_return_light_keeps_its_partner_through_a_rebake(roof, change):
    # A light and its return light carry one cluster's texels, so a re-bake keeps both or
    # neither. Before they were paired, re-baking after the artist dimmed the return light
    # baked the cluster again beside it (its return share twice over), and a deleted return
    # light came back.
    bake(bpy.context, BakeSettings(resolution=32, mode="adaptive", light_model="AREA",
                                   fixed_effects=ADAPTIVE_ONLY))
    lights = emit.generated_lights(roof)
    twin = max((ob for ob in lights if ob.indirect_spotlight.returns),
               key=lambda ob: ob.data.energy)
    (partner,) = [ob for ob in lights if ob.indirect_spotlight.bake_id
                  == twin.indirect_spotlight.partner_id]
    assert partner.indirect_spotlight.partner_id == twin.indirect_spotlight.bake_id
    place, partner_energy = partner.location.copy(), partner.data.energy
    if change == "dim":
        twin.data.energy *= 0.5
    else:
        bpy.data.objects.remove(twin)
    bake(bpy.context, BakeSettings(resolution=32, mode="adaptive", light_model="AREA",
                                   fixed_effects=ADAPTIVE_ONLY))
    after = emit.generated_lights(roof)
    here = [ob for ob in after if (ob.location - place).length < 1e-6]
    up = [ob for ob in here if _facing(ob).z > 0.0]
    down = [ob for ob in here if _facing(ob).z < 0.0]
    assert len(up) == 1 and up[0].data.energy == pytest.approx(partner_energy, rel=1e-6)
    assert len(down) == (1 if change == "dim" else 0)
    # Its Light properties say why it was kept.
    assert any("partner was kept, edited or deleted" in text
               for text in _light_panel_labels(up[0]))
    # Every other cluster was baked again, its pairs partnered afresh.
    for ob in after:
        partner_id = ob.indirect_spotlight.partner_id
        if ob in here:
            continue
        if partner_id:
            (other,) = [o for o in after if o.indirect_spotlight.bake_id == partner_id]
            assert other.indirect_spotlight.partner_id == ob.indirect_spotlight.bake_id


def _light_panel_labels(ob):
    from test_hard_cases_bake import _RecordingLayout
    from indirect_spotlights.ui.panel import DATA_PT_indirect_spotlight

    class Panel:
        layout = _RecordingLayout()

    with bpy.context.temp_override(object=ob):
        DATA_PT_indirect_spotlight.draw(Panel, bpy.context)
    return Panel.layout.labels
