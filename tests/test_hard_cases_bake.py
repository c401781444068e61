"""Hard cases of a whole bake (real bpy, Cycles at small resolutions): far from the origin,
millimetre and kilometre scale, odd suns, textured albedo, thin walls, files and scenes. Each
bake is checked for finite lights, conserved flux and a sensible light count."""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from mathutils import Vector

import builders
from indirect_spotlights.bake.blender import capture, emit, pipeline
from indirect_spotlights.bake.core import matching, prepare, solve
from indirect_spotlights.bake.core.clustering import drain
from indirect_spotlights.bake.core.matching import limits_for_level
from indirect_spotlights.bake.core.errors import BakeError
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake
from indirect_spotlights.demo import cornell_box


def _lights(scene):
    """Generated lights as plain data: location, aim (where it shines), energy, colour, the
    flux tag and the sun's name."""
    rows = []
    for ob in emit.generated_lights(scene):
        aim = ob.rotation_quaternion @ Vector((0.0, 0.0, -1.0))  # matrix_world waits for an update
        rows.append({"location": np.array(ob.location), "aim": np.array(aim),
                     "energy": ob.data.energy, "color": np.array(ob.data.color),
                     "flux": np.array(ob.indirect_spotlight.flux_w),
                     "sun": ob.indirect_spotlight.sun.name, "shadow": ob.data.use_shadow})
    return rows


def _assert_sound(report, scene, max_lights):
    lights = _lights(scene)
    assert report.lights == len(lights)
    assert 1 <= len(lights) <= max_lights
    for light in lights:
        for key in ("location", "color", "flux", "aim"):
            assert np.all(np.isfinite(light[key])), key
        assert np.isfinite(light["energy"]) and light["energy"] > 0.0
    np.testing.assert_allclose(report.flux_lights_w, report.flux_texels_w, rtol=1e-6)
    assert min(report.flux_texels_w) > 0.0
    return lights


# --- position and scale ---------------------------------------------------------------------------

def _small_level_lights(shift):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    builders.small_level(scene, shift)
    bpy.context.view_layer.update()
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=128))
    return report, _assert_sound(report, scene, 200)


def _float64_lights(shift):
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.small_level(bpy.context.scene, shift)
    bpy.context.view_layer.update()
    view_layer, depsgraph = bpy.context.view_layer, bpy.context.evaluated_depsgraph_get()
    rsm = capture.capture(bpy.context.scene, view_layer,
                          capture.lit_geometry_corners(view_layer, depsgraph),
                          capture.find_suns(view_layer, depsgraph)[0], 128)
    settings = BakeSettings(mode="thesis", resolution=128)
    limits = limits_for_level(settings.limits, rsm.texel_size_m, rsm.level_size_m)
    return drain(solve.clustered_steps(rsm, settings, limits), None).shifted(rsm.origin_m)


FLOAT32_HALF_STEP_AT_20_KM = 2.0 ** -10  # 0.98 mm: how exactly Blender stores a location there


def test_a_level_20_km_away_bakes_the_lights_of_the_level_at_the_origin_shifted(addon):
    """Tolerances: the lights' own float64 positions agree to 1e-9 m (the level is rendered
    near the origin by an exact offset); the Blender light objects, whose locations are
    float32, agree to half a float32 step at 20 km (0.98 mm)."""
    shift = np.array([20000.0, -20000.0, 256.0])
    near_report, near = _small_level_lights((0.0, 0.0, 0.0))
    far_report, far = _small_level_lights(shift)
    assert len(near) == len(far) > 10
    for a, b in zip(near, far):
        np.testing.assert_allclose(b["location"] - shift, a["location"], rtol=0,
                                   atol=FLOAT32_HALF_STEP_AT_20_KM)
        assert b["energy"] == pytest.approx(a["energy"], rel=1e-6)
        np.testing.assert_allclose(b["color"], a["color"], rtol=1e-6)
        np.testing.assert_allclose(b["aim"], a["aim"], atol=1e-6)
        assert b["shadow"] == a["shadow"]
    assert any(a["shadow"] for a in near)  # the blocks shadow each other
    np.testing.assert_allclose(far_report.flux_texels_w, near_report.flux_texels_w, rtol=1e-9)

    # The float64 lights, before they become Blender objects.
    far_lights = _float64_lights(shift)
    near_lights = _float64_lights((0.0, 0.0, 0.0))
    np.testing.assert_array_equal(far_lights.labels, near_lights.labels)
    np.testing.assert_allclose(far_lights.positions_m - shift, near_lights.positions_m, rtol=0,
                               atol=1e-9)


