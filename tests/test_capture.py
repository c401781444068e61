"""Capture through real Blender: positions, normals and flux of a plane whose answer is known."""

from __future__ import annotations

import glob
import math
import os
import tempfile

import bpy
import numpy as np
import pytest
from mathutils import Quaternion

import builders
from indirect_spotlights.bake.blender import capture, exr, render_scene
from indirect_spotlights.bake.core.errors import BakeError

ALBEDO = np.array([0.5, 0.25, 0.1])
SUN_COLOR = np.array([1.0, 0.8, 0.6])
STRENGTH = 3.0


def _capture(scene, engine="CYCLES", resolution=128):
    view_layer = bpy.context.view_layer
    depsgraph = bpy.context.evaluated_depsgraph_get()
    suns = capture.find_suns(view_layer, depsgraph)
    corners = capture.lit_geometry_corners(view_layer, depsgraph)
    return capture.capture(scene, view_layer, corners, suns[0], resolution, engine)


def _tilted_sun_scene(scene, location=(0.0, 0.0, 0.0), flip=False, tilt_deg=30.0):
    builders.plane(scene, size=4.0, location=location, rgb=ALBEDO, flip=flip)
    tilt = math.radians(tilt_deg)
    direction = (math.sin(tilt), 0.0, -math.cos(tilt))
    builders.sun(scene, direction=direction, strength=STRENGTH, color=SUN_COLOR)
    return np.array(direction)


@pytest.mark.parametrize("flip", [False, True], ids=["front", "flipped-normal"])
def test_cycles_capture_of_a_plane(empty_scene, flip):
    direction = _tilted_sun_scene(empty_scene, flip=flip)
    rsm = _capture(empty_scene, resolution=128)

    assert rsm.texel_count > 5000
    assert np.all(np.abs(rsm.positions_m[:, 2]) < 1e-5)
    assert np.all(np.abs(rsm.positions_m[:, :2]) <= 2.0 + 1e-5)
    # Back faces are turned to face the sun.
    np.testing.assert_allclose(rsm.normals, np.tile([0.0, 0.0, 1.0], (rsm.texel_count, 1)),
                               atol=1e-5)
    footprint = rsm.texel_size_m ** 2
    np.testing.assert_allclose(rsm.flux_w, np.tile(ALBEDO * STRENGTH * SUN_COLOR * footprint,
                                                   (rsm.texel_count, 1)), rtol=1e-5)
    # The texels tile the plane's shadow: 16 m² x cos(30°) perpendicular to the sun.
    expected_w = ALBEDO * STRENGTH * SUN_COLOR * 16.0 * math.cos(math.radians(30.0))
    np.testing.assert_allclose(rsm.total_flux_w, expected_w, rtol=0.02)
    np.testing.assert_allclose(rsm.surface_area_m2, footprint / math.cos(math.radians(30.0)),
                               rtol=1e-4)
    np.testing.assert_allclose(rsm.sun_direction, direction, atol=1e-6)


def test_eevee_positions_come_from_depth_far_from_origin(empty_scene):
    """EEVEE's Position pass is half float; positions rebuilt from depth, rendered near the
    origin and shifted back, stay exact at 1 km (10 µm; 0.03 mm rendered in place)."""
    _tilted_sun_scene(empty_scene, location=(1000.0, -700.0, 50.0))
    rsm = _capture(empty_scene, engine="EEVEE", resolution=32)
    assert rsm.texel_count > 300
    np.testing.assert_allclose(rsm.positions_m[:, 2], 50.0, atol=1e-5)
    assert np.all(np.abs(rsm.positions_m[:, 0] - 1000.0) <= 2.0 + 0.1)
    assert np.all(np.abs(rsm.positions_m[:, 1] + 700.0) <= 2.0 + 0.1)
    np.testing.assert_allclose(rsm.normals[:, 2], 1.0, atol=1e-2)
    expected_w = ALBEDO * STRENGTH * SUN_COLOR * 16.0 * math.cos(math.radians(30.0))
    np.testing.assert_allclose(rsm.total_flux_w, expected_w, rtol=0.08)


def _state(scene):
    render = scene.render
    return {
        "scenes": sorted(s.name for s in bpy.data.scenes),
        "objects": sorted(o.name for o in bpy.data.objects),
        "cameras": len(bpy.data.cameras),
        "engine": render.engine, "res": (render.resolution_x, render.resolution_y),
        "filepath": render.filepath, "format": render.image_settings.file_format,
        "camera": scene.camera.name if scene.camera else None,
        "passes": (bpy.context.view_layer.use_pass_position, bpy.context.view_layer.use_pass_z),
        "samples": scene.cycles.samples,
        "temp": sorted(glob.glob(os.path.join(tempfile.gettempdir(), "indirect_spotlights_*"))),
    }


