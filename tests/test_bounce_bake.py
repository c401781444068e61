"""Further bounces through real Blender: the Cornell box with 2 bounces, an open ground plane
that needs none, re-bakes and clearing, and the command line's settings."""

from __future__ import annotations

import json
import math

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights import cli
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.core.errors import BakeError
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake
from indirect_spotlights.demo import cornell_box


def _by_bounce(scene) -> dict[int, list]:
    found: dict[int, list] = {}
    for ob in emit.generated_lights(scene):
        found.setdefault(ob.indirect_spotlight.bounce, []).append(ob)
    return found


def _bounce_decisions(report):
    """The report's decisions on further bounces (the bake's other decisions left out)."""
    return [d for d in report.decisions if d["effect"].startswith("bounce")]


@pytest.fixture(scope="module")
def cornell_two_bounces(addon):
    """The Cornell box baked once with at most 2 bounces (module scope: one bake for the
    tests that only read it)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = cornell_box.build()
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=48, max_bounces=2))
    return scene, report


def test_cornell_box_with_two_bounces_emits_bounce_2_lights_carrying_the_reflected_flux(
        cornell_two_bounces):
    scene, report = cornell_two_bounces
    (decision,) = _bounce_decisions(report)
    assert decision["effect"] == "bounce 2" and decision["decided"] == "simulated"
    figures = decision["figures"]
    assert figures["estimated_fraction"] > figures["threshold"] == 0.05
    lights = _by_bounce(scene)
    assert set(lights) == {1, 2} and len(lights[2]) == figures["lights"] > 5
    # The bounce-2 lights carry exactly the flux the captured surfaces reflect ...
    flux_2 = emit.baked_flux_w(scene, lights[2]).sum()
    assert flux_2 == pytest.approx(figures["reflected_w"], rel=1e-5)
    # ... which is their albedo times the flux they received from the bounce-1 lights (the
    # box's white, red and green walls: between 0.3 and 0.8 of it).
    assert 0.3 < figures["received_albedo"] < 0.8
    # The bounce-1 lights emit what the sun's texels reflect; the surfaces the panoramic
    # cameras saw received less than the share that hits geometry (what they missed).
    flux_1 = emit.baked_flux_w(scene, lights[1]).sum()
    assert figures["emitted_w"] == pytest.approx(flux_1, rel=1e-5)
    # 5.3 measured 1.47 while the worlds made "black" were grey there (render_scene.make_black).
    assert 0.5 < figures["camera_coverage"] < 1.1
    assert figures["received_w"] < flux_1
    # The report's flux check covers both bounces.
    np.testing.assert_allclose(report.flux_lights_w, report.flux_texels_w, rtol=1e-6)
    assert report.lights == len(lights[1]) + len(lights[2])
    assert report.seconds["bounces"] > 0.0
    assert any(line.startswith("bounce 2: simulated (estimated ") for line in
               report.decision_lines())


def test_bounce_lights_belong_to_their_sun_and_follow_its_intensity(cornell_two_bounces):
    scene, _ = cornell_two_bounces
    lights = _by_bounce(scene)[2]
    sun = scene.objects["Sun"] if "Sun" in scene.objects else lights[0].indirect_spotlight.sun
    assert all(ob.indirect_spotlight.sun == sun for ob in lights)
    before = [ob.data.energy for ob in lights]
    sun.indirect_sun.bounce_intensity = 2.0
    assert [ob.data.energy for ob in lights] == pytest.approx([2.0 * e for e in before])
    sun.indirect_sun.bounce_intensity = 1.0


def test_open_ground_plane_decides_not_to_simulate_bounce_2_and_says_so(empty_scene):
    builders.plane(empty_scene, "Ground", size=20.0, rgb=(0.8, 0.8, 0.8))
    builders.sun(empty_scene, direction=(0.3, 0.2, -0.9))
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=32, max_bounces=3))
    assert [(d["effect"], d["decided"]) for d in _bounce_decisions(report)] == [
        ("bounce 2", "skipped"), ("bounce 3", "skipped")]
    figures = _bounce_decisions(report)[0]["figures"]
    assert figures["hit_fraction"] == 0.0 and figures["estimated_fraction"] == 0.0
    assert set(_by_bounce(empty_scene)) == {1}
    assert any(line.startswith("bounce 2: skipped (estimated 0.0% of the first bounce's "
                               "light on the receivers") for line in report.decision_lines())


def test_a_rebake_with_one_bounce_removes_the_bounce_lights_and_clear_removes_all(
        empty_scene):
    scene = cornell_box.build()
    bake(bpy.context, BakeSettings(
        mode="thesis", resolution=32, max_bounces=2, bounce_threshold=0.0))
    assert 2 in _by_bounce(scene)
    records = {source.bounce for source in scene.indirect_spotlights.sources}
    assert records == {1, 2}
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=32))
    assert set(_by_bounce(scene)) == {1} and _bounce_decisions(report) == []
    bake(bpy.context, BakeSettings(
        mode="thesis", resolution=32, max_bounces=2, bounce_threshold=0.0))
    assert emit.remove_generated(scene) > 0
    assert emit.generated_lights(scene) == [] and len(scene.indirect_spotlights.sources) == 0


def test_a_kept_bounce_2_light_survives_a_rebake_and_is_not_doubled(empty_scene):
    scene = cornell_box.build()
    settings = BakeSettings(mode="thesis", resolution=32, max_bounces=2, bounce_threshold=0.0)
    bake(bpy.context, settings)
    strongest = max(_by_bounce(scene)[2], key=lambda ob: max(ob.indirect_spotlight.flux_w))
    strongest.indirect_spotlight.keep = True
    kept_flux = max(strongest.indirect_spotlight.flux_w)
    report = bake(bpy.context, settings)
    assert strongest.name in scene.objects and report.kept_lights == 1
    assert _bounce_decisions(report)[0]["figures"]["texels_owned_by_kept_lights"] > 0
    # No new bounce-2 light sits on the kept light's source with its flux again.
    others = [ob for ob in _by_bounce(scene)[2] if ob != strongest]
    nearest = min(others, key=lambda ob: (ob.location - strongest.location).length)
    assert ((nearest.location - strongest.location).length > 1e-3
            or max(nearest.indirect_spotlight.flux_w) < 0.5 * kept_flux)


@pytest.mark.parametrize("field, value, message", [
    ("max_bounces", 0, "Max Bounces 0 is out of range"),
    ("max_bounces", 5, "Max Bounces 5 is out of range"),
    ("bounce_threshold", -0.1, "Bounce Threshold -0.1 is out of range 0..1"),
    ("bounce_threshold", float("nan"), "Bounce Threshold nan must be a finite number"),
])
def test_bad_bounce_settings_fail_clearly(field, value, message):
    with pytest.raises(BakeError, match=message):
        BakeSettings(**{field: value}).validated()


def test_the_command_line_takes_the_bounce_settings(empty_scene, tmp_path, capsys):
    cornell_box.build()
    path, output = str(tmp_path / "box.blend"), str(tmp_path / "baked.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    # Adaptive, the default: its further bounces cluster as the thesis does (they have no
    # landing rays to steer splits; this raised a ValueError before).
    assert cli.run(["bake", path, "--output", output, "--resolution", "32", "--mode",
                    "adaptive", "--max-bounces", "2", "--bounce-threshold", "0.01"],
                   open_file=True) == 0
    assert "decided bounce 2: simulated" in capsys.readouterr().err
    assert cli.run(["bake", path, "--output", output, "--max-bounces", "7"],
                   open_file=True) == cli.EXIT_USAGE
    assert capsys.readouterr().err.strip().splitlines() == [
        "indirect_spotlights: error: Max Bounces 7 is out of range 1..4"]


def test_the_panel_settings_reach_the_bake(empty_scene):
    stored = empty_scene.indirect_spotlights
    assert (stored.max_bounces, stored.bounce_threshold) == (1, pytest.approx(0.05))
    stored.max_bounces, stored.bounce_threshold = 3, 0.2
    settings = stored.to_bake_settings()
    assert (settings.max_bounces, settings.bounce_threshold) == (3, pytest.approx(0.2))


def test_evaluate_with_two_bounces_compares_with_a_two_bounce_truth(empty_scene, tmp_path,
                                                                    capsys):
    cornell_box.build()
    report = tmp_path / "evaluation.json"
    tiny = ["--resolution", "32", "--texel-resolution", "0", "--size", "48", "--samples", "32",
            "--no-eevee", "--no-light-noise"]
    assert cli.execute_cli(["evaluate", "--json", str(report), "--bounces", "2", *tiny]) == 0
    assert "decided bounce 2: simulated" in capsys.readouterr().err
    data = json.loads(report.read_text(encoding="utf-8"))
    assert data["settings"]["bounces"] == 2 and data["settings"]["bake"]["max_bounces"] == 2
    assert "bounce 2" in {d["effect"] for d in data["baked"]["decisions"]}
    assert data["baked"]["bake_seconds"]["bounces"] > 0.0
    # The two-bounce bake carries the box's second bounce (one bounce alone gives about 0.63
    # of this truth's light at RSM 64 with the lamp's framing). At RSM 32 and 48 px where the
    # camera sees a light lands with the clusters' layout: measured 0.79 with the lamp's roll,
    # 1.28 with the level framed edge-on, the same 11.7 W of bounce-2 flux in both.
    assert 0.7 < data["baked"]["cycles"]["error"]["energy_ratio"] < 1.4
    assert cli.execute_cli(["evaluate", "--json", str(report), "--bounces", "0"]) == 2
    assert "Max Bounces 0 is out of range" in capsys.readouterr().err


def _closed_box(scene, albedo=0.5):
    """A 4 m cube of six inward-facing grey walls centred on the origin."""
    for name, location, rotation in [
            ("Floor", (0, 0, -2), (0, 0, 0)), ("Ceiling", (0, 0, 2), (math.pi, 0, 0)),
            ("East", (2, 0, 0), (0, -math.pi / 2, 0)), ("West", (-2, 0, 0), (0, math.pi / 2, 0)),
            ("North", (0, 2, 0), (math.pi / 2, 0, 0)), ("South", (0, -2, 0), (-math.pi / 2, 0, 0))]:
        builders.plane(scene, name, size=4.0, location=location,
                       rgb=(albedo, albedo, albedo)).rotation_euler = rotation
    bpy.context.view_layer.update()


def test_a_light_in_a_closed_box_is_fully_enclosed_and_its_watt_all_arrives(empty_scene,
                                                                            tmp_path):
    from indirect_spotlights.bake.blender import bounce_capture, surfaces
    from indirect_spotlights.bake.core.clustering import AggregateLights

    _closed_box(empty_scene)
    light = AggregateLights(np.array([[0.3, 0.2, -1.99]]), np.array([[0.0, 0.0, 1.0]]),
                            np.array([[1.0, 1.0, 1.0]]), np.array([1]), np.array([1.0]),
                            np.zeros(1, dtype=np.int64), np.array([0.0]))
    level = surfaces.RenderedSurfaces(bpy.context.view_layer,
                                      bpy.context.evaluated_depsgraph_get(), np.zeros(3))
    assert bounce_capture.enclosure(level, light, 0.0, 20.0) == (1.0, 1.0)
    texels = bounce_capture.render_group_view(
        empty_scene, bpy.context.view_layer, light, 0.0, np.array([0.0, 0.0, 0.0]), (128, 64),
        np.zeros(3), str(tmp_path))
    # Every watt the spot emits lands on a wall the camera at the centre sees.
    np.testing.assert_allclose(texels.received_w.sum(axis=0), 1.0, rtol=0.03)
    np.testing.assert_allclose(texels.flux_w, 0.5 * texels.received_w, rtol=1e-6)
    # The floor holding the light gets none of it (a 180° spot lights its own plane at 90°):
    # the walls and ceiling, 80 m², are what was seen lit.
    assert texels.surface_area_m2.sum() == pytest.approx(80.0, rel=0.03)
    assert set(empty_scene.objects.keys()) == {"Floor", "Ceiling", "East", "West", "North",
                                               "South"}