FLOAT32_STEP_AT_40_KM = 2.0 ** -8  # 3.9 mm between float32 numbers from 32 to 64 km


@pytest.mark.parametrize("light_model", ["SPOT", "AREA"])
def test_an_adaptive_bake_40_km_away_gives_the_lights_of_the_level_at_the_origin(
        addon, light_model):
    """The level at 40 km is the level at the origin, shifted (builders.small_level). Before,
    rays there started 4 float32 steps of world coordinates (16 mm) off their surfaces, and
    a texel whose position came back from the render origin with its last bit rounded took
    another sampling key: landing receivers moved and the splits with them (the issue's room
    40 km out: 347 lights against 310). Issue #35's goal: count within 2%, power within 1e-3,
    positions within a few float32 steps; measured the same lights to half a step."""
    shift = np.array([40000.0, -40000.0, 256.0])
    baked = []
    for offset in (np.zeros(3), shift):
        bpy.ops.wm.read_homefile(use_empty=True)
        scene = bpy.context.scene
        builders.small_level(scene, offset)
        bpy.context.view_layer.update()
        report = bake(bpy.context, BakeSettings(resolution=128, mode="adaptive",
                                                light_model=light_model))
        baked.append((report, _assert_sound(report, scene, 400)))
    (near_report, near), (far_report, far) = baked
    assert abs(len(far) - len(near)) <= 0.02 * len(near)
    far_m = np.array([light["location"] for light in far]) - shift
    for light in near:
        distance = np.linalg.norm(far_m - light["location"], axis=1)
        match = far[int(np.argmin(distance))]
        assert distance.min() <= 2 * FLOAT32_STEP_AT_40_KM
        assert match["energy"] == pytest.approx(light["energy"], rel=1e-3)
        np.testing.assert_allclose(match["aim"], light["aim"], atol=1e-3)
    assert far_report.estimated_error == pytest.approx(near_report.estimated_error, abs=1e-3)


def _scaled_cornell(scale):
    scene = cornell_box.build()
    for ob in scene.objects:
        if ob.type == "MESH":
            ob.scale = (scale,) * 3
            ob.location = tuple(scale * np.array(ob.location))
    bpy.context.view_layer.update()
    return scene


@pytest.mark.parametrize("scales, expected_distance", [
    ((2.0 ** -10, 2.0 ** -7), "half the level"),  # a 2.5 mm and a 2 cm Cornell box
    ((2.0 ** 7, 2.0 ** 10), "eight texels"),  # 330 m and 2.6 km
], ids=["millimetre", "kilometre"])
def test_millimetre_and_kilometre_scenes_bake_like_each_other(addon, scales, expected_distance):
    """Outside the metre range the limits follow the level (matching.limits_for_level): the
    same box at two such scales bakes the same number of lights, a sensible one."""
    counts = []
    for scale in scales:
        scene = _scaled_cornell(scale)
        report = bake(bpy.context, BakeSettings(mode="thesis", resolution=128))
        _assert_sound(report, scene, 400)
        figures = report.suns[0]
        level_m = 128 * figures["texel_size_m"]
        expected = {"half the level": 0.5 * level_m,
                    "eight texels": 8.0 * figures["texel_size_m"]}[expected_distance]
        assert figures["limits"]["distance_m"] == pytest.approx(expected)
        assert figures["limits"]["depth_m"] == pytest.approx(0.1 * expected)
        counts.append(report.lights)
    assert counts[0] == counts[1] >= 8


def test_kilometre_scene_with_fixed_metre_limits_would_bake_a_light_per_texel(addon, monkeypatch):
    """What the scaled limits prevent: the thesis's 1 m in a 2.6 km box at 64 texels."""
    _scaled_cornell(2.0 ** 10)
    monkeypatch.setattr(prepare, "limits_for_level", lambda limits, texel, level: limits)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    assert report.lights == report.texels


# --- the sun --------------------------------------------------------------------------------------

def _sun_at_elevation(scene, elevation_deg, azimuth_deg=0.0, **kwargs):
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return builders.sun(scene, direction=(math.cos(e) * math.cos(a), math.cos(e) * math.sin(a),
                                          -math.sin(e)), **kwargs)


