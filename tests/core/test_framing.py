"""What the sun's view frames (bake/core/framing.py): the level's bulk, not its strays."""

import numpy as np
import pytest

from indirect_spotlights.bake.core import framing
from indirect_spotlights.bake.core.framing import Volume, frame_level


def box(lo, hi):
    return framing._box_corners(np.asarray(lo, float), np.asarray(hi, float))


def level(*extra):
    """An 8 m floor and a 1 m block, then the extra (corners, area, name)."""
    boxes = [box([-4, -4, 0], [4, 4, 0]), box([0, 0, 0], [1, 1, 1])]
    areas, names = [64.0, 6.0], ["Floor", "Block"]
    for corners, area, name in extra:
        boxes.append(corners)
        areas.append(area)
        names.append(name)
    return np.stack(boxes), np.array(areas), names


@pytest.mark.parametrize("distance_m", [100.0, 2000.0])
def test_a_tiny_object_far_away_is_left_out_and_named(distance_m):
    stray = box([distance_m, 0, 0], [distance_m + 0.01, 0.01, 0.01])
    found = frame_level(*level((stray, 6e-4, "Cube.003")))
    assert found.left_out == [("Cube.003", "far outside")]
    np.testing.assert_allclose(found.corners_m.max(axis=0), [4, 4, 1])
    (decision,) = found.decisions()
    assert "'Cube.003' lies far outside the level" in decision.why
    assert decision.figures["left_out_area_share"] == pytest.approx(6e-4 / 70.0006)


def test_broken_bounds_are_left_out_however_large_their_area():
    inf = box([0, 0, 0], [np.inf, 1, 1])
    huge = box([0, 0, 0], [1e30, 1, 1])
    nan = box([np.nan] * 3, [np.nan] * 3)
    found = frame_level(*level((inf, 1.0, "Inf"), (huge, 1e60, "Huge"), (nan, np.nan, "NaN")))
    assert sorted(name for name, why in found.left_out if why == "broken bounds") == [
        "Huge", "Inf", "NaN"]
    assert np.all(np.isfinite(found.depth_corners_m))
    np.testing.assert_allclose(found.corners_m.max(axis=0), [4, 4, 1])


def test_small_pieces_near_the_level_are_framed():
    # A kit-built level: 400 small pieces over 20 m, none more than 0.3% of the surface, and
    # one lamp post just outside the floor.
    rng = np.random.default_rng(3)
    pieces = [(box(p, p + 0.5), 1.5, f"Piece.{i}")
              for i, p in enumerate(rng.uniform(-10, 10, (400, 3)) * [1, 1, 0])]
    pieces.append((box([5, 0, 0], [5.1, 0.1, 3]), 0.5, "Lamp post"))
    found = frame_level(*level(*pieces))
    assert found.left_out == []


def test_a_level_without_surface_frames_everything_sane():
    corners, _, names = level((box([50, 0, 0], [50.1, 0.1, 0.1]), 0.0, "Far"))
    found = frame_level(corners, np.zeros(3), names)
    assert found.left_out == []


def test_nothing_sane_is_an_error():
    with pytest.raises(ValueError):
        frame_level(np.stack([box([np.inf] * 3, [np.inf] * 3)]), np.ones(1), ["Inf"])


def test_a_turned_scaled_volume_frames_its_own_box():
    angle = np.radians(30.0)
    matrix = np.eye(4)
    matrix[:3, :3] = np.array([[np.cos(angle), -np.sin(angle), 0],
                               [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]) * [2.0, 1.0, 1.0]
    matrix[:3, 3] = [1.0, 0.0, 0.0]
    volume = Volume("Volume", matrix, np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]))
    far = box([30, 30, 0], [31, 31, 1])
    found = frame_level(*level((far, 2.0, "Shed")), volume)
    assert found.left_out == [("Shed", "outside the volume")]
    np.testing.assert_allclose(found.corners_m, volume.corners_m)
    # Inside: the volume's centre and a point 1.9 m along its first (doubled) axis.
    along = matrix[:3, 0] / np.linalg.norm(matrix[:3, 0])
    points = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0] + 1.9 * along,
                       [1.0, 0.0, 0.0] + 2.1 * along, [1.0, 0.0, 1.5]])
    np.testing.assert_array_equal(found.outside(points, 0.05), [False, False, True, True])
    assert found.outside(points[3:], 0.6).tolist() == [False]
    (decision,) = found.decisions()
    assert decision.decided == "bake volume 'Volume'" and "'Shed'" in decision.why


def test_the_bulk_box_keeps_what_is_framed_and_drops_the_rest():
    found = frame_level(*level((box([100, 0, 0], [100.01, 0.01, 0.01]), 1e-4, "Stray")))
    points = np.array([[0.0, 0.0, 0.5], [4.05, 0.0, 0.0], [100.0, 0.0, 0.0]])
    np.testing.assert_array_equal(found.outside(points, 0.1), [False, False, True])


def test_few_texels_are_reported_and_enough_are_not():
    assert framing.few_texels_decision(100, 256, "Sun").decided == "coarse"
    assert framing.few_texels_decision(60000, 256, "Sun") is None
    assert framing.few_texels_decision(0, 256, "Sun") is None


def test_the_object_that_stretches_the_frame_is_named():
    # A 6 m level, and a 12 m backdrop 400 m off that holds most of the surface: no stray,
    # so it is framed; it is the one the coarse-texel warning names (issue #36).
    def box(lo, hi):
        return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                         for z in (lo[2], hi[2])], dtype=np.float64)

    corners = np.stack([box((0, 0, 0), (6, 6, 0)), box((0, 0, 0), (6, 0.2, 3)),
                        box((394, -6, 0), (406, 6, 0))])
    framing = frame_level(corners, np.array([36.0, 18.0, 144.0]), ["Floor", "Wall", "Backdrop"])
    assert framing.left_out == [] and framing.farthest == "Backdrop"
