"""Adaptive mode, light models and the self-estimate through real Blender, on the Cornell box
(CC BY 3.0, Williams College; see demo/cornell_box/copyright.txt)."""

from __future__ import annotations

import json
import math

import bpy
import numpy as np
import pytest

from indirect_spotlights import cli
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.core.errors import BakeError
from indirect_spotlights.bake.evaluation.evaluate import EvaluateSettings, evaluate
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake
from indirect_spotlights.demo import cornell_box, scenes


@pytest.fixture
def cornell(addon):
    scene = cornell_box.build()
    bpy.context.view_layer.update()
    return scene


def _lights(scene):
    return sorted(emit.generated_lights(scene), key=lambda ob: ob.name)


def test_adaptive_bake_keeps_two_percent_budget_exact_flux_and_repeats(cornell):
    report = bake(bpy.context, BakeSettings(resolution=64, mode="adaptive"))
    budget = math.ceil(0.02 * report.texels)
    assert 0.5 * budget <= report.lights <= budget
    assert report.flux_relative_error < 1e-5
    # Against one Lambertian light per texel: spots also carry their profile's difference.
    assert 0.0 < report.estimated_error < 0.4
    low, high = report.estimated_range
    assert low < report.estimated_error < high
    # The box has a camera: the summary gives the error from its view instead.
    assert report.camera == cornell.camera.name and 0.0 <= report.camera_error < 1.0
    assert f"error from camera '{report.camera}' " in report.summary()
    (decision,) = [d for d in report.decisions if d["effect"] == "light budget"]
    assert decision["figures"]["light_budget"] == budget
    first = [tuple(ob.location) for ob in _lights(cornell)]
    again = bake(bpy.context, BakeSettings(resolution=64, mode="adaptive"))
    assert again.lights == report.lights and again.estimated_error == report.estimated_error
    assert [tuple(ob.location) for ob in _lights(cornell)] == first
    # The thesis's clusters at the same resolution are estimated far worse.
    thesis = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    assert thesis.estimated_error > 1.5 * report.estimated_error
    cornell.indirect_spotlights.store_report(report)
    assert cornell.indirect_spotlights.last_estimated_error == pytest.approx(
        report.estimated_error, rel=1e-6)
    assert tuple(cornell.indirect_spotlights.last_estimated_range) == pytest.approx(
        report.estimated_range, rel=1e-6)


def test_area_model_emits_square_lights_of_power_flux_and_switches_back(cornell):
    report = bake(bpy.context, BakeSettings(resolution=64, mode="adaptive", light_budget=20,
                                            light_model="AREA"))
    areas = _lights(cornell)
    assert report.lights == len(areas) == 20
    for ob in areas:
        tag = ob.indirect_spotlight
        assert ob.data.type == "AREA" and ob.data.shape in ("SQUARE", "RECTANGLE")
        assert ob.data.energy == pytest.approx(max(tag.flux_w), rel=1e-6)
        side_y = ob.data.size_y if ob.data.shape == "RECTANGLE" else ob.data.size
        assert ob.data.size * side_y == pytest.approx(tag.area_m2, rel=1e-5)
        assert not ob.data.cycles.use_multiple_importance_sampling
    # The box's walls meet in long strips: some clusters are long, and so are their lights.
    assert any(ob.data.shape == "RECTANGLE" and ob.data.size > 1.5 * ob.data.size_y
               for ob in areas)
    np.testing.assert_allclose(report.flux_lights_w, report.flux_texels_w, rtol=1e-5)
    # Bounce intensity re-powers area lights by their own units.
    cornell.indirect_spotlights.bounce_intensity = 2.0
    ob = areas[0]
    assert ob.data.energy == pytest.approx(2.0 * max(ob.indirect_spotlight.flux_w), rel=1e-6)
    cornell.indirect_spotlights.bounce_intensity = 1.0
    # A spot re-bake turns the same light objects back into 180-degree spots.
    bake(bpy.context, BakeSettings(resolution=64, mode="adaptive", light_budget=20))
    spots = _lights(cornell)
    assert [ob.name for ob in spots] == [ob.name for ob in areas]
    for ob in spots:
        assert ob.data.type == "SPOT" and ob.data.spot_size == pytest.approx(math.pi)
        assert ob.data.energy == pytest.approx(4.0 * max(ob.indirect_spotlight.flux_w), rel=1e-6)
        assert ob.data.cycles.use_multiple_importance_sampling