def test_capture_leaves_scene_and_disk_as_they_were(empty_scene):
    _tilted_sun_scene(empty_scene)
    before = _state(empty_scene)
    _capture(empty_scene)
    assert _state(empty_scene) == before


def test_failed_capture_leaves_scene_and_disk_as_they_were(empty_scene, monkeypatch):
    _tilted_sun_scene(empty_scene)
    before = _state(empty_scene)

    def broken(path):
        raise exr.ExrError("simulated unreadable EXR")

    monkeypatch.setattr(exr, "read_channels", broken)
    with pytest.raises(BakeError, match="simulated"):
        _capture(empty_scene)
    assert _state(empty_scene) == before


def _rsm_arrays(rsm):
    return (rsm.positions_m, rsm.normals, rsm.flux_w, rsm.pixel_index)


def _tilt(sun) -> None:
    sun.rotation_quaternion = Quaternion((1.0, 0.0, 0.0), 0.2) @ sun.rotation_quaternion


def test_a_held_render_scene_captures_what_a_fresh_one_does(empty_scene):
    """Live renders every draft in one held scene with Cycles' persistent data: after the
    sun turns and after a material changes, its RSM is the fresh scene's to the bit."""
    builders.small_level(empty_scene)
    view_layer = bpy.context.view_layer
    before = _state(empty_scene)
    held = render_scene.HeldRenderScene()
    sun = bpy.data.objects["Sun"]
    material = next(m for m in bpy.data.materials if m.users and m.node_tree)
    colour = next(node for node in material.node_tree.nodes
                  if node.type == "BSDF_DIFFUSE").inputs["Color"]
    made, fluxes_w = [], set()
    try:
        for change in (lambda: None, lambda: _tilt(sun),
                       lambda: setattr(colour, "default_value", (0.1, 0.7, 0.2, 1.0))):
            change()
            view_layer.update()
            depsgraph = bpy.context.evaluated_depsgraph_get()
            found = capture.find_suns(view_layer, depsgraph)[0]
            corners = capture.lit_geometry_corners(view_layer, depsgraph)
            fresh = capture.capture(empty_scene, view_layer, corners, found, 32)
            kept = capture.capture(empty_scene, view_layer, corners, found, 32, held=held)
            made.append(next(s.session_uid for s in bpy.data.scenes
                             if s.get(render_scene.TAG)))
            for a, b in zip(_rsm_arrays(fresh), _rsm_arrays(kept)):
                np.testing.assert_array_equal(a, b)
            fluxes_w.add(float(fresh.flux_w.sum()))
        assert len(set(made)) == 1  # one scene, held from render to render
        assert len(fluxes_w) == 3  # each change changed the capture
    finally:
        held.close()
    after = _state(empty_scene)
    assert after == before


def test_render_scenes_an_undo_step_or_autosave_brought_back_are_removed(empty_scene):
    """A held scene is part of the file between renders: an undo step or an autosave taken
    then holds one. The add-on's load and undo handler removes it with its helpers."""
    builders.small_level(empty_scene)
    view_layer = bpy.context.view_layer
    before = _state(empty_scene)
    held = render_scene.HeldRenderScene()
    with held.scene_for(empty_scene, view_layer, np.zeros(3)):
        pass
    assert _state(empty_scene) != before  # held: the scene and its helpers are there
    held.forget()  # as after an undo: its references are not touched again
    for handler in bpy.app.handlers.undo_post:
        handler(empty_scene)
    assert _state(empty_scene) == before
    assert not any(block.get(render_scene.TAG) for blocks in (
        bpy.data.scenes, bpy.data.objects, bpy.data.collections, bpy.data.worlds)
        for block in blocks)
    held.close()  # nothing left to remove: no error
    assert _state(empty_scene) == before


def test_hidden_and_excluded_objects_are_not_captured(empty_scene):
    _tilted_sun_scene(empty_scene)
    hidden = builders.plane(empty_scene, name="Hidden", size=4.0, location=(0, 0, 1.0))
    hidden.hide_render = True
    excluded = bpy.data.collections.new("Excluded")
    empty_scene.collection.children.link(excluded)
    blocker = builders.plane(empty_scene, name="Blocker", size=4.0, location=(0, 0, 2.0))
    empty_scene.collection.objects.unlink(blocker)
    excluded.objects.link(blocker)
    bpy.context.view_layer.layer_collection.children["Excluded"].exclude = True
    rsm = _capture(empty_scene, resolution=64)
    assert np.all(np.abs(rsm.positions_m[:, 2]) < 1e-5)


def test_no_sun_is_a_clear_error(empty_scene):
    builders.plane(empty_scene)
    with pytest.raises(BakeError, match="no sun"):
        capture.find_suns(bpy.context.view_layer, bpy.context.evaluated_depsgraph_get())
