"""A bake of one sun replaces that sun's lights and records and leaves the other suns'."""

from __future__ import annotations

import bpy
import pytest

import builders
from indirect_spotlights import cli
from indirect_spotlights.bake.blender import edits, emit
from indirect_spotlights.bake.blender.pipeline import bake
from indirect_spotlights.bake.core.settings import BakeSettings


def _two_suns(scene):
    builders.small_level(scene)  # its sun is "Sun"
    builders.sun(scene, direction=(-0.3, 0.4, -0.8), strength=2.0, name="Sun2")
    bpy.context.view_layer.update()


def _bake(sun_name="", keep_edits=True):
    return bake(bpy.context, BakeSettings(mode="thesis", resolution=32, sun_name=sun_name),
                keep_edits=keep_edits)


def _lights_of(scene, sun_name):
    """(name, energy, location, colour, bake id) of each of the sun's generated lights."""
    return sorted((ob.name, ob.data.energy, tuple(ob.location), tuple(ob.data.color),
                   ob.indirect_spotlight.bake_id) for ob in emit.generated_lights(scene)
                  if ob.indirect_spotlight.sun is not None
                  and ob.indirect_spotlight.sun.name == sun_name)


def _records_of(scene, sun_name):
    """(bake id, position, normal, area, texels recorded) of each of the sun's records."""
    return sorted((record.bake_id, tuple(record.position_m), tuple(record.normal),
                   record.area_m2, len(edits.seeds_of(record)))
                  for record in scene.indirect_spotlights.sources
                  if record.sun is not None and record.sun.name == sun_name)


@pytest.mark.parametrize("first", ["both suns", "Sun"])
def test_baking_one_sun_leaves_the_other_suns_lights_and_records(empty_scene, first):
    # Before, a bake of only Sun2 removed every light of Sun and forgot its records.
    _two_suns(empty_scene)
    _bake("" if first == "both suns" else "Sun")
    sun_lights, sun_records = _lights_of(empty_scene, "Sun"), _records_of(empty_scene, "Sun")
    assert len(sun_lights) > 5 and len(sun_records) == len(sun_lights)
    second = _bake("Sun2")
    assert [figure["sun"] for figure in second.suns] == ["Sun2"]
    assert _lights_of(empty_scene, "Sun") == sun_lights
    assert _records_of(empty_scene, "Sun") == sun_records
    sun2_lights = _lights_of(empty_scene, "Sun2")
    assert len(sun2_lights) == second.lights > 5
    assert len(_records_of(empty_scene, "Sun2")) == len(sun2_lights)
    # And the other way round: Sun again leaves Sun2's as they now are.
    _bake("Sun")
    assert _lights_of(empty_scene, "Sun2") == sun2_lights
    assert len(_lights_of(empty_scene, "Sun")) == len(sun_lights)


def test_rebake_all_of_one_sun_leaves_the_other_suns_kept_lights(empty_scene):
    _two_suns(empty_scene)
    _bake()
    kept = max((ob for ob in emit.generated_lights(empty_scene)
                if ob.indirect_spotlight.sun.name == "Sun"), key=lambda ob: ob.data.energy)
    kept.indirect_spotlight.keep = True
    deleted = next(ob for ob in emit.generated_lights(empty_scene)
                   if ob.indirect_spotlight.sun.name == "Sun" and ob != kept)
    bpy.data.objects.remove(deleted)
    sun_lights, sun_records = _lights_of(empty_scene, "Sun"), _records_of(empty_scene, "Sun")
    _bake("Sun2", keep_edits=False)
    assert _lights_of(empty_scene, "Sun") == sun_lights
    assert _records_of(empty_scene, "Sun") == sun_records


def test_the_command_line_bakes_one_sun_in_place(empty_scene, tmp_path):
    _two_suns(empty_scene)
    _bake()
    sun_lights = _lights_of(empty_scene, "Sun")
    path = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)
    assert cli.run(["bake", path, "--in-place", "--sun", "Sun2", "--resolution", "32",
                    "--quiet"], open_file=True) == 0
    bpy.ops.wm.open_mainfile(filepath=path)
    assert _lights_of(bpy.context.scene, "Sun") == sun_lights
    assert _lights_of(bpy.context.scene, "Sun2")


@pytest.mark.parametrize("gone", ["dark", "hidden", "deleted"])
def test_a_sun_that_lights_nothing_loses_its_lights_but_not_its_kept_ones(empty_scene, gone):
    # A dark (or hidden, or deleted) sun lights nothing, so its bounce lights carry light
    # the scene no longer has, and no bake of that sun could replace them: any bake removes
    # them, a bake of another sun too, the ones the artist kept or edited aside. A sun that
    # still shines keeps its lights through a bake of another.
    _two_suns(empty_scene)
    builders.sun(empty_scene, direction=(0.2, -0.3, -0.9), strength=1.5, name="Sun3")
    _bake()
    sun = empty_scene.objects["Sun"]
    mine = [ob for ob in emit.generated_lights(empty_scene) if ob.indirect_spotlight.sun == sun]
    mine[0].indirect_spotlight.keep = True
    mine[1].data.energy *= 2.0
    kept = {mine[0].name, mine[1].name}
    sun2_count, sun3_lights = len(_lights_of(empty_scene, "Sun2")), _lights_of(empty_scene, "Sun3")
    if gone == "dark":
        sun.data.energy = 0.0
    elif gone == "hidden":
        sun.hide_render = True
    else:
        bpy.data.objects.remove(sun)

    def names_of(sun_name):
        return {ob.name for ob in emit.generated_lights(empty_scene)
                if ob.indirect_spotlight.sun is not None
                and ob.indirect_spotlight.sun.name == sun_name}

    _bake("Sun2")
    assert _lights_of(empty_scene, "Sun3") == sun3_lights
    everyone = {ob.name for ob in emit.generated_lights(empty_scene)}
    assert everyone - kept == names_of("Sun2") | names_of("Sun3") and kept <= everyone
    assert len(names_of("Sun2")) == sun2_count
    # A bake of every sun skips the dark one; its lights do not come back.
    report = _bake()
    assert sorted(figure["sun"] for figure in report.suns if "skipped" not in figure) == [
        "Sun2", "Sun3"]
    everyone = {ob.name for ob in emit.generated_lights(empty_scene)}
    assert everyone - kept == names_of("Sun2") | names_of("Sun3") and kept <= everyone
    assert len(names_of("Sun3")) == len(sun3_lights)


def test_a_bake_of_every_sun_replaces_the_lights_of_a_sun_that_left_the_view_layer(
        empty_scene):
    # Sun2 still shines, but its collection is excluded from the view layer: a bake of
    # every sun that renders does not bake it, and its old lights must not stay behind.
    _two_suns(empty_scene)
    _bake()
    assert _lights_of(empty_scene, "Sun2")
    moved = bpy.data.collections.new("Sky")
    empty_scene.collection.children.link(moved)
    sun2 = empty_scene.objects["Sun2"]
    moved.objects.link(sun2)
    empty_scene.collection.objects.unlink(sun2)
    bpy.context.view_layer.layer_collection.children["Sky"].exclude = True
    report = _bake()
    assert [figure["sun"] for figure in report.suns] == ["Sun"]
    assert not _lights_of(empty_scene, "Sun2")
    assert len(emit.generated_lights(empty_scene)) == report.lights
