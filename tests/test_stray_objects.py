"""Real levels carry strays: a forgotten cube far away, one vertex at 1e30 after a bad
import, an object at inf. The bake frames the level, not them, and says what it left out;
a bake volume frames what the artist asks for (bake/core/framing.py)."""

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.blender.pipeline import bake
from indirect_spotlights.bake.core.errors import BakeInputError
from indirect_spotlights.bake.core.settings import BakeSettings


def _framing(report):
    return [d for d in report.decisions if d["effect"] == "framing"]


def _stray_cube(scene, location, size=0.01):
    """A 1 cm cube (a forgotten helper), or of another size (m)."""
    bpy.ops.mesh.primitive_cube_add(size=size, location=location)
    cube = bpy.context.object
    cube.name = "Cube.003"
    return cube


@pytest.fixture(scope="module")
def clean_bakes(addon):
    """The small level baked without strays, at RSM 256 and 64."""
    found = {}
    for resolution in (256, 64):
        bpy.ops.wm.read_homefile(use_empty=True)
        builders.small_level(bpy.context.scene)
        found[resolution] = bake(bpy.context, BakeSettings(mode="thesis", resolution=resolution))
    return found


def _same_bake(report, clean):
    assert abs(report.lights - clean.lights) <= 0.05 * clean.lights
    np.testing.assert_allclose(report.flux_lights_w, clean.flux_lights_w, rtol=0.01)
    assert report.texels == pytest.approx(clean.texels, rel=0.05)


@pytest.mark.parametrize("resolution", [256, 64])
@pytest.mark.parametrize("distance_m", [100.0, 2000.0])
def test_a_tiny_cube_far_away_leaves_the_bake_as_it_was(empty_scene, clean_bakes, resolution,
                                                         distance_m, recwarn):
    builders.small_level(empty_scene)
    _stray_cube(empty_scene, (distance_m, 0.0, 0.0))
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=resolution))
    _same_bake(report, clean_bakes[resolution])
    (framing,) = _framing(report)
    assert framing["figures"]["left_out"] == ["Cube.003"]
    assert "'Cube.003' lies far outside the level" in framing["why"]
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_a_30_cm_cube_100_m_away_is_a_stray_too(empty_scene, clean_bakes):
    # Issue #36: 1% of the level's surface, it counted as the level's core and the bake kept
    # 474 texels of 256² (10 lights), saying nothing.
    builders.small_level(empty_scene)
    _stray_cube(empty_scene, (100.0, 0.0, 0.15), size=0.3)
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=256))
    _same_bake(report, clean_bakes[256])
    assert _framing(report)[0]["figures"]["left_out"] == ["Cube.003"]


