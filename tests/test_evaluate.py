"""The evaluate command and the panel's Evaluate button on the Cornell box (CC BY 3.0,
Williams College; see demo/cornell_box/copyright.txt), at a tiny size: real Cycles and EEVEE
renders, figures in the JSON, pictures on disk, and the user's scene as it was."""

from __future__ import annotations

import json
import math
import os

import bpy
import pytest

from indirect_spotlights import cli
from indirect_spotlights.bake.blender import emit, render_scene
from indirect_spotlights.demo import cornell_box
from indirect_spotlights.ui.panel import evaluation_lines

TINY = ["--resolution", "32", "--texel-resolution", "64", "--size", "48", "--samples", "32",
        "--eevee-samples", "2"]


def _scene_state(scene):
    """What evaluate must leave as it was: data-block counts, render settings, every lamp."""
    render = scene.render
    return {
        "counts": {name: len(getattr(bpy.data, name)) for name in
                   ("objects", "lights", "collections", "scenes", "worlds", "cameras",
                    "materials", "meshes", "images")},
        "render": (render.engine, render.resolution_x, render.resolution_y, render.filepath,
                   render.film_transparent, scene.cycles.samples, scene.cycles.max_bounces),
        "world": scene.world.name if scene.world else None,
        "camera": scene.camera.name,
        "lamps": sorted((ob.name, ob.hide_render, round(ob.data.energy, 6), tuple(ob.location))
                        for ob in scene.objects if ob.type == "LIGHT"),
        "collection": scene.indirect_spotlights.collection.name,
        "passes": (bpy.context.view_layer.use_pass_diffuse_direct,
                   bpy.context.view_layer.use_pass_diffuse_indirect),
    }


@pytest.fixture
def baked_cornell(addon):
    """The Cornell box with a bake of its own in it: evaluate must not touch those lights."""
    scene = cornell_box.build()
    scene.indirect_spotlights.resolution = 64
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    assert len(emit.generated_lights(scene)) > 5
    return scene


def _finite_figures(figures):
    assert set(figures) == {"relative_l1", "block_relative_l1", "relative_rmse", "energy_ratio",
                            "hot_blocks", "dark_blocks"}
    assert all(math.isfinite(value) and value >= 0.0 for value in figures.values()), figures


def test_evaluate_writes_figures_and_pictures_and_leaves_the_scene(baked_cornell, tmp_path):
    before = _scene_state(baked_cornell)
    report, images = tmp_path / "evaluation.json", tmp_path / "pictures"
    code = cli.execute_cli(["evaluate", "--json", str(report), "--images", str(images), *TINY])
    assert code == 0
    assert _scene_state(baked_cornell) == before

    data = json.loads(report.read_text(encoding="utf-8"))
    assert data["camera"] == "Camera" and data["suns"] == ["Sun"]
    assert data["surface_pixels"] > 500
    _finite_figures(data["truth"]["noise"])
    assert len(data["truth"]["seconds"]) == 2
    baked, texel = data["baked"], data["per_texel"]
    # The bake evaluated is the scene's, as Bake makes it (the panel's default: adaptive).
    assert baked["mode"] == baked_cornell.indirect_spotlights.mode == "adaptive"
    assert texel["mode"] == "texel"
    assert (baked["resolution"], texel["resolution"]) == (32, 64)
    assert 5 <= baked["lights"] < texel["lights"] == texel["texels"]
    for result in (baked["cycles"], texel["cycles"], baked["eevee"]):
        _finite_figures(result["error"])
        assert result["seconds"] > 0.0
        assert set(result["within_truth_noise"]) == set(result["error"])
    _finite_figures(baked["cycles"]["render_noise"])
    assert texel["eevee"] is None  # the reference is a Cycles render only
    assert set(baked["bake_seconds"]) == {"capture", "cluster", "emit", "estimate", "total"}
    assert set(data["seconds"]) == {"truth", "baked", "per_texel", "total"}
    # One light per texel carries the RSM's flux in Blender's units, so the light the camera
    # sees comes close to the path-traced bounce. Measured here: 1.078 (the truth's own energy
    # noise: 0.5%). It is above 1 because a coarse texel's point light over-lights the faces
    # right next to it (1.02 with a 256-texel RSM at 128 px, docs/accuracy.md). The
    # band allows for that and still catches a unit error (x pi, x4, /4, a lost channel).
    assert 0.8 < texel["cycles"]["error"]["energy_ratio"] < 1.3
    # EEVEE's Diffuse Light pass of the same lights agrees with Cycles' in total. (Blender 5.3
    # had measured EEVEE 1.39 against Cycles 0.89 here while its "black" worlds were grey:
    # render_scene.make_black.)
    assert baked["eevee"]["error"]["energy_ratio"] == pytest.approx(
        baked["cycles"]["error"]["energy_ratio"], rel=0.15)
    # Away from the image's edge (where Cycles' pixel filter sees beyond the frame and
    # EEVEE's does not) the two engines carry the same light to 5%. A reach cut at the
    # level's diagonal had EEVEE fade 10% of the box's light away (docs/accuracy.md).
    assert baked["eevee"]["energy_vs_cycles"] == pytest.approx(1.0, abs=0.05)

    expected = {"side_by_side", "eevee", "difference_baked", "difference_per_texel",
                "difference_baked_vs_per_texel", "difference_truth_noise", "difference_eevee"}
    assert set(data["images"]) == expected
    for name in expected:
        path = images / f"{name}.png"
        picture = bpy.data.images.load(str(path))  # Blender reads what we wrote
        width, height = picture.size
        assert height == 27 and width in (48, 3 * 48 + 8), (name, picture.size)
        bpy.data.images.remove(picture)