def test_sun_one_degree_above_the_horizon(empty_scene):
    """A grazing sun: the floor gets sin(1°) of it, the wall facing it nearly all."""
    builders.plane(empty_scene, "Floor", size=8.0, rgb=(0.5, 0.5, 0.5))
    wall = builders.plane(empty_scene, "Wall", size=2.0, location=(4.5, 0.0, 1.0),
                          rgb=(0.5, 0.5, 0.5))
    wall.rotation_euler = (0.0, math.radians(-90.0), 0.0)  # faces -x, towards the sun
    _sun_at_elevation(empty_scene, 1.0, strength=2.0)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=256))
    lights = _assert_sound(report, empty_scene, 300)
    expected_w = 0.5 * 2.0 * (64.0 * math.sin(math.radians(1.0)) + 4.0 * math.cos(math.radians(1.0)))
    np.testing.assert_allclose(report.flux_texels_w, expected_w, rtol=0.05)
    aims = np.array([light["aim"] for light in lights])
    assert np.all((np.abs(aims[:, 2] - 1.0) < 1e-6) | (np.abs(aims[:, 0] + 1.0) < 1e-6))


@pytest.mark.parametrize("rotation_deg", [(0.0, 0.0, 0.0), (0.0, 0.0, 90.0), (180.0, 180.0, 37.0)])
def test_sun_straight_down_has_no_up_vector_degeneracy(empty_scene, rotation_deg):
    """Straight down, however the lamp is spun about the vertical (the camera takes the lamp's
    own axes, so there is no up vector to be parallel to the light)."""
    builders.plane(empty_scene, "Floor", size=4.0, rgb=(0.5, 0.25, 0.1))
    sun = builders.sun(empty_scene, strength=3.0)
    sun.rotation_mode = "XYZ"
    sun.rotation_euler = [math.radians(a) for a in rotation_deg]
    sun.scale = (2.0, 0.5, 3.0)  # scale is not rotation
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    lights = _assert_sound(report, empty_scene, 50)
    # Spun about the vertical, the square's edges cross texels: 1% of its area.
    np.testing.assert_allclose(report.flux_texels_w, np.array([0.5, 0.25, 0.1]) * 3.0 * 16.0,
                               rtol=1e-2)
    np.testing.assert_allclose([light["aim"] for light in lights], [[0.0, 0.0, 1.0]] * len(lights),
                               atol=1e-6)


def test_spinning_the_sun_about_its_axis_keeps_every_texel(empty_scene):
    """Spinning a sun lamp about its own axis changes nothing it lights, so it must not change
    the bake either: the camera turns to frame the level edge-on, not the lamp's spin (spun
    37°, a camera that followed the lamp would spread the square over a frame 1.4 x wider,
    half the texels)."""
    builders.plane(empty_scene, "Floor", size=4.0, rgb=(0.5, 0.5, 0.5))
    sun = builders.sun(empty_scene, strength=3.0)
    sun.rotation_mode = "XYZ"
    counts = []
    for spin_deg in (0.0, 37.0):
        sun.rotation_euler = (0.0, 0.0, math.radians(spin_deg))
        report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
        counts.append(report.texels)
        texel_m = report.suns[0]["texel_size_m"]
        assert texel_m == pytest.approx(4.0 / 62, rel=1e-3)
    assert counts[0] == 62 * 62
    assert counts[1] == pytest.approx(counts[0], rel=0.01)


def _baking_fails(match):
    with pytest.raises(BakeError, match=match):
        bake(bpy.context, BakeSettings(mode="thesis", resolution=32))


def test_sun_below_the_horizon_is_a_clear_error(empty_scene):
    builders.plane(empty_scene)
    sun = _sun_at_elevation(empty_scene, -12.0)
    _baking_fails(r"sun 'Sun' is below the horizon \(elevation -12\.0°\)")
    sun.scale = (1.0, 1.0, -1.0)  # mirrored: Blender's light now travels down again
    assert bake(bpy.context, BakeSettings(mode="thesis", resolution=32)).lights >= 1


def test_sun_scaled_to_nothing_is_a_clear_error(empty_scene):
    builders.plane(empty_scene)
    builders.sun(empty_scene).scale = (1.0, 1.0, 0.0)
    _baking_fails("has no direction")


def test_zero_strength_or_black_sun_lights_nothing(empty_scene):
    builders.plane(empty_scene)
    sun = builders.sun(empty_scene, strength=0.0)
    _baking_fails(r"nothing is lit: sun 'Sun' has zero strength")
    sun.data.energy, sun.data.color = 3.0, (0.0, 0.0, 0.0)
    _baking_fails("nothing is lit")
    sun.data.color, sun.data.energy = (1.0, 1.0, 1.0), -1.0
    _baking_fails("negative strength")
    assert emit.generated_lights(empty_scene) == []


