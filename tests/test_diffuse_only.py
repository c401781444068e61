"""Diffuse Only: generated lights stay out of glossy reflections and volumes by default, in
Cycles and EEVEE; the setting survives re-bakes, counts in the edit detection, and the
command line can turn it off. Also the other settings a lighting artist looks at."""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights import cli
from indirect_spotlights.bake.blender import edits, emit
from indirect_spotlights.bake.blender.versions import eevee_engine_id
from indirect_spotlights.bake.core.settings import BakeSettings

DIFFUSE_ONLY = {"specular_factor": 0.0, "volume_factor": 0.0, "diffuse_factor": 1.0,
                "transmission_factor": 1.0}
SEEN = {"visible_glossy": False, "visible_volume_scatter": False, "visible_diffuse": True,
        "visible_transmission": True, "visible_camera": False}


def _reach(ob):
    return ({name: getattr(ob.data, name) for name in DIFFUSE_ONLY},
            {name: getattr(ob, name) for name in SEEN})


def _bake():
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}


@pytest.fixture
def level(empty_scene):
    builders.small_level(empty_scene)
    empty_scene.indirect_spotlights.resolution = 32
    return empty_scene


def test_diffuse_only_is_the_default_and_survives_a_rebake(level):
    assert level.indirect_spotlights.diffuse_only and BakeSettings(mode="thesis").diffuse_only
    _bake()
    lights = emit.generated_lights(level)
    assert len(lights) > 5
    assert all(_reach(ob) == (DIFFUSE_ONLY, SEEN) for ob in lights)
    assert not any(edits.is_edited(ob) for ob in lights)  # the bake's own settings: no edit
    _bake()
    again = emit.generated_lights(level)
    assert sorted(ob.name for ob in again) == sorted(ob.name for ob in lights)
    assert all(_reach(ob) == (DIFFUSE_ONLY, SEEN) for ob in again)
    assert not edits.protected_lights(level)


def test_an_artists_specular_is_an_edit_that_a_rebake_keeps(level):
    # EEVEE's Glossy factor and Cycles' glossy ray visibility are each the artist's switch
    # for a light's highlight: turning either back on is an edit.
    _bake()
    lights = sorted(emit.generated_lights(level), key=lambda ob: ob.data.energy)
    flux_before = np.sum([ob.indirect_spotlight.flux_w for ob in lights], axis=0)
    eevee_light, cycles_light = lights[-1], lights[-2]
    eevee_light.data.specular_factor = 1.0
    cycles_light.visible_glossy = True
    assert edits.edited_settings(eevee_light) == ["specular_factor"]
    assert edits.edited_settings(cycles_light) == ["visible_glossy"]
    _bake()
    assert level.objects[eevee_light.name].data.specular_factor == 1.0
    assert level.objects[cycles_light.name].visible_glossy
    assert {ob.name for ob in edits.protected_lights(level)} == {eevee_light.name,
                                                              cycles_light.name}
    others = [ob for ob in emit.generated_lights(level) if not edits.is_protected(ob)]
    assert others and all(_reach(ob) == (DIFFUSE_ONLY, SEEN) for ob in others)
    # The kept lights' surfaces were not baked again beside them.
    after = np.sum([ob.indirect_spotlight.flux_w for ob in emit.generated_lights(level)],
                   axis=0)
    np.testing.assert_allclose(after, flux_before, rtol=1e-6)


def test_turned_off_the_next_bake_lights_glossy_surfaces_and_volumes(level):
    _bake()
    level.indirect_spotlights.diffuse_only = False
    _bake()
    lights = emit.generated_lights(level)
    assert not edits.protected_lights(level)  # the bake changed them, not the artist
    for ob in lights:
        data, seen = _reach(ob)
        assert data == DIFFUSE_ONLY | {"specular_factor": 1.0, "volume_factor": 1.0}
        assert seen == SEEN | {"visible_glossy": True, "visible_volume_scatter": True}
    assert level.indirect_spotlights.last_lights == len(lights)


def test_a_light_link_is_left_empty_and_an_artists_link_is_kept(level):
    _bake()
    lights = emit.generated_lights(level)
    assert all(ob.light_linking.receiver_collection is None
               and ob.light_linking.blocker_collection is None for ob in lights)
    characters = bpy.data.collections.new("Characters")
    linked = lights[0]
    linked.light_linking.blocker_collection = characters
    assert edits.edited_settings(linked) == ["light_blockers"]
    _bake()
    assert level.objects[linked.name].light_linking.blocker_collection == characters


