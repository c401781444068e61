"""Nothing is lost: every failure path gives a clear message, leaves the scene as it was
(the previous bake's lights included) and removes its temporary files; one undo step
reverts a bake."""

from __future__ import annotations

import glob
import math
import os
import tempfile

import bpy
import pytest

import builders
from indirect_spotlights.bake.core import clustering
from indirect_spotlights.bake.blender import edits, emit, exr
from indirect_spotlights.bake.core.errors import BakeCancelled, BakeError
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake

SETTINGS = BakeSettings(mode="thesis", resolution=48)


def _snapshot(scene):
    """What a failed bake must leave as it was."""
    layer = bpy.context.view_layer
    render = scene.render

    def walk(layer_collection):
        yield (layer_collection.name, layer_collection.exclude, layer_collection.holdout,
               layer_collection.indirect_only)
        for child in layer_collection.children:
            yield from walk(child)

    return {
        "ids": {kind: sorted(block.name_full for block in getattr(bpy.data, kind))
                for kind in ("objects", "scenes", "cameras", "collections", "lights", "meshes",
                             "materials", "images", "worlds")},
        "generated": sorted((ob.name, ob.data.energy, tuple(ob.location), tuple(ob.data.color),
                             ob.indirect_spotlight.sun.name)
                            for ob in emit.generated_lights(scene)),
        "render": (render.engine, render.resolution_x, render.resolution_y,
                   render.resolution_percentage, render.filepath, render.film_transparent,
                   render.image_settings.file_format, render.filter_size, scene.cycles.samples,
                   scene.cycles.max_bounces, scene.frame_current,
                   scene.camera.name if scene.camera else None),
        "passes": (layer.use_pass_position, layer.use_pass_normal, layer.use_pass_z,
                   layer.use_pass_diffuse_color),
        "objects": sorted((ob.name, ob.hide_render, ob.visible_camera, ob.visible_shadow,
                           ob.is_holdout, tuple(ob.location), tuple(ob.rotation_quaternion))
                          for ob in scene.objects if not edits.is_generated(ob)),
        "layer collections": list(walk(layer.layer_collection)),
        "figures": (scene.indirect_spotlights.last_lights, scene.indirect_spotlights.last_texels),
        "temporary files": sorted(glob.glob(os.path.join(tempfile.gettempdir(),
                                                         "indirect_spotlights_*"))),
    }


@pytest.fixture
def baked(empty_scene):
    """A level with two suns, a user camera and render settings, an object hidden from the
    camera and a holdout collection, baked once."""
    scene = empty_scene
    builders.small_level(scene)
    builders.sun(scene, direction=(-0.4, 0.5, -0.77), strength=2.0, name="Evening")
    builders.point_light(scene, name="User Key", power=42.0)
    hidden = builders.plane(scene, "Hidden Pane", size=1.0, location=(0.0, -1.5, 2.0))
    hidden.visible_camera = False
    holdout = bpy.data.collections.new("Holdout")
    scene.collection.children.link(holdout)
    builders.plane(scene, "Held", size=1.0, location=(-2.0, -2.0, 0.3))
    scene.collection.objects.unlink(scene.objects["Held"])
    holdout.objects.link(bpy.data.objects["Held"])
    bpy.context.view_layer.layer_collection.children["Holdout"].holdout = True
    camera = bpy.data.objects.new("User Camera", bpy.data.cameras.new("User Camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = 321, 123
    scene.render.filepath = "//user_output_"
    scene.frame_current = 7
    scene.indirect_spotlights.resolution = SETTINGS.resolution
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    assert len(emit.generated_lights(scene)) > 10
    return scene


def _rotate_sun_up(scene):
    scene.objects["Sun"].rotation_quaternion = (0.0, 1.0, 0.0, 0.0)  # light travels up


def _dark_suns(scene):
    for name in ("Sun", "Evening"):
        scene.objects[name].data.energy = 0.0


def _nothing_renders(scene):
    for ob in scene.objects:
        if ob.type == "MESH":
            ob.hide_render = True


def _everything_black(scene):
    for material in bpy.data.materials:
        material.node_tree.nodes["Diffuse BSDF"].inputs["Color"].default_value = (0, 0, 0, 1)


def _second_capture_fails(monkeypatch):
    original, calls = exr.read_channels, []

    def read_channels(path):
        calls.append(path)
        if len(calls) == 2:
            raise exr.ExrError("simulated unreadable EXR of the second sun")
        return original(path)

    monkeypatch.setattr(exr, "read_channels", read_channels)


def _emit_fails_midway(monkeypatch):
    original, calls = emit.Vector, []

    def vector(*args):
        calls.append(1)
        if len(calls) == 7:  # the seventh light of the new bake
            raise BakeError("simulated failure while building the lights")
        return original(*args)

    monkeypatch.setattr(emit, "Vector", vector)


def _clustering_runs_out_of_memory(monkeypatch):
    def cluster_steps(*args, **kwargs):
        yield 0.0
        raise MemoryError

    monkeypatch.setattr(clustering, "cluster_steps", cluster_steps)


SCENE_FAILURES = {
    "sun below the horizon": (_rotate_sun_up, "below the horizon"),
    "every sun dark": (_dark_suns, "nothing is lit"),
    "no geometry renders": (_nothing_renders, "no geometry that renders"),
    "every surface black": (_everything_black, "nothing is lit"),
}
STEP_FAILURES = {
    "capture of the second sun fails": (_second_capture_fails, "second sun"),
    "emit fails midway": (_emit_fails_midway, "while building the lights"),
    "clustering runs out of memory": (_clustering_runs_out_of_memory, "not enough memory"),
}


@pytest.mark.parametrize("case", sorted(SCENE_FAILURES))
def test_bad_scene_fails_clearly_and_keeps_everything(baked, case):
    change, message = SCENE_FAILURES[case]
    change(baked)
    before = _snapshot(baked)
    with pytest.raises(RuntimeError, match=message):  # bpy.ops raises the operator's report
        bpy.ops.indirect_spotlights.bake()
    assert _snapshot(baked) == before


@pytest.mark.parametrize("case", sorted(STEP_FAILURES))
def test_failing_step_keeps_the_previous_bake(baked, case, monkeypatch):
    before = _snapshot(baked)
    inject, message = STEP_FAILURES[case]
    inject(monkeypatch)
    with pytest.raises(BakeError, match=message):
        bake(bpy.context, SETTINGS)
    assert _snapshot(baked) == before


def test_cancelling_while_the_second_sun_clusters_keeps_the_previous_bake(baked):
    before = _snapshot(baked)
    seen = []

    def progress(stage, fraction):
        seen.append((stage, fraction))
        if stage == "cluster" and fraction > 0.45:  # the second of two suns
            raise BakeCancelled("cancelled")

    with pytest.raises(BakeCancelled):
        bake(bpy.context, SETTINGS, progress)
    assert [stage for stage, _ in seen].count("capture") == 2  # it got to the second sun
    assert _snapshot(baked) == before


def test_a_rebake_that_succeeds_replaces_all_lights_at_once(baked):
    before = _snapshot(baked)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=32))
    after = _snapshot(baked)
    assert {name[0] for name in after["generated"]} == {f"Bounce.{i:05d}" for i in range(report.lights)}
    assert {key: value for key, value in after.items() if key not in ("generated", "ids")} == {
        key: value for key, value in before.items() if key not in ("generated", "ids")}


