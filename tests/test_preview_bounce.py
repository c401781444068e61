"""Preview Baked Bounce (issue #37): one switch that makes a render show the baked bounce
lights instead of the renderer's own bounce, and puts the user's settings back."""

from __future__ import annotations

import math
import os

import bpy
import numpy as np

import builders
from indirect_spotlights.bake.blender import capture, exr


def _users_settings(scene) -> None:
    scene.cycles.diffuse_bounces = 7
    scene.eevee.use_raytracing = True
    scene.eevee.shadow_pool_size = "256"


def _as_the_user_had_them(scene) -> bool:
    return (scene.cycles.diffuse_bounces == 7 and scene.eevee.use_raytracing
            and scene.eevee.shadow_pool_size == "256")


def test_the_switch_turns_the_renderers_own_bounce_off_and_back(empty_scene):
    _users_settings(empty_scene)
    settings = empty_scene.indirect_spotlights
    settings.preview_bounce = True
    assert empty_scene.cycles.diffuse_bounces == 0
    assert not empty_scene.eevee.use_raytracing
    assert empty_scene.eevee.shadow_pool_size == "1024"  # a few hundred lights' shadows fit
    settings.preview_bounce = False
    assert _as_the_user_had_them(empty_scene) and settings.preview_saved == ""


def test_a_larger_shadow_pool_and_a_later_change_of_the_user_s_are_kept(empty_scene):
    _users_settings(empty_scene)
    largest = empty_scene.eevee.bl_rna.properties["shadow_pool_size"].enum_items[-1].identifier
    empty_scene.eevee.shadow_pool_size = largest
    settings = empty_scene.indirect_spotlights
    settings.preview_bounce = True
    assert empty_scene.eevee.shadow_pool_size == largest
    empty_scene.cycles.diffuse_bounces = 2  # changed by hand while previewing
    settings.preview_bounce = False
    assert empty_scene.cycles.diffuse_bounces == 2 and empty_scene.eevee.use_raytracing
    assert empty_scene.eevee.shadow_pool_size == largest


def test_a_file_saved_while_previewing_gets_the_user_s_settings_back(empty_scene, tmp_path):
    _users_settings(empty_scene)
    empty_scene.indirect_spotlights.preview_bounce = True
    path = str(tmp_path / "previewing.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    assert scene.indirect_spotlights.preview_bounce and scene.cycles.diffuse_bounces == 0
    scene.indirect_spotlights.preview_bounce = False
    assert _as_the_user_had_them(scene)


def _wall_light(scene, tmp_path) -> float:
    """The mean of a Cycles render (8 samples, 16 x 16) of the wall's shaded side, which
    only light bounced off the sunlit floor reaches (the file has no world)."""
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 8
    scene.cycles.device = "CPU"
    path = os.path.join(tmp_path, "wall.exr")
    capture.plain_exr_output(scene.render, (16, 16), path)
    bpy.ops.render.render(write_still=True)
    channels = exr.read_channels(path)
    return float(np.mean(exr.read_pass(channels, scene.view_layers[0].name, "combined", 4)[
        ..., :3]))


def test_a_render_with_the_switch_on_has_no_bounce_of_the_renderer_s_own(empty_scene,
                                                                          tmp_path):
    builders.plane(empty_scene, "Floor", size=12.0, rgb=(0.8, 0.8, 0.8))
    wall = builders.plane(empty_scene, "Wall", size=4.0, rgb=(0.8, 0.8, 0.8),
                          location=(0.0, 0.0, 2.0))
    wall.rotation_euler = (math.radians(90.0), 0.0, 0.0)  # faces -y and +y
    builders.sun(empty_scene, direction=(0.0, 0.6, -0.8), strength=3.0)  # lights its -y side
    # Close to its shaded +y side, seeing nothing else (a 50 mm lens: 1.4 m across at 2 m).
    camera = builders.camera(empty_scene, location=(0.0, 2.0, 2.0))
    camera.rotation_euler = (math.radians(90.0), 0.0, math.radians(180.0))  # along -y
    bounce = _wall_light(empty_scene, tmp_path)
    empty_scene.indirect_spotlights.preview_bounce = True
    previewed = _wall_light(empty_scene, tmp_path)
    assert bounce > 1e-3 and previewed < 0.02 * bounce