def test_coloured_sun_colours_the_bounce(empty_scene):
    builders.plane(empty_scene, size=4.0, rgb=(0.5, 0.5, 0.5))
    builders.sun(empty_scene, strength=2.0, color=(1.0, 0.5, 0.25))
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    lights = _assert_sound(report, empty_scene, 50)
    np.testing.assert_allclose(report.flux_texels_w, np.array([1.0, 0.5, 0.25]) * 0.5 * 2.0 * 16.0,
                               rtol=1e-3)
    np.testing.assert_allclose([light["color"] for light in lights],
                               [[1.0, 0.5, 0.25]] * len(lights), rtol=1e-5)


def test_several_suns_give_lights_per_sun_with_flux_conserved_per_sun(empty_scene):
    builders.small_level(empty_scene)  # its sun is "Sun"
    _sun_at_elevation(empty_scene, 40.0, 120.0, strength=2.0, color=(1.0, 0.7, 0.4), name="Evening")
    _sun_at_elevation(empty_scene, 60.0, 200.0, strength=0.0, name="Off")
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    lights = _assert_sound(report, empty_scene, 300)
    figures = {sun["sun"]: sun for sun in report.suns}
    assert figures["Off"]["skipped"] == "dark" and figures["Off"]["lights"] == 0
    for name in ("Sun", "Evening"):
        mine = [light for light in lights if light["sun"] == name]
        assert len(mine) == figures[name]["lights"] > 5
        np.testing.assert_allclose(np.sum([light["flux"] for light in mine], axis=0),
                                   figures[name]["flux_texels_w"], rtol=1e-6)
        emitted = np.sum([light["color"] * light["energy"] / 4.0 for light in mine], axis=0)
        np.testing.assert_allclose(emitted, figures[name]["flux_texels_w"], rtol=1e-6)
    assert {light["sun"] for light in lights} == {"Sun", "Evening"}


# --- thin double-sided walls ----------------------------------------------------------------------

@pytest.mark.parametrize("thickness_m", [0.0, 0.01], ids=["single plane", "1 cm slab"])
def test_thin_wall_lit_on_both_sides_keeps_its_sides_apart(empty_scene, thickness_m):
    """Two suns, one on each side of a thin wall: every light faces its own sun's side and
    sits on it; no light mixes the sides."""
    if thickness_m:
        mesh = bpy.data.meshes.new("Slab")
        h, t = 1.5, thickness_m / 2
        mesh.from_pydata([(x, y, z) for x in (-t, t) for y in (-h, h) for z in (0.0, 2 * h)], [],
                         [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
                          (1, 5, 7, 3)])
        mesh.materials.append(builders.diffuse_material("Grey", (0.5, 0.5, 0.5)))
        empty_scene.collection.objects.link(bpy.data.objects.new("Slab", mesh))
    else:
        wall = builders.plane(empty_scene, "Wall", size=3.0, location=(0.0, 0.0, 1.5),
                              rgb=(0.5, 0.5, 0.5))
        wall.rotation_euler = (0.0, math.radians(90.0), 0.0)
    builders.sun(empty_scene, direction=(-1.0, 0.2, -0.3), name="East")  # lights the +x side
    builders.sun(empty_scene, direction=(1.0, -0.1, -0.4), name="West")  # lights the -x side
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    lights = _assert_sound(report, empty_scene, 100)
    # The slab's top and ends are lit too; its two big faces are what must stay apart.
    faces = [light for light in lights if abs(light["aim"][0]) > 0.5]
    for light in faces:
        side = 1.0 if light["sun"] == "East" else -1.0
        np.testing.assert_allclose(light["aim"], [side, 0.0, 0.0], atol=1e-6)
        assert light["location"][0] * side > thickness_m / 2
    for name in ("East", "West"):
        assert sum(light["sun"] == name for light in faces) >= 4


# --- textured albedo ------------------------------------------------------------------------------