def test_one_undo_step_after_a_first_bake_restores_the_scene(empty_scene):
    builders.small_level(empty_scene)
    builders.plane(empty_scene, "Hidden Pane", size=1.0, location=(0.0, -1.5, 2.0))
    empty_scene.objects["Hidden Pane"].visible_camera = False
    empty_scene.objects["Box"].is_holdout = True
    bpy.ops.ed.undo_push(message="before the bake")  # headless undo starts on a first push
    before = _snapshot(bpy.context.scene)
    assert bpy.ops.indirect_spotlights.bake("EXEC_DEFAULT", True) == {"FINISHED"}
    assert len(emit.generated_lights(bpy.context.scene)) > 5
    bpy.ops.ed.undo()
    scene = bpy.context.scene
    assert _snapshot(scene) == before
    assert emit.generated_lights(scene) == []
    assert emit.COLLECTION_NAME not in bpy.data.collections


def test_sun_exactly_straight_up_message_names_the_elevation(baked):
    baked.objects["Sun"].rotation_quaternion = (0.0, 1.0, 0.0, 0.0)
    with pytest.raises(BakeError, match=r"elevation -90\.0°"):
        bake(bpy.context, SETTINGS)
    assert math.isclose(baked.objects["Sun"].rotation_quaternion[1], 1.0)


BOUNCES = BakeSettings(mode="thesis", resolution=32, max_bounces=2, bounce_threshold=0.0)


def test_a_bake_with_further_bounces_changes_nothing_but_the_generated_lights(baked):
    before = _snapshot(baked)
    report = bake(bpy.context, BOUNCES)
    after = _snapshot(baked)
    bounces = [d for d in report.decisions if d["effect"] == "bounce 2"]
    assert [d["decided"] for d in bounces] == ["simulated", "simulated"]  # two suns
    lines = [line for line in report.decision_lines() if line.startswith("bounce 2")]
    assert [line.endswith(f"; sun '{sun}')") for line, sun in
            zip(lines, ("Sun", "Evening"))] == [True, True]
    assert {ob.indirect_spotlight.bounce for ob in emit.generated_lights(baked)} == {1, 2}
    # No temporary scene, camera, lamp, collection or world is left behind.
    generated = {name for name, *_ in after["generated"]}
    for kind in before["ids"]:
        left = set(after["ids"][kind]) - (generated if kind in ("objects", "lights") else set())
        assert left == set(before["ids"][kind]) - {name for name, *_ in before["generated"]}
    assert {key: value for key, value in after.items() if key not in ("generated", "ids")} == {
        key: value for key, value in before.items() if key not in ("generated", "ids")}


def test_a_failing_bounce_render_keeps_the_previous_bake(baked, monkeypatch):
    from indirect_spotlights.bake.blender import bounce_capture
    before = _snapshot(baked)
    original, calls = bounce_capture.render_group_view, []

    def render_group_view(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise BakeError("simulated failure of a bounce's panoramic render")
        return original(*args, **kwargs)

    monkeypatch.setattr(bounce_capture, "render_group_view", render_group_view)
    with pytest.raises(BakeError, match="panoramic render"):
        bake(bpy.context, BOUNCES)
    assert _snapshot(baked) == before


def test_cancelling_while_a_bounce_renders_keeps_the_previous_bake(baked):
    before = _snapshot(baked)

    seen = []

    def progress(stage, fraction):
        seen.append(stage)
        if seen.count("bounce") == 2:  # after the first panoramic render
            raise BakeCancelled("cancelled")

    with pytest.raises(BakeCancelled):
        bake(bpy.context, BOUNCES, progress)
    assert seen.count("bounce") == 2
    assert _snapshot(baked) == before
