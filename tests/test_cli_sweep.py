"""The bake command's --sun-sweep: one bake per step of the sun, one report row per step."""

from __future__ import annotations

import dataclasses
import json
import math
import os

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights import cli
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.blender.pipeline import bake


def _level_file(tmp_path, animate: bool = False) -> str:
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.small_level(bpy.context.scene)
    if animate:  # the sun turns 40 degrees about the vertical from frame 1 to frame 11
        sun = bpy.data.objects["Sun"]
        sun.rotation_mode = "XYZ"
        sun.rotation_euler = (0.6, 0.0, 0.0)
        sun.keyframe_insert("rotation_euler", frame=1)
        sun.rotation_euler = (0.6, 0.0, math.radians(40.0))
        sun.keyframe_insert("rotation_euler", frame=11)
    path = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def _sweep(tmp_path, level: str, *values: str) -> dict:
    output, report = str(tmp_path / "baked.blend"), str(tmp_path / "report.json")
    assert cli.run(["bake", level, "--output", output, "--json", report, "--resolution", "32",
                    "--sun-sweep", *values], open_file=True) == 0
    with open(report, encoding="utf-8") as stream:
        return json.load(stream)


def _sun_direction() -> np.ndarray:
    return -np.array(bpy.data.objects["Sun"].matrix_world.col[2][:3])


def test_a_sweep_of_angles_reports_each_step_and_saves_the_last(addon, tmp_path, capsys):
    level = _level_file(tmp_path)
    start = _sun_direction()
    # The first step is the sun as the file has it: a plain bake of it (to float32, in
    # which Blender holds the sun's rotation that the step sets again).
    stored = bpy.context.scene.indirect_spotlights.to_bake_settings()
    plain = bake(bpy.context, dataclasses.replace(stored, resolution=32))
    report = _sweep(tmp_path, level, "0", "30", "3")
    rows = report["sweep"]
    assert [row["step"] for row in rows] == [1, 2, 3]
    assert [row["angle_deg"] for row in rows] == [0.0, 15.0, 30.0]
    assert rows[0]["lights"] == plain.lights
    np.testing.assert_allclose(rows[0]["flux_lights_w"], plain.flux_lights_w, rtol=1e-6)
    assert all(row["lights"] > 0 and row["seconds"] > 0 for row in rows)
    assert not np.allclose(rows[0]["flux_lights_w"], rows[2]["flux_lights_w"])
    assert report["lights"] == rows[-1]["lights"]
    printed = [line for line in capsys.readouterr().err.splitlines() if "step " in line]
    assert len(printed) == 3 and "step 3/3 (turned 30°)" in printed[-1]
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "baked.blend"))
    turned = _sun_direction()
    assert turned[2] == pytest.approx(start[2])  # the heading turned, not the height
    heading = math.degrees(math.atan2(turned[1], turned[0]) - math.atan2(start[1], start[0]))
    assert heading == pytest.approx(30.0, abs=1e-4)
    assert len(emit.generated_lights(bpy.context.scene)) == report["lights_in_file"]


def test_an_animated_sun_is_swept_by_frames(addon, tmp_path):
    level = _level_file(tmp_path, animate=True)
    rows = _sweep(tmp_path, level, "1", "11", "2")["sweep"]
    assert [row["frame"] for row in rows] == [1.0, 11.0]
    assert not np.allclose(rows[0]["flux_lights_w"], rows[1]["flux_lights_w"])
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "baked.blend"))
    assert bpy.context.scene.frame_current == 11


@pytest.mark.parametrize("values, extra, words", [
    (("0", "30", "0"), [], "STEPS must be a whole number"),
    (("0", "30", "2.5"), [], "STEPS must be a whole number"),
    (("0", "inf", "3"), [], "must be finite"),
    (("0", "10", "inf"), [], "STEPS must be a whole number"),  # a traceback before
    (("0", "10", "nan"), [], "STEPS must be a whole number"),
    (("0", "30", "3"), ["--sun", "Nope"], "no sun lamp named 'Nope'"),
    (("0", "30", "3"), ["second sun"], "the scene has 2; name one with --sun"),
])
def test_a_bad_sweep_fails_with_exit_code_2_and_writes_nothing(addon, tmp_path, capsys,
                                                                values, extra, words):
    bpy.ops.wm.read_homefile(use_empty=True)
    builders.small_level(bpy.context.scene)
    if extra == ["second sun"]:
        builders.sun(bpy.context.scene, direction=(-0.3, 0.4, -0.8), name="Sun2")
        extra = []
    level = str(tmp_path / "level.blend")
    bpy.ops.wm.save_as_mainfile(filepath=level)
    capsys.readouterr()
    argv = ["bake", level, "--output", str(tmp_path / "baked.blend"), "--json",
            str(tmp_path / "report.json"), "--resolution", "32", "--sun-sweep", *values, *extra]
    assert cli.run(argv, open_file=True) == cli.EXIT_USAGE
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(errors) == 1 and words in errors[0], errors
    assert os.listdir(tmp_path) == ["level.blend"]