def _textured_floor(scene, texture):
    floor = builders.plane(scene, size=8.0, rgb=(0.6, 0.5, 0.4))
    if texture:
        tree = floor.active_material.node_tree
        node = tree.nodes.new("ShaderNodeTexNoise" if texture == "noise" else "ShaderNodeTexChecker")
        node.inputs["Scale"].default_value = 20.0
        if texture == "checker":
            node.inputs["Color1"].default_value = (0.8, 0.2, 0.1, 1.0)
            node.inputs["Color2"].default_value = (0.7, 0.7, 0.7, 1.0)
        tree.links.new(node.outputs["Color"], tree.nodes["Diffuse BSDF"].inputs["Color"])
    builders.sun(scene, direction=(0.3, 0.2, -1.0))


def _light_count(texture):
    bpy.ops.wm.read_homefile(use_empty=True)
    _textured_floor(bpy.context.scene, texture)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=128))
    _assert_sound(report, bpy.context.scene, 2000)
    return report.lights


def test_textured_albedo_does_not_explode_the_light_count(addon, monkeypatch):
    """Measured at 128 texels: plain 46 lights; noise 47 (358 with the thesis's colour test on
    raw texels); a red and grey checker 84, twice plain: distinct colours stay apart."""
    plain = _light_count(None)
    assert _light_count("noise") <= 1.5 * plain
    assert _light_count("checker") <= 2.5 * plain
    monkeypatch.setattr(solve, "TEXTURE_SMOOTHING_FRACTION", 0.0)
    assert _light_count("noise") > 5 * plain


# --- passes and sizes -----------------------------------------------------------------------------

def test_a_single_lit_texel(empty_scene):
    """Blender's smallest render, 4 x 4 texels of 0.9 m: one centre falls on the white
    square, one on the black one. One light with the one texel's flux."""
    builders.plane(empty_scene, "White", size=0.6, location=(0.6, 0.6, 0.0), rgb=(0.5, 0.25, 0.1))
    builders.plane(empty_scene, "Black", size=0.6, location=(-0.6, -0.6, 0.0), rgb=(0.0, 0.0, 0.0))
    builders.sun(empty_scene, strength=3.0)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=4))
    lights = _assert_sound(report, empty_scene, 1)
    assert report.texels == 1
    np.testing.assert_allclose(lights[0]["flux"], np.array([0.5, 0.25, 0.1]) * 3.0 * 0.81,
                               rtol=1e-5)
    with pytest.raises(BakeError, match="out of range 4..8192"):
        bake(bpy.context, BakeSettings(mode="thesis", resolution=3))


def test_identical_coplanar_texels_far_away(empty_scene):
    """A uniform 1 m square 20 km away: the distance limit is held to half the square, so a
    handful of lights, all on it."""
    builders.plane(empty_scene, size=1.0, location=(20000.0, 20000.0, 5.0), rgb=(0.3, 0.3, 0.3))
    builders.sun(empty_scene)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    lights = _assert_sound(report, empty_scene, 8)
    assert len(lights) >= 2
    for light in lights:
        assert abs(light["location"][0] - 20000.0) < 0.5 and abs(light["location"][1] - 20000.0) < 0.5


# --- files and scenes -----------------------------------------------------------------------------

def test_unsaved_file_without_a_camera_bakes(empty_scene):
    assert bpy.data.filepath == "" and empty_scene.camera is None
    builders.small_level(empty_scene)
    cameras = len(bpy.data.cameras)
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    assert len(emit.generated_lights(empty_scene)) > 5
    assert empty_scene.camera is None and len(bpy.data.cameras) == cameras
    assert bpy.data.filepath == ""


def test_limits_used_are_shown_after_a_bake(empty_scene):
    builders.plane(empty_scene, size=2000.0)
    builders.sun(empty_scene)
    empty_scene.indirect_spotlights.resolution = 32
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    settings = empty_scene.indirect_spotlights
    texel_m = 2000.0 / 30  # one texel of margin each side
    assert settings.last_distance_m == pytest.approx(matching.MIN_DISTANCE_TEXELS * texel_m,
                                                     rel=1e-3)
    assert settings.last_depth_m == pytest.approx(0.1 * settings.last_distance_m, rel=1e-6)
    assert any("Limits scaled to the level: distance 533 m" in text for text in _panel_labels())


class _RecordingLayout:
    """Stands in for a UI layout: every call returns itself; labels are kept."""

    def __init__(self):
        self.labels = []

    def label(self, text="", **_):
        self.labels.append(text)
        return self

    def __getattr__(self, name):  # column, row, box, prop, operator...
        return lambda *args, **kwargs: self


