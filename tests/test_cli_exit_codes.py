"""The command line's exit code 2 where the input cannot be baked as given (the user must
change the scene or the options), not 1 (the bake failed): one error line, and no file
written."""

from __future__ import annotations

import os

import bpy
import pytest

import builders
from indirect_spotlights import cli


def _plane_only(scene):
    builders.plane(scene)


def _sun_below_the_horizon(scene):
    builders.plane(scene)
    builders.sun(scene, direction=(0.5, 0.0, 0.3))


def _sun_of_strength(strength):
    def build(scene):
        builders.small_level(scene)
        scene.objects["Sun"].data.energy = strength
    return build


def _with_camera(scene):
    builders.small_level(scene)
    builders.camera(scene)


_CASES = {
    # case: (scene, command, options after the input, exit code, words of the error line)
    "no sun": (_plane_only, "bake", [], 2, "no sun lamp"),
    "nothing lit": (_sun_of_strength(0.0), "bake", [], 2, "nothing is lit"),
    "sun below the horizon": (_sun_below_the_horizon, "bake", [], 2, "below the horizon"),
    "negative sun strength": (_sun_of_strength(-2.0), "bake", [], 2, "negative strength"),
    "--sun not found": (builders.small_level, "bake", ["--sun", "Moon"], 2, "not a sun lamp"),
    "evaluate without a camera": (builders.small_level, "evaluate", [], 2, "no camera"),
    "huge intensity": (builders.small_level, "bake", ["--intensity", "1e300"], 2,
                       "brighter than Blender can store"),
    "huge sun": (_sun_of_strength(1e38), "bake", [], 2, "brighter than Blender can store"),
    "direction over 2": (builders.small_level, "bake", ["--direction", "5"], 2,
                         "Direction (1 - cos) 5 is out of range"),
    "colour over 2": (builders.small_level, "bake", ["--color", "2.5"], 2,
                      "Color 2.5 is out of range"),
    # Issue #36: each of these was a traceback or a misleading line.
    "infinite sun": (_sun_of_strength(float("inf")), "bake", [], 2, "not finite"),
    "sun of no number": (_sun_of_strength(float("nan")), "bake", [], 2, "not finite"),
    "tiny distance": (builders.small_level, "bake", ["--distance", "1e-320"], 2,
                      "is out of range 1e-06 or more"),
    "huge budget": (builders.small_level, "bake", ["--budget", "100000000"], 2,
                    "Light Budget 100000000 is out of range 0..1000000"),
    "volume is the sun": (builders.small_level, "bake", ["--volume", "Sun"], 2,
                          "the bake volume 'Sun' is a lamp"),
    "volume is the camera": (_with_camera, "bake", ["--volume", "Camera"], 2,
                             "the bake volume 'Camera' is a camera"),
}
"""(test_cli.py's test_failed_save_leaves_neither_file has exit 1, a bake that failed.)"""


@pytest.mark.parametrize("case", list(_CASES))
def test_exit_code(addon, tmp_path, capsys, case):
    build, command, options, code, words = _CASES[case]
    bpy.ops.wm.read_homefile(use_empty=True)
    build(bpy.context.scene)
    level = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=level)
    capsys.readouterr()
    output = ["--output", str(tmp_path / "baked.blend")] if command == "bake" else []
    argv = [command, level, *output, "--json", str(tmp_path / "report.json"),
            "--resolution", "32", *options]
    if command == "evaluate":
        argv += ["--size", "8", "--samples", "1", "--no-eevee", "--texel-resolution", "0"]
    assert cli.run(argv, open_file=True) == code
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(errors) == 1 and words in errors[0], errors
    assert os.listdir(tmp_path) == ["level.blend"]


def test_a_report_that_is_not_valid_json_is_not_written(addon, tmp_path, capsys, monkeypatch):
    """A figure that is not finite (here the bake's estimate, made NaN) would be written as
    NaN, which is no JSON: the command fails (1) and writes neither file."""
    from indirect_spotlights.bake.blender import pipeline

    bake = pipeline.bake

    def bake_with_nan(*args, **kwargs):
        report = bake(*args, **kwargs)
        report.estimated_error = float("nan")
        return report

    monkeypatch.setattr(pipeline, "bake", bake_with_nan)
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.small_level(bpy.context.scene)
    level = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=level)
    capsys.readouterr()
    assert cli.run(["bake", level, "--output", str(tmp_path / "baked.blend"), "--json",
                    str(tmp_path / "report.json"), "--resolution", "32", "--quiet"],
                   open_file=True) == cli.EXIT_BAKE_FAILED
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(errors) == 1 and "not finite" in errors[0], errors
    assert os.listdir(tmp_path) == ["level.blend"]
