"""Receivers where the camera looks (bake/core/seen.py), against a floor of rectangles."""

import numpy as np

from indirect_spotlights.bake.core import seen
from test_shadows import FLOOR, Rectangles


def _down_view(eye_z=4.0):
    """A camera at (0, 0, eye_z) looking straight down, +y up in its picture, its frame a
    2 x 2 m square at z = eye_z - 1, corners in Blender's order (top right, bottom right,
    bottom left, top left)."""
    z = eye_z - 1.0
    frame = np.array([(1, 1, z), (1, -1, z), (-1, -1, z), (-1, 1, z)], float)
    return seen.View(frame, np.array([0.0, 0.0, eye_z]), np.array([0.0, 0.0, -1.0]), "Cam")


def test_one_ray_through_each_cell_of_the_frame():
    origins, directions = seen.view_rays(_down_view(), columns=4, rows=2)
    assert origins.shape == directions.shape == (8, 3)
    assert np.allclose(np.linalg.norm(directions, axis=1), 1.0)
    through = origins + directions * (1.0 / -directions[:, 2:3])  # where each meets z = 3
    assert np.allclose(sorted(set(np.round(through[:, 0], 6))), [-0.75, -0.25, 0.25, 0.75])
    assert np.allclose(sorted(set(np.round(through[:, 1], 6))), [-0.5, 0.5])


def test_columns_run_left_to_right_and_rows_top_down_as_pixels_do():
    origins, directions = seen.view_rays(_down_view(), columns=4, rows=2)
    through = (origins + directions * (1.0 / -directions[:, 2:3])).reshape(2, 4, 3)
    assert np.all(np.diff(through[..., 0], axis=1) > 0)  # x grows along a row
    assert np.all(through[0, :, 1] > through[1, :, 1])  # row 0 is the top (+y)


def test_receivers_lie_on_the_floor_facing_the_camera_in_the_rsm_frame():
    offset = np.array([10.0, 0.0, 0.0])
    found = seen.seen_receivers(Rectangles([FLOOR]), _down_view(), 100.0, offset,
                                columns=6, rows=4)
    assert len(found) == 24 and found.grid == (4, 6) and found.view == "Cam"
    assert np.allclose(found.positions_m[:, 2], 0.0)
    assert np.all(np.abs(found.positions_m[:, 0] + 10.0) <= 4.0)  # within the frame's cone
    assert np.allclose(found.normals, [0.0, 0.0, 1.0])
    assert np.array_equal(found.cells, np.arange(24))
    moved = seen.shifted(found, -offset)
    assert np.allclose(moved.positions_m, found.positions_m + offset)


def test_rays_that_meet_nothing_give_no_receiver():
    small = (2, 0.0, ((0.0, 50.0), (-50.0, 50.0)), 1.0)  # only the half x >= 0
    found = seen.seen_receivers(Rectangles([small]), _down_view(), 100.0, np.zeros(3),
                                columns=4, rows=2)
    assert len(found) == 4 and np.all(found.positions_m[:, 0] > 0.0)
    assert set(found.cells.tolist()) == {2, 3, 6, 7}


def test_an_orthographic_view_casts_along_its_forward_axis():
    view = seen.View(_down_view().frame_m, None, np.array([0.0, 0.0, -1.0]))
    origins, directions = seen.view_rays(view, columns=2, rows=2)
    assert np.allclose(directions, [0.0, 0.0, -1.0])
    assert np.allclose(origins[:, 2], 3.0)


def test_a_receiver_s_footprint_is_its_cell_grown_with_the_distance():
    # 2 m frame, 4 columns: 0.5 m cells 1 m from the eye; the floor is 4 m away.
    found = seen.seen_receivers(Rectangles([FLOOR]), _down_view(), 100.0, np.zeros(3),
                                columns=4, rows=2)
    assert np.allclose(found.footprint_m, 2.0)
    assert np.allclose(seen.shifted(found, np.ones(3)).footprint_m, 2.0)