def _panel_labels():
    """The labels of the panel's top and its Matching sub-panel (where the limits are)."""
    from indirect_spotlights.ui.panel import (VIEW3D_PT_indirect_spotlights,
                                              VIEW3D_PT_indirect_spotlights_matching)

    layout = _RecordingLayout()

    class Panel:
        pass

    panel = Panel()
    panel.layout = layout
    for drawn in (VIEW3D_PT_indirect_spotlights, VIEW3D_PT_indirect_spotlights_matching):
        drawn.draw(panel, bpy.context)
    return layout.labels


# --- geometry that does not render ----------------------------------------------------------------


def _helper_level(with_helper):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    builders.plane(scene, "Floor", size=8.0, rgb=(0.7, 0.7, 0.7))
    wall = builders.plane(scene, "Wall", size=4.0, location=(0.0, 4.0, 2.0), rgb=(0.7, 0.7, 0.7))
    wall.rotation_euler = (math.radians(90.0), 0.0, 0.0)
    builders.sun(scene, direction=(0.3, 0.2, -1.0))
    if with_helper:
        # A collision mesh the artist keeps in the viewport, hidden for render.
        helper = builders.plane(scene, "Collision", size=3.0, location=(1.0, 1.0, 0.05))
        helper.hide_render = True
    bpy.context.view_layer.update()
    report = bake(bpy.context, BakeSettings(resolution=64, mode="adaptive", light_model="AREA"))
    (cut,) = [d for d in report.decisions if d["effect"] == "covered area"]
    return report, cut["figures"], _assert_sound(report, scene, 82)


def test_a_helper_hidden_for_render_does_not_catch_the_bounce_light(addon):
    """The ray casts see the viewport; a surface that does not render must not stop them.
    Before, the helper took the estimated error from 6 % to 57 % and cut 12 lights' covered
    cells instead of 6."""
    plain_report, plain_cut, plain = _helper_level(False)
    helper_report, helper_cut, helped = _helper_level(True)
    assert helper_report.lights == plain_report.lights
    assert helper_report.estimated_error == pytest.approx(plain_report.estimated_error,
                                                          abs=1e-9)
    assert helper_cut == plain_cut
    for a, b in zip(plain, helped):
        np.testing.assert_allclose(a["location"], b["location"], atol=1e-6)


@pytest.mark.parametrize("max_triangles", [None, 0], ids=["tree", "scene.ray_cast"])
def test_rays_stop_at_instanced_geometry_and_pass_what_does_not_render(empty_scene,
                                                                       max_triangles):
    """An instanced collection's objects live in an excluded collection and still render;
    an object or a collection hidden for render does not. The same through scene.ray_cast,
    which a level too big for one tree of triangles gets."""
    from indirect_spotlights.bake.blender import surfaces

    asset = bpy.data.collections.new("Asset")
    empty_scene.collection.children.link(asset)
    plane = builders.plane(empty_scene, "Asset plane", size=2.0)
    empty_scene.collection.objects.unlink(plane)
    asset.objects.link(plane)
    bpy.context.view_layer.layer_collection.children["Asset"].exclude = True
    instance = bpy.data.objects.new("Asset instance", None)
    instance.instance_type = "COLLECTION"
    instance.instance_collection = asset
    instance.location = (10.0, 0.0, 0.0)
    empty_scene.collection.objects.link(instance)
    hidden = builders.plane(empty_scene, "Hidden", size=2.0, location=(20.0, 0.0, 0.0))
    hidden.hide_render = True
    blockers = bpy.data.collections.new("Blockers")
    blockers.hide_render = True
    empty_scene.collection.children.link(blockers)
    blocker = builders.plane(empty_scene, "Blocker", size=2.0, location=(30.0, 0.0, 0.0))
    empty_scene.collection.objects.unlink(blocker)
    blockers.objects.link(blocker)
    builders.plane(empty_scene, "Floor", size=50.0, location=(15.0, 0.0, -1.0))
    bpy.context.view_layer.update()
    origins = np.array([[10.0, 0.0, 5.0], [20.0, 0.0, 5.0], [30.0, 0.0, 5.0]])
    down = np.tile([0.0, 0.0, -1.0], (3, 1))
    level = surfaces.RenderedSurfaces(bpy.context.view_layer,
                                      bpy.context.evaluated_depsgraph_get(), np.zeros(3),
                                      max_triangles)
    hit, locations, _ = level.cast(origins, down, 20.0)
    assert level.tree == (max_triangles is None)
    assert hit.all()
    np.testing.assert_allclose(locations[:, 2], [0.0, -1.0, -1.0], atol=1e-5)

