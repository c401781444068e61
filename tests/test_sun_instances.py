"""Suns that collection instances bring in, from this file or linked from another, are found
and baked as the render lights the level: at the instance's transform."""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from mathutils import Matrix, Vector

import builders
from indirect_spotlights.bake.blender import capture, emit
from indirect_spotlights.bake.blender.pipeline import bake
from indirect_spotlights.bake.core.errors import BakeInputError
from indirect_spotlights.bake.core.settings import BakeSettings

STRENGTH = 3.0
FLOOR_RGB = (0.5, 0.25, 0.1)  # builders.plane's
FLOOR_M = 4.0


def _kit(with_floor=True, name="LevelKit") -> bpy.types.Collection:
    """A collection, in no scene, holding a sun shining straight down (and a floor)."""
    kit = bpy.data.collections.new(name)
    holder = bpy.data.scenes.new("holder")
    members = [builders.sun(holder, direction=(0.0, 0.0, -1.0), strength=STRENGTH)]
    if with_floor:
        members.append(builders.plane(holder, "Floor", size=FLOOR_M))
    for ob in members:
        kit.objects.link(ob)
    bpy.data.scenes.remove(holder)
    return kit


def _instance(scene, collection, name="Kit", tilt_deg=0.0) -> bpy.types.Object:
    """An empty instancing `collection`, turned about X by tilt_deg."""
    empty = bpy.data.objects.new(name, None)
    empty.instance_type = "COLLECTION"
    empty.instance_collection = collection
    empty.rotation_euler = (math.radians(tilt_deg), 0.0, 0.0)
    scene.collection.objects.link(empty)
    bpy.context.view_layer.update()
    return empty


def _suns(sun_name=""):
    return capture.find_suns(bpy.context.view_layer, bpy.context.evaluated_depsgraph_get(),
                             sun_name)


def _tilted_down(tilt_deg):
    return np.array(Matrix.Rotation(math.radians(tilt_deg), 3, "X") @ Vector((0, 0, -1)))


def test_a_level_that_comes_as_a_collection_instance_bakes(empty_scene):
    # Before, the sun inside the instance was not found: "the scene has no sun lamp that
    # renders", though the level renders lit.
    kit = _kit()
    _instance(empty_scene, kit, tilt_deg=20.0)
    (sun,) = _suns()
    assert (sun.name, sun.label, sun.key) == ("Sun", "Sun (instance 'Kit')", ("Sun", None))
    np.testing.assert_allclose(sun.direction, _tilted_down(20.0), atol=1e-6)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=32))
    lights = emit.generated_lights(empty_scene)
    assert report.lights == len(lights) > 0
    assert {ob.indirect_spotlight.sun for ob in lights} == {kit.objects["Sun"]}
    # The floor turned with its sun: it is lit head-on, E x albedo x area.
    np.testing.assert_allclose(report.flux_texels_w,
                               STRENGTH * np.array(FLOOR_RGB) * FLOOR_M ** 2, rtol=0.03)


@pytest.mark.parametrize("tilt_deg", [0.0, 50.0])
def test_the_capture_sees_the_light_come_from_the_instances_direction(empty_scene, tilt_deg):
    # The floor is the scene's own and flat; only the sun comes in, turned by its instance:
    # the sun's view sees the floor at that slant, so the floor's texels carry
    # E x albedo x area x cos(tilt).
    builders.plane(empty_scene, "Floor", size=FLOOR_M)
    _instance(empty_scene, _kit(with_floor=False), tilt_deg=tilt_deg)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=48))
    expected = STRENGTH * np.array(FLOOR_RGB) * FLOOR_M ** 2 * math.cos(math.radians(tilt_deg))
    np.testing.assert_allclose(report.flux_texels_w, expected, rtol=0.03)


def test_a_level_linked_from_another_file_bakes_and_rebakes(empty_scene, tmp_path):
    _kit()
    library = str(tmp_path / "kit.blend")
    bpy.data.libraries.write(library, {bpy.data.collections["LevelKit"]})
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    with bpy.data.libraries.load(library, link=True) as (source, target):
        target.collections = ["LevelKit"]
    (kit,) = target.collections
    assert kit.library is not None
    _instance(scene, kit, tilt_deg=30.0)
    (sun,) = _suns()
    assert sun.key == ("Sun", kit.library.filepath)
    np.testing.assert_allclose(sun.direction, _tilted_down(30.0), atol=1e-6)
    bake(bpy.context, BakeSettings(mode="thesis", resolution=32))
    lights = emit.generated_lights(scene)
    assert lights and all(ob.indirect_spotlight.sun.library == kit.library for ob in lights)
    # A re-bake finds the linked sun's records: a kept light's texels are not baked again.
    total = np.sum([ob.indirect_spotlight.flux_w for ob in lights], axis=0)
    lights[0].indirect_spotlight.keep = True
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=32))
    assert report.suns[0]["texels_owned_by_kept_lights"] > 0
    np.testing.assert_allclose(
        np.sum([ob.indirect_spotlight.flux_w for ob in emit.generated_lights(scene)], axis=0),
        total, rtol=1e-6)


