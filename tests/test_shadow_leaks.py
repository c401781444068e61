"""Automatic shadows never let baked light into a closed room (issue #32), in real bpy.

A windowless shed, one cube mesh, stands on sunlit ground; the camera is inside it. No sun
light reaches the inside, so no bounce light may: the lights on the ground and the roof
outside must be shadowed wherever their light would pass through its walls. (An area light
whose rectangle reaches under the wall emits part of its light inside, shadow or not: there
Automatic must let in no more than On.) To the ray rule
alone a cube looks like a solid block (a ray enters one face and leaves through the next),
so only the light the lights would throw where the camera looks tells the rule they leak.
"""

from __future__ import annotations

import math
import os

import bpy
import numpy as np
import pytest

import builders
from indirect_spotlights.bake.blender import capture, exr, pipeline
from indirect_spotlights.bake.core.settings import BakeSettings


def _shed(scene) -> None:
    builders.plane(scene, "Ground", size=24.0, rgb=(0.6, 0.6, 0.6))
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0.0, 0.0, 1.5))
    shed = bpy.context.active_object
    shed.name = "Shed"
    shed.scale = (4.0, 4.0, 3.0)
    shed.data.materials.append(builders.diffuse_material("Shed", (0.7, 0.6, 0.5)))
    builders.sun(scene, direction=(0.3, 0.5, -0.8), strength=5.0)
    camera = builders.camera(scene, location=(0.0, -1.6, 1.4))
    camera.rotation_euler = (math.radians(90.0), 0.0, 0.0)  # along +y, at the north wall


def _inside_light(scene, tmp_path) -> float:
    """The mean light (W/m² / π) the generated lights alone throw on what the inside camera
    sees, direct light only (Cycles, 16 samples, 24 x 16 pixels)."""
    suns = [ob for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    for ob in suns:
        ob.hide_render = True
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 16
    scene.cycles.max_bounces = 0
    scene.cycles.device = "CPU"
    path = os.path.join(tmp_path, "inside.exr")
    capture.plain_exr_output(scene.render, (24, 16), path)  # 32-bit multilayer, any Blender
    layer = scene.view_layers[0]
    layer.use_pass_diffuse_direct = True
    bpy.ops.render.render(write_still=True)
    for ob in suns:
        ob.hide_render = False
    channels = exr.read_channels(path)
    return float(np.mean(exr.read_pass(channels, layer.name, "diffuse_direct", 3)))


def _leak(scene, tmp_path, light_model: str, shadows: str) -> float:
    pipeline.bake(bpy.context, BakeSettings(resolution=64, mode="adaptive",
                                            light_model=light_model, shadows=shadows))
    return _inside_light(scene, tmp_path)


@pytest.mark.parametrize("light_model", ["SPOT", "AREA"])
def test_automatic_shadows_let_no_more_light_into_a_closed_shed_than_on(
        empty_scene, tmp_path, light_model):
    _shed(empty_scene)
    without = _leak(empty_scene, tmp_path, light_model, "OFF")
    assert without > 1e-3  # the leak exists, and the render sees it
    shadowed = _leak(empty_scene, tmp_path, light_model, "ON")
    automatic = _leak(empty_scene, tmp_path, light_model, "AUTO")
    assert automatic <= max(1.1 * shadowed, 0.01 * without)
    if light_model == "SPOT":  # a spot is a point outside: shadowed, it lets nothing in
        assert automatic <= 0.01 * without