def test_the_command_line_option_overrides_the_scenes_setting(level, tmp_path):
    parse = cli.build_parser().parse_args
    level.indirect_spotlights.diffuse_only = False
    assert not cli.bake_settings(parse(["bake"]), level).diffuse_only
    assert cli.bake_settings(parse(["bake", "--diffuse-only"]), level).diffuse_only
    level.indirect_spotlights.diffuse_only = True
    assert cli.bake_settings(parse(["bake"]), level).diffuse_only
    assert not cli.bake_settings(parse(["bake", "--no-diffuse-only"]), level).diffuse_only

    # Through to the lights of the saved file.
    path, output = str(tmp_path / "level.blend"), str(tmp_path / "baked.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    assert cli.run(["bake", path, "--output", output, "--quiet", "--no-diffuse-only"],
                   open_file=True) == 0
    bpy.ops.wm.open_mainfile(filepath=output)
    lights = emit.generated_lights(bpy.context.scene)
    assert lights and all(ob.data.specular_factor == 1.0 and ob.visible_glossy
                          for ob in lights)


def _mirror_floor_and_a_sunlit_wall(scene):
    """A metal floor that only mirrors (no diffuse at all) in front of a sunlit red wall,
    seen by a camera low over the floor: the floor shows nothing but the reflections of the
    wall's bounce lights."""
    floor = builders.plane(scene, "Mirror Floor", size=6.0)
    tree = floor.data.materials[0].node_tree
    metal = tree.nodes.new("ShaderNodeBsdfPrincipled")
    metal.inputs["Base Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    metal.inputs["Metallic"].default_value = 1.0
    metal.inputs["Roughness"].default_value = 0.05
    output = next(node for node in tree.nodes if node.type == "OUTPUT_MATERIAL")
    tree.links.new(metal.outputs["BSDF"], output.inputs["Surface"])
    wall = builders.plane(scene, "Wall", size=3.0, location=(2.5, 0.0, 1.5),
                          rgb=(0.8, 0.1, 0.1))
    wall.rotation_euler = (0.0, math.radians(-90.0), 0.0)
    builders.sun(scene, direction=(0.6, 0.0, -0.8))
    camera = builders.camera(scene, location=(-2.5, 0.0, 0.6))
    camera.rotation_euler = (math.radians(80.0), 0.0, math.radians(-90.0))
    scene.world = None


def _render_bounce_lights_alone(scene, engine, path):
    """The brightest pixel of a small render in which only the generated lights shine."""
    for ob in scene.objects:
        if ob.type == "LIGHT" and not edits.is_generated(ob):
            ob.hide_render = True
    render = scene.render
    render.engine = engine
    render.resolution_x, render.resolution_y, render.resolution_percentage = 40, 30, 100
    render.image_settings.file_format = "PNG"
    render.filepath = path
    scene.cycles.samples, scene.cycles.device = 8, "CPU"
    scene.eevee.taa_render_samples = 4
    assert bpy.ops.render.render(write_still=True) == {"FINISHED"}
    image = bpy.data.images.load(path)
    pixels = np.array(image.pixels[:]).reshape(-1, 4)[:, :3]
    bpy.data.images.remove(image)
    for ob in scene.objects:
        if ob.type == "LIGHT" and not edits.is_generated(ob):
            ob.hide_render = False
    return float(pixels.max())


@pytest.mark.parametrize("engine", ["CYCLES", "EEVEE"])
def test_a_mirror_floor_shows_no_highlight_of_a_bounce_light(empty_scene, engine, tmp_path):
    # The point of Diffuse Only, rendered: Cycles ignores specular_factor (it takes the
    # object's glossy ray visibility), EEVEE takes either.
    _mirror_floor_and_a_sunlit_wall(empty_scene)
    empty_scene.indirect_spotlights.resolution = 24
    _bake()
    engine_id = "CYCLES" if engine == "CYCLES" else eevee_engine_id(bpy.app.version)
    diffuse_only = _render_bounce_lights_alone(empty_scene, engine_id,
                                               str(tmp_path / "diffuse_only.png"))
    empty_scene.indirect_spotlights.diffuse_only = False
    _bake()
    glossy = _render_bounce_lights_alone(empty_scene, engine_id, str(tmp_path / "glossy.png"))
    assert glossy > 0.5  # the highlights the floor would show
    assert diffuse_only < 0.02