def test_a_named_instanced_sun_bakes_alone(empty_scene):
    builders.small_level(empty_scene)  # its own sun, "Sun"
    kit = _kit(with_floor=False, name="Sky")
    kit.objects["Sun.001"].name = "Instanced sun"
    first, second = _instance(empty_scene, kit, "Sky A"), _instance(empty_scene, kit, "Sky B")
    second.rotation_euler = (math.radians(40.0), 0.0, 0.0)
    bpy.context.view_layer.update()
    assert sorted(sun.called for sun in _suns()) == [
        "Instanced sun (instance 'Sky A')", "Instanced sun (instance 'Sky B')", "Sun"]
    # By the lamp's name: every instance of it; by an instance's label: that one.
    assert len(_suns("Instanced sun")) == 2
    (picked,) = _suns("Instanced sun (instance 'Sky B')")
    np.testing.assert_allclose(picked.direction, _tilted_down(40.0), atol=1e-6)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=32,
                                            sun_name="Instanced sun (instance 'Sky B')"))
    assert [figure["sun"] for figure in report.suns] == ["Instanced sun"]
    assert {ob.indirect_spotlight.sun.name for ob in emit.generated_lights(empty_scene)} == {
        "Instanced sun"}
    with pytest.raises(BakeInputError, match="is not a sun lamp"):
        _suns("Sky A")


def test_an_instanced_sun_renders_as_its_instancer_does(empty_scene):
    builders.plane(empty_scene, "Floor", size=FLOOR_M)
    empty = _instance(empty_scene, _kit(with_floor=False), tilt_deg=30.0)
    empty.hide_viewport = True  # hidden in viewports (no depsgraph instance), still renders
    bpy.context.view_layer.update()
    (sun,) = _suns()
    np.testing.assert_allclose(sun.direction, _tilted_down(30.0), atol=1e-6)
    empty.hide_render = True
    bpy.context.view_layer.update()
    with pytest.raises(BakeInputError, match="no sun lamp that renders"):
        _suns()
    empty.hide_render = False
    empty.instance_collection.objects["Sun"].hide_render = True
    empty.hide_viewport = False
    bpy.context.view_layer.update()
    with pytest.raises(BakeInputError, match="no sun lamp that renders"):
        _suns()


def _walls_kit(with_sun: bool) -> bpy.types.Collection:
    """A floor with a wall (and its sun, straight down, with_sun), in no scene."""
    kit = bpy.data.collections.new("WallKit")
    holder = bpy.data.scenes.new("holder")
    members = [builders.plane(holder, "Floor", size=FLOOR_M)]
    wall = builders.plane(holder, "Wall", size=2.0, location=(1.0, 0.0, 1.0))
    wall.rotation_euler = (0.0, math.radians(-90.0), 0.0)
    members.append(wall)
    if with_sun:
        members.append(builders.sun(holder, direction=(0.3, 0.0, -1.0), strength=STRENGTH))
    for ob in members:
        kit.objects.link(ob)
    bpy.data.scenes.remove(holder)
    return kit


def test_an_instanced_sun_does_not_light_the_further_bounce_renders(empty_scene):
    # The bounce renders see only the bounce lights: before, the instanced sun lit them
    # too, and the second bounce carried about 5.5 times the light it should.
    settings = BakeSettings(mode="thesis", resolution=32, max_bounces=2, bounce_threshold=0.0)
    _instance(empty_scene, _walls_kit(with_sun=False))
    builders.sun(empty_scene, direction=(0.3, 0.0, -1.0), strength=STRENGTH)
    bpy.context.view_layer.update()
    plain = bake(bpy.context, settings)
    bpy.ops.wm.read_homefile(use_empty=True)
    _instance(bpy.context.scene, _walls_kit(with_sun=True))
    instanced = bake(bpy.context, settings)
    second = [sun["bounces"][0]["reflected_w"] for sun in (plain.suns[0], instanced.suns[0])]
    assert second[0] > 0.0
    assert second[1] == pytest.approx(second[0], rel=0.15)
