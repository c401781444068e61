"""The bake decides what a scene needs and says so: colour test, texels, reach, shadows."""

from __future__ import annotations

import json
import math

import bpy
import numpy as np

import builders
from indirect_spotlights import cli
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.core import reach as reach_module
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake


def _room(scene, rgb_wall=(0.8, 0.1, 0.1), rgb_floor=(0.6, 0.6, 0.6)):
    """A 6 m floor, a wall and a box under a slanted sun (builders.small_level), coloured."""
    builders.plane(scene, "Floor", size=6.0, rgb=rgb_floor)
    wall = builders.plane(scene, "Wall", size=3.0, location=(2.5, 0.0, 1.5), rgb=rgb_wall)
    wall.rotation_euler = (0.0, math.radians(-90.0), 0.0)
    builders.sun(scene, direction=(0.45, 0.3, -0.84))


def _decision(report, effect):
    found = [d for d in report.decisions if d["effect"] == effect]
    assert len(found) == 1, report.decisions
    return found[0]


def test_a_grey_scene_skips_the_colour_test_and_bakes_no_more_lights(empty_scene):
    _room(empty_scene, rgb_wall=(0.7, 0.7, 0.7))
    decided = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    colour = _decision(decided, "colour test")
    assert colour["decided"] == "skipped" and colour["figures"]["greyness"] < 0.05
    fixed = bake(bpy.context, BakeSettings(
        fixed_effects=frozenset({"colour"}), mode="thesis", resolution=64))
    assert _decision(fixed, "colour test")["decided"] == "thesis's fixed limit"
    assert decided.lights <= fixed.lights
    assert decided.flux_relative_error < 1e-6


def test_a_flat_coloured_scene_keeps_the_thesis_colour_test(empty_scene):
    _room(empty_scene)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    colour = _decision(report, "colour test")
    assert colour["decided"] == "thesis's fixed limit"
    assert colour["figures"]["greyness"] > 0.3 and colour["figures"]["texture_share"] < 0.05
    # The red wall keeps lights of its own colour.
    colours = [tuple(ob.data.color) for ob in emit.generated_lights(empty_scene)]
    assert any(c[1] < 0.5 and c[2] < 0.5 for c in colours)


def test_a_textured_floor_is_smoothed_and_bakes_fewer_lights(empty_scene):
    floor = builders.plane(empty_scene, size=8.0, rgb=(0.6, 0.5, 0.4))
    tree = floor.active_material.node_tree
    noise = tree.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 20.0
    tree.links.new(noise.outputs["Color"], tree.nodes["Diffuse BSDF"].inputs["Color"])
    builders.sun(empty_scene, direction=(0.3, 0.2, -1.0))
    decided = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    colour = _decision(decided, "colour test")
    assert colour["decided"] == "texture-smoothed" and colour["figures"]["texture_share"] > 0.3
    fixed = bake(bpy.context, BakeSettings(
        fixed_effects=frozenset({"colour"}), mode="thesis", resolution=64))
    assert decided.lights < fixed.lights


def test_every_light_gets_its_own_bounded_reach(empty_scene):
    builders.small_level(empty_scene)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    reach = _decision(report, "reach")["figures"]
    lights = emit.generated_lights(empty_scene)
    distances = np.array([ob.data.cutoff_distance for ob in lights])
    assert all(ob.data.use_custom_distance for ob in lights)
    # Blender stores the distance in single precision.
    whole_level_m = reach_module.FADE_MARGIN * reach["diagonal_m"]
    assert np.all(distances <= whole_level_m * (1 + 1e-6))
    assert np.all(distances >= reach["min_m"] * (1 - 1e-6)) and reach["min_m"] > 0
    assert reach["estimated_loss"] <= 0.01
    fixed = bake(bpy.context, BakeSettings(
        fixed_effects=frozenset({"reach"}), mode="thesis", resolution=64))
    assert not any(d["effect"] == "reach" for d in fixed.decisions)
    everywhere = {round(ob.data.cutoff_distance, 3) for ob in emit.generated_lights(empty_scene)}
    # Fixed, every light reaches so far that EEVEE's fade keeps 97.5% of its light at the
    # far end of the level.
    assert everywhere == {round(whole_level_m, 3)}