def test_area_lights_over_a_lit_floor_light_the_floor_as_cycles_does(addon):
    # A sunlit wall on a sunlit floor, seen from above close to the wall: every floor point
    # lies under an area light of the floor's own bake. With Cycles' MIS on for them (areas
    # then) the floor measured 14-18 % darker than the ground truth here (BSDF rays stop at
    # the back of the light overhead); with MIS off, within the noise.
    scene = scenes.reset((1, 1))
    grey = scenes.diffuse_material("Grey floor", (0.3, 0.3, 0.3))
    white = scenes.diffuse_material("White wall", (0.8, 0.8, 0.8))
    scenes.box(scene, "Floor", (-3, -3, -0.2), (3, 3, 0), grey)
    scenes.box(scene, "Wall", (-1.5, 0, 0), (1.5, 0.2, 3), white)
    scenes.sun(scene, (0.0, 0.6, -0.8), 5.0)
    camera = scenes.camera(scene, (0, -0.6, 4), (0, -0.6, 0), 60.0)
    camera.data.type = "ORTHO"
    camera.data.ortho_scale = 1.0
    bpy.context.view_layer.update()
    result = evaluate(bpy.context, EvaluateSettings(
        bake=BakeSettings(resolution=64, mode="texel", light_model="AREA"), image_px=24,
        truth_samples=64, light_samples=64, eevee=False, texel_resolution=0,
        light_noise=False))
    assert result.baked.cycles.error.energy_ratio == pytest.approx(1.0, abs=0.06)


def test_a_room_lit_through_a_window_is_baked_where_its_light_lands(addon):
    # The sun reaches the floor through a window; the roof and the outside wall hold most of
    # the flux, and their light goes to the sky. Judged at the lit texels against one spot
    # per texel (before landing.py and the Lambertian reference) the adaptive bake measured
    # 35 % error and 0.68 of the energy here (96 px, 128 samples); with area lights judged
    # where the light lands, 7 % and 0.99 (48 px, 64 samples: 11 % and 0.98, the truth's own
    # noise 11 %).
    scenes.build_interior()
    bpy.context.view_layer.update()
    result = evaluate(bpy.context, EvaluateSettings(
        bake=BakeSettings(resolution=128, mode="adaptive", light_model="AREA"), image_px=48,
        truth_samples=64, light_samples=64, eevee=False, texel_resolution=0,
        light_noise=False))
    assert result.baked.report.lights <= math.ceil(0.02 * result.baked.report.texels)
    assert result.baked.cycles.error.block_relative_l1 < 0.2
    assert result.baked.cycles.error.energy_ratio == pytest.approx(1.0, abs=0.1)


def test_bad_model_and_target_are_refused(cornell):
    with pytest.raises(BakeError, match="Lights For: unknown choice"):
        bake(bpy.context, BakeSettings(mode="thesis", light_model="CONE"))
    with pytest.raises(BakeError, match="Error Target"):
        bake(bpy.context, BakeSettings(mode="adaptive", error_target=1.5))
    assert not emit.generated_lights(cornell)


def test_command_line_adaptive_area_bake_reports_its_estimate(cornell, tmp_path, capsys):
    path = str(tmp_path / "cornell.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    output, report = str(tmp_path / "baked.blend"), str(tmp_path / "report.json")
    code = cli.execute_cli(["bake", "--output", output, "--json", report, "--resolution", "64",
                            "--mode", "adaptive", "--light-model", "area",
                            "--error-target", "0.15"])
    assert code == 0
    assert "; error from camera 'Camera' " in capsys.readouterr().err
    with open(report, encoding="utf-8") as stream:
        data = json.load(stream)
    assert data["camera"] == "Camera" and 0.0 <= data["camera_error"] < 1.0
    low, high = data["camera_range"]
    assert low <= data["camera_error"] <= high
    assert data["suns"][0]["camera_range"] == pytest.approx([low, high])  # one sun
    assert data["settings"]["light_model"] == "AREA" and data["settings"]["mode"] == "adaptive"
    assert 0.0 < data["estimated_error"] and "estimated_error" in data["suns"][0]
    assert data["estimated_range"][0] < data["estimated_error"] < data["estimated_range"][1]
    assert data["suns"][0]["estimated_range"] == data["estimated_range"]  # one sun
    assert cli.execute_cli(["bake", "--output", output, "--light-model", "cone"]) != 0
