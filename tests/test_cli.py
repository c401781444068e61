"""The headless command: the registered Blender command's function and `python -m`."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights import cli
from indirect_spotlights.demo import cornell_box

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture
def cornell_file(addon, tmp_path):
    cornell_box.build()
    path = str(tmp_path / "cornell.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def _python_m(*args, cwd):
    return subprocess.run([sys.executable, "-m", "indirect_spotlights", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def _check_report(path, output):
    with open(path, encoding="utf-8") as stream:
        report = json.load(stream)
    assert report["lights"] >= 10 and report["texels"] > 10000
    assert len(report["flux_texels_w"]) == 3 and len(report["flux_lights_w"]) == 3
    np.testing.assert_allclose(report["flux_lights_w"], report["flux_texels_w"], rtol=1e-6)
    assert set(report["seconds"]) == {"capture", "cluster", "emit", "estimate", "total"}
    # The scene's defaults: adaptive spots at 256.
    assert report["settings"]["resolution"] == 256 and report["settings"]["mode"] == "adaptive"
    assert report["blender_version"] == bpy.app.version_string
    assert report["output"] == output
    return report


def test_registered_command_bakes_the_open_file(cornell_file, tmp_path, addon):
    """`blender -b cornell.blend -c indirect_spotlights bake ...` calls execute_cli(argv)."""
    assert addon._cli_handle is not None
    output, report = str(tmp_path / "baked.blend"), str(tmp_path / "report.json")
    assert cli.execute_cli(["bake", "--output", output, "--json", report]) == 0
    _check_report(report, output)
    bpy.ops.wm.open_mainfile(filepath=output)
    generated = [ob for ob in bpy.context.scene.objects if ob.indirect_spotlight.generated]
    assert len(generated) >= 10


def test_python_m_bakes_a_file(cornell_file, tmp_path):
    output, report = str(tmp_path / "baked.blend"), str(tmp_path / "report.json")
    result = _python_m("bake", cornell_file, "--output", output, "--json", report,
                       "--resolution", "128", "--engine", "cycles", "--mode", "thesis",
                       cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert os.path.isfile(output)
    with open(report, encoding="utf-8") as stream:
        assert json.load(stream)["settings"]["resolution"] == 128
    assert "Traceback" not in result.stderr


def _assert_one_line_error(result, code, words, output):
    assert result.returncode == code, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1 and words in errors[0], result.stderr
    assert not os.path.exists(output)


def test_bad_input_gives_one_line_and_no_output(cornell_file, tmp_path):
    output = str(tmp_path / "never.blend")
    cases = [
        (("bake", str(tmp_path / "missing.blend"), "--output", output), 2, "no such file"),
        (("bake", cornell_file, "--output", output, "--resolution", "many"), 2, "invalid int"),
        (("bake", cornell_file, "--output", output, "--engine", "luxcore"), 2, "invalid choice"),
        (("bake", cornell_file, "--output", output, "--resolution", "0"), 2, "out of range"),
        (("bake", cornell_file), 2, "--output"),
        (("bake", cornell_file, "--output", output, "--sun", "Camera"), 2, "not a sun"),
    ]
    for args, code, words in cases:
        _assert_one_line_error(_python_m(*args, cwd=tmp_path), code, words, output)


def test_unreadable_file_and_scene_without_sun(addon, tmp_path):
    garbage = tmp_path / "garbage.blend"
    garbage.write_bytes(b"this is not a blend file")
    output = str(tmp_path / "never.blend")
    _assert_one_line_error(_python_m("bake", str(garbage), "--output", output, cwd=tmp_path),
                           2, "cannot open", output)
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.plane(bpy.context.scene)
    sunless = str(tmp_path / "sunless.blend")
    bpy.ops.wm.save_as_mainfile(filepath=sunless)
    _assert_one_line_error(_python_m("bake", sunless, "--output", output, cwd=tmp_path),
                           2, "no sun lamp", output)


def test_unwritable_output_paths(cornell_file, tmp_path):
    """Output under a missing folder, or under a path that is a file: refused before baking.
    (A read-only folder cannot be tested as root, which CI runs as.)"""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    for output, json_path in ((str(tmp_path / "missing" / "baked.blend"), None),
                              (str(blocker / "baked.blend"), None),
                              (str(tmp_path / "ok.blend"), str(blocker / "report.json"))):
        args = ["bake", "--output", output] + (["--json", json_path] if json_path else [])
        assert cli.execute_cli(args) == 2
        assert not os.path.exists(output)


def test_progress_lines_and_quiet(cornell_file, tmp_path, capsys):
    output = str(tmp_path / "baked.blend")
    assert cli.execute_cli(["bake", "--output", output, "--resolution", "64"]) == 0
    lines = capsys.readouterr().err.splitlines()
    stages = [line.split()[1] for line in lines if line.startswith("indirect_spotlights: ")]
    assert {"capture", "cluster", "emit"} <= set(stages)
    assert lines[-1].startswith("indirect_spotlights: Baked")
    assert cli.execute_cli(["bake", "--output", output, "--resolution", "64", "--quiet",
                            "--budget", "5", "--shadows", "off", "--intensity", "2"]) == 0
    assert capsys.readouterr().err == ""
    bpy.ops.wm.open_mainfile(filepath=output)
    lights = [ob for ob in bpy.context.scene.objects if ob.indirect_spotlight.generated]
    assert len(lights) == 5 and not any(ob.data.use_shadow for ob in lights)
    assert bpy.context.scene.indirect_spotlights.bounce_intensity == 2.0


def _one_error_line(capsys, words):
    lines = [line for line in capsys.readouterr().err.splitlines() if "error" in line.lower()]
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in lines[0], lines


def test_in_place_needs_a_saved_file(addon, capsys):
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.small_level(bpy.context.scene)
    assert cli.execute_cli(["bake", "--in-place"]) == 2
    _one_error_line(capsys, "--in-place needs a saved .blend file")


def test_report_path_that_is_a_folder(cornell_file, tmp_path, capsys):
    output = str(tmp_path / "baked.blend")
    assert cli.execute_cli(["bake", "--output", output, "--json", str(tmp_path)]) == 2
    _one_error_line(capsys, "it is a folder")
    assert not os.path.exists(output)


def test_failed_save_leaves_neither_file(cornell_file, tmp_path, capsys):
    """The output name is one byte too long for the file system (the folder is fine): the
    bake runs, the save fails, and the report written before it is removed again."""
    output, report = str(tmp_path / ("x" * 250 + ".blend")), str(tmp_path / "report.json")
    args = ["bake", "--output", output, "--json", report, "--resolution", "32"]
    assert cli.execute_cli(args) == 1
    _one_error_line(capsys, "cannot save")
    assert sorted(os.listdir(tmp_path)) == ["cornell.blend"]


def test_sun_below_the_horizon_fails_in_one_line(addon, tmp_path, capsys):
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.plane(bpy.context.scene)
    builders.sun(bpy.context.scene, direction=(0.5, 0.0, 0.3))
    output = str(tmp_path / "never.blend")
    assert cli.execute_cli(["bake", "--output", output]) == 2
    _one_error_line(capsys, "below the horizon")
    assert not os.path.exists(output)


# Every panel setting that maps to a bake setting, each away from its default. The floats are
# exact in float32 (the properties' precision), so the report's values compare exactly.
_STORED = {"engine": "EEVEE", "resolution": 48, "mode": "thesis", "light_model": "AREA",
           "error_target": 0.25, "distance_m": 0.75, "direction": 0.25, "color": 0.125,
           "depth_m": 0.0625, "bounce_intensity": 1.5, "light_budget": 6, "shadows": "OFF",
           "max_bounces": 2, "bounce_threshold": 0.375, "drop_outside": True,
           "diffuse_only": False}
_STORED_SUN = "Low Sun"  # the stored Sun setting: the second of the level's two suns
_STORED_VOLUME = "Bake Volume"  # the stored Bake Volume: an empty around the whole level
_LIMITS = ("distance_m", "direction", "color", "depth_m")


def _level_with_stored_settings(tmp_path, **changes) -> str:
    """builders.small_level with a second sun, the settings _STORED (and `changes`) stored in
    its scene, saved; the file's path."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    builders.small_level(scene)
    low_sun = builders.sun(scene, direction=(-0.3, 0.2, -0.9), name=_STORED_SUN)
    stored = scene.indirect_spotlights
    stored.preset = "CUSTOM"  # else a preset would own the resolution and the limits
    stored.sun = low_sun
    volume = bpy.data.objects.new(_STORED_VOLUME, None)
    volume.empty_display_type = "CUBE"
    volume.scale = (4.0, 4.0, 4.0)
    scene.collection.objects.link(volume)
    stored.volume = volume
    for name, value in (_STORED | changes).items():
        setattr(stored, name, value)
    path = str(tmp_path / "stored.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)  # the CLI reads the file, not this session
    return path


def _expected_settings(stored: dict, sun: str) -> dict:
    """BakeSettings.as_dict() of a bake with these panel settings."""
    expected = {name: value for name, value in stored.items() if name not in _LIMITS}
    expected["limits"] = {name: stored[name] for name in _LIMITS}
    return expected | {"sun_name": sun, "volume_name": _STORED_VOLUME}


def _bake_report(path, tmp_path, *options) -> dict:
    output, report = str(tmp_path / "baked.blend"), str(tmp_path / "report.json")
    assert cli.run(["bake", path, "--output", output, "--json", report, "--quiet", *options],
                   open_file=True) == 0
    with open(report, encoding="utf-8") as stream:
        return json.load(stream)


def test_bake_without_options_uses_every_stored_setting(addon, tmp_path):
    """No options: the bake is the one the panel's button would make, setting by setting."""
    from indirect_spotlights.bake.core.settings import BakeSettings

    expected = _expected_settings(_STORED, _STORED_SUN)
    defaults = BakeSettings().as_dict()
    del defaults["fixed_effects"]  # Live's and the benchmarks' only: no panel setting
    assert set(defaults) == set(expected)  # every bake setting is stored here
    assert all(expected[name] != defaults[name] for name in expected)  # none at its default
    report = _bake_report(_level_with_stored_settings(tmp_path), tmp_path)
    assert {name: report["settings"][name] for name in expected} == expected
    assert [sun["sun"] for sun in report["suns"]] == [_STORED_SUN]
    assert 0 < report["lights"] <= _STORED["light_budget"]


def test_an_option_overrides_its_setting_and_leaves_the_others_stored(addon, tmp_path):
    """Options given (--no-drop-outside turns a stored Drop Outside off) win; the rest is the
    scene's."""
    options = {"--resolution": ("32", "resolution", 32), "--shadows": ("on", "shadows", "ON"),
               "--light-model": ("spot", "light_model", "SPOT"),
               "--distance": ("1.5", "distance_m", 1.5), "--sun": ("Sun", None, "Sun")}
    argv = [word for option, (value, _, _) in options.items() for word in (option, value)]
    report = _bake_report(_level_with_stored_settings(tmp_path), tmp_path,
                          "--no-drop-outside", *argv)
    given = {name: value for _, name, value in options.values() if name}
    expected = _expected_settings(_STORED | given | {"drop_outside": False}, "Sun")
    assert {name: report["settings"][name] for name in expected} == expected
    assert [sun["sun"] for sun in report["suns"]] == ["Sun"]


def test_an_empty_sun_option_bakes_every_sun(addon, tmp_path):
    """`--sun ''` is given too: every sun, the stored Sun setting set aside, the rest stored."""
    quick = {"engine": "CYCLES", "resolution": 32, "max_bounces": 1}
    report = _bake_report(_level_with_stored_settings(tmp_path, **quick), tmp_path, "--sun", "")
    expected = _expected_settings(_STORED | quick, "")
    assert {name: report["settings"][name] for name in expected} == expected
    assert sorted(sun["sun"] for sun in report["suns"]) == [_STORED_SUN, "Sun"]


def test_fixed_is_not_an_option(addon, tmp_path, capsys):
    """--fixed (an ablation switch; benchmarks use BakeSettings.fixed_effects) is gone:
    refused before anything is baked."""
    path = _level_with_stored_settings(tmp_path, engine="CYCLES", resolution=32, mode="thesis")
    output = str(tmp_path / "never.blend")
    assert cli.run(["bake", path, "--output", output, "--fixed", "colour"],
                   open_file=True) == cli.EXIT_USAGE
    _one_error_line(capsys, "unrecognized arguments: --fixed colour")
    assert not os.path.exists(output)


def test_lights_for_chooses_the_light_model_and_takes_no_second_choice(addon, tmp_path,
                                                                        capsys):
    """--lights-for game|render is the panel's Lights For (the stored one here: area)."""
    path = _level_with_stored_settings(tmp_path, engine="CYCLES", resolution=32)
    report = _bake_report(path, tmp_path, "--lights-for", "game")
    assert report["settings"]["light_model"] == "SPOT"
    lights = [ob for ob in bpy.data.objects if ob.type == "LIGHT" and ob.data.type == "SPOT"]
    assert len(lights) >= report["lights"] > 0
    output = str(tmp_path / "never.blend")
    assert cli.run(["bake", path, "--output", output, "--lights-for", "render",
                    "--light-model", "spot"], open_file=True) == cli.EXIT_USAGE
    _one_error_line(capsys, "not allowed with argument")
    assert not os.path.exists(output)