def test_a_faint_patch_is_merged_into_its_neighbours_keeping_the_flux(empty_scene):
    _room(empty_scene, rgb_floor=(0.8, 0.8, 0.8))
    # A small dark-red mat on the floor: its own colour, so its own light, but a faint one.
    builders.plane(empty_scene, "Mat", size=0.3, location=(-1.0, -1.0, 0.001),
                   rgb=(0.05, 0.012, 0.012))
    fixed = bake(bpy.context, BakeSettings(
        fixed_effects=frozenset({"reach"}), mode="thesis", resolution=96))
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=96))
    merged = _decision(report, "negligible lights")["figures"]["merged_lights"]
    assert merged >= 1 and report.lights == fixed.lights - merged
    assert report.flux_relative_error < 1e-6
    np.testing.assert_allclose(report.flux_lights_w, fixed.flux_lights_w, rtol=1e-6)


def test_near_black_texels_are_dropped_and_their_flux_kept(empty_scene):
    _room(empty_scene)
    builders.plane(empty_scene, "Soot", size=1.0, location=(-1.5, 1.0, 0.001),
                   rgb=(0.001, 0.001, 0.001))
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    texels = _decision(report, "texels")["figures"]
    assert texels["dropped_texels"] > 0
    full = bake(bpy.context, BakeSettings(
        fixed_effects=frozenset({"texels"}), mode="thesis", resolution=64))
    assert report.texels == full.texels - texels["dropped_texels"]
    np.testing.assert_allclose(report.flux_texels_w, full.flux_texels_w, rtol=1e-9)
    assert report.flux_relative_error < 1e-6


def _roof_scene(scene):
    builders.plane(scene, "Ground", size=10.0, rgb=(0.5, 0.5, 0.5))
    mesh = bpy.data.meshes.new("House")
    corners = [(x, y, z) for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (0.0, 2.0)]
    mesh.from_pydata(corners, [], [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6),
                                   (0, 2, 6, 4), (1, 5, 7, 3)])
    mesh.materials.append(builders.diffuse_material("House", (0.5, 0.5, 0.5)))
    house = bpy.data.objects.new("House", mesh)
    scene.collection.objects.link(house)
    builders.sun(scene, direction=(0.3, 0.2, -0.93))


def test_drop_outside_leaves_out_the_roof_top_only_when_asked(empty_scene):
    _roof_scene(empty_scene)
    default = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    assert not any(d["effect"] == "texels outside" for d in default.decisions)
    dropped = bake(bpy.context, BakeSettings(mode="thesis", resolution=64, drop_outside=True))
    outside = _decision(dropped, "texels outside")["figures"]
    # The 2 m x 2 m roof is about 4% of the 10 m ground's sun view.
    assert 0.02 < outside["dropped_flux_share"] < 0.08
    assert dropped.texels == default.texels - outside["dropped_texels"]
    # No light stands on the roof any more.
    assert all(ob.location.z < 1.9 for ob in emit.generated_lights(empty_scene))


def test_decisions_reach_the_command_line_and_its_json(empty_scene, tmp_path, capsys):
    _roof_scene(empty_scene)
    path = str(tmp_path / "roof.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    report_path = str(tmp_path / "r.json")
    code = cli.run(["bake", path, "--output", str(tmp_path / "out.blend"), "--json",
                    report_path, "--resolution", "48", "--drop-outside", "--shadows", "auto",
                    "--mode", "thesis"],  # the colour test is the thesis's
                   open_file=True)
    assert code == 0
    err = capsys.readouterr().err
    for effect in ("colour test", "texels outside", "texels", "negligible lights", "reach",
                   "shadows"):
        assert f"indirect_spotlights: decided {effect}: " in err
    with open(report_path, encoding="utf-8") as stream:
        written = json.load(stream)
    assert written["settings"]["drop_outside"] is True
    assert {d["effect"] for d in written["decisions"]} >= {"colour test", "reach", "shadows"}


def test_automatic_shadows_are_reported(empty_scene):
    _roof_scene(empty_scene)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64, shadows="AUTO"))
    shadows = _decision(report, "shadows")["figures"]
    lit = sum(ob.data.use_shadow for ob in emit.generated_lights(empty_scene))
    assert shadows["shadowed_lights"] == lit and shadows["lights"] == report.lights
    assert 0 < lit < report.lights


def test_the_per_texel_reference_keeps_one_light_per_texel(empty_scene):
    _room(empty_scene)
    report = bake(bpy.context, BakeSettings(resolution=32, mode="texel"))
    effects = {d["effect"] for d in report.decisions}
    assert not effects & {"colour test", "negligible lights", "reach"}
    assert report.lights == report.texels
