"""The scene camera's view as the core takes it (core/seen.py): its frame's corners in the
world, where it stands and where it looks. bpy reads; nothing is changed."""

from __future__ import annotations

import bpy
import numpy as np

from ..core.seen import View


def scene_view(scene: bpy.types.Scene) -> View | None:
    """The view of the scene's camera, or None: no camera, a camera that is no camera
    object, or a panoramic one (its frame is no rectangle)."""
    camera = scene.camera
    if camera is None or camera.type != "CAMERA" or camera.data.type == "PANO":
        return None
    matrix = camera.matrix_world
    frame = [matrix @ corner for corner in camera.data.view_frame(scene=scene)]
    axis = np.array(matrix.to_3x3().col[2], dtype=np.float64)
    forward = -axis / max(float(np.linalg.norm(axis)), 1e-12)
    eye = None if camera.data.type == "ORTHO" else np.array(matrix.translation, np.float64)
    return View(np.array([tuple(point) for point in frame], dtype=np.float64), eye, forward,
                camera.name)