def test_evaluate_bakes_the_scenes_settings_changed_by_the_options_given(addon):
    """What `evaluate` measures is the bake `bake` and the panel make, not a fixed one."""
    from indirect_spotlights.cli import evaluate as evaluate_cli

    scene = cornell_box.build()
    stored = scene.indirect_spotlights
    stored.resolution, stored.mode, stored.light_model, stored.light_budget = 96, "thesis", \
        "AREA", 40
    stored.distance_m = 0.5
    parse = cli.build_parser().parse_args
    plain = evaluate_cli._settings(parse(["evaluate", "--json", "x.json"]), scene).bake
    assert (plain.resolution, plain.mode, plain.light_model, plain.light_budget) == \
        (96, "thesis", "AREA", 40)
    assert plain.limits.distance_m == pytest.approx(0.5) and plain.max_bounces == 1
    given = evaluate_cli._settings(parse(
        ["evaluate", "--json", "x.json", "--resolution", "64", "--mode", "adaptive",
         "--lights-for", "game", "--distance", "2", "--bounces", "2"]), scene).bake
    assert (given.resolution, given.mode, given.light_model, given.light_budget) == \
        (64, "adaptive", "SPOT", 40)
    assert given.limits.distance_m == pytest.approx(2.0) and given.max_bounces == 2


def test_evaluate_refuses_bad_input_in_one_line(addon, tmp_path, capsys):
    cornell_box.build()
    report = str(tmp_path / "never.json")
    assert cli.execute_cli(["evaluate"]) == 2  # neither --json nor --images
    assert cli.execute_cli(["evaluate", "--json", report, "--size", "2"]) == 2
    bpy.data.objects.remove(bpy.data.objects["Camera"])
    assert cli.execute_cli(["evaluate", "--json", report]) == 2  # the input: no camera
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(errors) == 3 and "no camera" in errors[2]
    assert not os.path.exists(report)


def test_the_panels_evaluate_button_stores_the_figures(baked_cornell):
    settings = baked_cornell.indirect_spotlights
    settings.resolution = 32
    lights_before = sorted(ob.name for ob in emit.generated_lights(baked_cornell))
    assert not settings.eval_done
    result = bpy.ops.indirect_spotlights.evaluate(image_px=32, samples=16)
    assert result == {"FINISHED"}
    assert settings.eval_done and settings.eval_resolution == 32 and settings.eval_lights > 5
    assert 0.0 < settings.eval_error < 2.0 and 0.0 < settings.eval_noise < 1.0
    assert 0.2 < settings.eval_energy_ratio < 2.0 and settings.eval_eevee_error > 0.0
    assert sorted(ob.name for ob in emit.generated_lights(baked_cornell)) == lights_before
    lines = evaluation_lines(settings)
    assert any(line.startswith("Off from Cycles' own bounce by ") for line in lines)
    # The last bake (the fixture's, at 64) gives the estimate of the next step.
    assert lines[-1].startswith("Next step, res 128: ~") and "(estimate)" in lines[-1]


def _sky(strength: float) -> bpy.types.World:
    """A world lit like an overcast sky (a node tree on every version)."""
    world = bpy.data.worlds.new("Overcast")
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    background = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
    background.inputs["Color"].default_value = (0.8, 0.9, 1.0, 1.0)
    background.inputs["Strength"].default_value = strength
    return world


def test_the_users_sky_lights_neither_the_evaluation_nor_the_bounce_renders(addon):
    # The ground truth is the sun's bounce alone: a sky of the user's must not add to it,
    # in any version (from 5.0 a new world lights the scene even with use_nodes off), and
    # the further-bounce cameras see only the bounce lights. The user's world stays theirs.
    from indirect_spotlights.bake.evaluation.evaluate import EvaluateSettings, evaluate
    from indirect_spotlights.bake.core.settings import BakeSettings

    scene = cornell_box.build()
    settings = EvaluateSettings(bake=BakeSettings(
        mode="thesis", resolution=32), image_px=24, truth_samples=16,
                                light_samples=16, eevee=False, texel_resolution=0,
                                light_noise=False)
    dark = evaluate(bpy.context, settings)
    sky = _sky(2.0)
    scene.world = sky
    lit = evaluate(bpy.context, settings)
    assert scene.world == sky
    assert float(lit.truth.image.sum()) == pytest.approx(float(dark.truth.image.sum()), rel=1e-6)
    assert float(lit.baked.cycles.image.sum()) == pytest.approx(
        float(dark.baked.cycles.image.sum()), rel=1e-6)
    with render_scene.temporary_render_scene(scene, bpy.context.view_layer, (0.0, 0.0, 0.0),
                                             "test") as temp:
        assert temp.world != sky and tuple(temp.world.color) == (0.0, 0.0, 0.0)
        for node in temp.world.node_tree.nodes if temp.world.node_tree else ():
            if node.type == "BACKGROUND":
                assert node.inputs["Strength"].default_value == 0.0
    assert scene.world == sky and "IndirectSpotlights test world" not in bpy.data.worlds