def test_a_frame_too_wide_for_its_texels_is_a_warning_even_when_quiet(empty_scene, tmp_path,
                                                                       capsys):
    # A large backdrop far off is no stray (a fifth of the surface): the frame takes it in,
    # and the command says so loudly, naming it, with --quiet too.
    from indirect_spotlights import cli

    builders.small_level(empty_scene)
    backdrop = builders.plane(empty_scene, "Backdrop", size=12.0, location=(400.0, 0.0, 0.0))
    assert backdrop.name == "Backdrop"
    path = str(tmp_path / "wide.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    capsys.readouterr()
    assert cli.run(["bake", path, "--output", str(tmp_path / "out.blend"), "--quiet",
                    "--resolution", "64"], open_file=True) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "'Backdrop' stretches the frame" in warnings[0], warnings


@pytest.mark.parametrize("broken", ["vertex at 1e30", "object at inf"])
def test_broken_geometry_is_left_out_by_name(empty_scene, clean_bakes, broken):
    builders.small_level(empty_scene)
    if broken == "vertex at 1e30":
        mesh = bpy.data.meshes.new("Imported")
        mesh.from_pydata([(0, 0, 0), (1e30, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
        ob = bpy.data.objects.new("Imported", mesh)
        empty_scene.collection.objects.link(ob)
    else:
        ob = _stray_cube(empty_scene, (0.0, 0.0, 0.0))
        ob.name = "Imported"
        ob.location = (float("inf"), 0.0, 0.0)
    bpy.context.view_layer.update()
    report = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    _same_bake(report, clean_bakes[64])
    (framing,) = _framing(report)
    assert "'Imported' has broken bounds" in framing["why"]


def _volume(scene, location, size):
    volume = bpy.data.objects.new("Bake Volume", None)
    volume.empty_display_type = "CUBE"
    volume.location = location
    volume.scale = size
    scene.collection.objects.link(volume)
    return volume


def test_a_bake_volume_frames_its_part_and_outside_still_shadows(empty_scene):
    # A 20 m floor; the volume holds 5 m by 10 m of its west (x from -10 to -5). East of the volume a
    # 3 m-tall wall across the floor at x = -4 faces the sun, which comes in from the east at
    # 45 degrees: the wall is outside the volume, but its shadow falls inside it.
    builders.plane(empty_scene, "Floor", size=20.0, rgb=(0.6, 0.6, 0.6))
    wall = builders.plane(empty_scene, "Wall", size=3.0, location=(-4.0, 0.0, 1.5))
    wall.rotation_euler = (0.0, np.radians(90.0), 0.0)
    wall.scale = (1.0, 20.0 / 3.0, 1.0)
    builders.sun(empty_scene, direction=(-1.0, 0.0, -1.0))
    _volume(empty_scene, (-7.5, 0.0, 1.0), (2.5, 5.0, 1.5))
    bpy.context.view_layer.update()
    whole = bake(bpy.context, BakeSettings(mode="thesis", resolution=64))
    settings = BakeSettings(mode="thesis", resolution=64, volume_name="Bake Volume")
    report = bake(bpy.context, settings)
    (framing,) = _framing(report)
    assert framing["decided"] == "bake volume 'Bake Volume'"
    assert "'Wall' lies outside the volume" in framing["why"]
    xs = np.array([ob.matrix_world.translation.x for ob in emit.generated_lights(empty_scene)])
    assert xs.max() < -5.0 + 0.5  # every light comes from inside the volume
    # The wall's shadow reaches from x = -4 to -7 (3 m tall, the sun at 45 degrees): the
    # volume's lit floor is x from -10 to -7, 3 m of its 5 m, over its 10 m.
    texel_m = report.suns[0]["texel_size_m"]
    lit_area_m2 = report.texels * texel_m ** 2 / np.cos(np.radians(45.0))
    assert lit_area_m2 == pytest.approx(3.0 * 10.0, rel=0.1)
    # The volume's part of the level, seen finer than in the bake of the whole level.
    assert texel_m < 0.6 * whole.suns[0]["texel_size_m"]


def test_a_volume_that_renders_or_is_missing_is_refused(empty_scene):
    builders.small_level(empty_scene)
    slab = builders.plane(empty_scene, "Slab", size=2.0)
    with pytest.raises(BakeInputError, match="'Slab' renders"):
        bake(bpy.context, BakeSettings(mode="thesis", resolution=32, volume_name="Slab"))
    with pytest.raises(BakeInputError, match="no object named 'Nowhere'"):
        bake(bpy.context, BakeSettings(mode="thesis", resolution=32, volume_name="Nowhere"))
    slab.hide_render = True
    with pytest.raises(BakeInputError, match="has no size"):  # a plane has no height
        bake(bpy.context, BakeSettings(mode="thesis", resolution=32, volume_name="Slab"))


def test_the_panel_stores_the_volume(empty_scene):
    builders.small_level(empty_scene)
    volume = _volume(empty_scene, (0.0, 0.0, 1.0), (3.0, 3.0, 1.0))
    empty_scene.indirect_spotlights.volume = volume
    assert empty_scene.indirect_spotlights.to_bake_settings().volume_name == "Bake Volume"


def test_the_command_line_frames_a_volume_and_refuses_a_missing_one(empty_scene, tmp_path,
                                                                     capsys):
    from indirect_spotlights import cli

    builders.small_level(empty_scene)
    _volume(empty_scene, (0.0, 0.0, 1.0), (1.5, 1.5, 1.5))
    level = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=level)
    report_path = tmp_path / "report.json"
    assert cli.run(["bake", level, "--output", str(tmp_path / "out.blend"), "--resolution",
                    "32", "--volume", "Bake Volume", "--json", str(report_path), "--quiet"],
                   open_file=True) == cli.EXIT_OK
    import json

    report = json.loads(report_path.read_text())
    assert report["settings"]["volume_name"] == "Bake Volume"
    assert any(d["decided"] == "bake volume 'Bake Volume'" for d in report["decisions"])
    capsys.readouterr()
    assert cli.run(["bake", level, "--output", str(tmp_path / "other.blend"), "--volume",
                    "Nowhere"], open_file=True) == cli.EXIT_USAGE
    assert "no object named 'Nowhere'" in capsys.readouterr().err
    assert not (tmp_path / "other.blend").exists()
