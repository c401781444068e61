"""The error from the camera's view (bake/core/seen_error.py) in real bpy, inside a closed
shed on sunlit ground (test_shadow_leaks.py's): no sun light gets in, so the truth where the
camera looks is dark, and the figure must judge the lights as they render there. Lights with
their shadows leave the shed dark; without them they shine through its walls, in the render
as in the figure."""

from __future__ import annotations

import bpy

from indirect_spotlights.bake.blender import pipeline
from indirect_spotlights.bake.core.settings import BakeSettings
from test_shadow_leaks import _inside_light, _shed


def _figure(shadows: str) -> float:
    report = pipeline.bake(bpy.context, BakeSettings(resolution=64, shadows=shadows))
    assert report.camera == "Camera"
    return report.camera_error


def test_light_through_the_walls_of_a_closed_shed_counts_as_error_as_it_renders(
        empty_scene, tmp_path):
    _shed(empty_scene)
    unshadowed = _figure("OFF")
    assert _inside_light(empty_scene, tmp_path) > 1e-3  # the render sees the leak
    assert unshadowed > 1.0  # and so does the figure: all of that light is error
    automatic = _figure("AUTO")
    assert _inside_light(empty_scene, tmp_path) < 1e-4
    assert automatic < 0.01  # shadowed, the spots leave the shed dark, as the truth is
    report = pipeline.bake(bpy.context, BakeSettings(resolution=64, shadows="AUTO"))
    assert report.camera_range[1] < 0.01 and "error from camera 'Camera'" in report.summary()
