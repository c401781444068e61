"""Automatic shadows (bake/core/shadows.py) against a tiny level of rectangles, no Blender:
a light needs its shadow exactly where its light would pass through a surface."""

import numpy as np
import pytest

from indirect_spotlights.bake.core import shadows
from indirect_spotlights.bake.core.rays import ray_offset_m


class Rectangles:
    """A RayCaster over axis-aligned rectangles: (axis, at, (low, high) of the other two
    axes, front normal sign)."""

    def __init__(self, rectangles):
        self.rectangles = rectangles
        self.rays = 0

    def cast(self, origins_m, directions, distance_m):
        origins_m = np.asarray(origins_m, float)
        return self.cast_from(origins_m + directions * self.offset_m(origins_m), directions,
                              distance_m)

    def offset_m(self, points_m):
        return ray_offset_m(points_m)

    def cast_from(self, starts_m, directions, distance_m):
        starts_m = np.asarray(starts_m, float).reshape(-1, 3)
        directions = np.asarray(directions, float).reshape(-1, 3)
        reach = np.broadcast_to(np.asarray(distance_m, float), len(starts_m)).copy()
        self.rays += len(starts_m)
        best = np.full(len(starts_m), np.inf)
        normals = np.zeros((len(starts_m), 3))
        for axis, at, ranges, sign in self.rectangles:
            others = [a for a in range(3) if a != axis]
            low, high = np.array(ranges, float).T
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (at - starts_m[:, axis]) / directions[:, axis]
                points = starts_m + t[:, None] * directions
            inside = ((t > 0) & (t <= reach) & (t < best)
                      & np.all((points[:, others] >= low) & (points[:, others] <= high), axis=1))
            best[inside] = t[inside]
            normals[inside] = 0.0
            normals[inside, axis] = sign
        hit = np.isfinite(best)
        locations = np.where(hit[:, None], starts_m + np.where(hit, best, 0)[:, None]
                             * directions, 0.0)
        return hit, locations, normals


FLOOR = (2, 0.0, ((-50, 50), (-50, 50)), 1.0)
UP = np.array([[0.0, 0.0, 1.0]])


def box(low, high):
    """A closed box: six rectangles with outward fronts."""
    (x0, y0, z0), (x1, y1, z1) = low, high
    return [(0, x0, ((y0, y1), (z0, z1)), -1.0), (0, x1, ((y0, y1), (z0, z1)), 1.0),
            (1, y0, ((x0, x1), (z0, z1)), -1.0), (1, y1, ((x0, x1), (z0, z1)), 1.0),
            (2, z0, ((x0, x1), (y0, y1)), -1.0), (2, z1, ((x0, x1), (y0, y1)), 1.0)]


def needs(rectangles, at, direction=UP, boxes=None):
    level = Rectangles(rectangles)
    return shadows.occluded_lights(level, np.array([at], float), direction, 100.0,
                                   None if boxes is None else np.array(boxes, float))[0]


def test_a_light_over_an_open_floor_needs_no_shadow():
    assert not needs([FLOOR], (0.0, 0.0, 0.1))


def test_a_light_under_a_slab_lights_the_room_above_only_without_a_shadow():
    ceiling = (2, 3.0, ((-5, 5), (-5, 5)), -1.0)  # a slab: its underside faces the light,
    upstairs = (2, 3.5, ((-5, 5), (-5, 5)), 1.0)  # its top (the room above's floor) away
    assert not needs([FLOOR, ceiling, upstairs], (0.0, 0.0, 0.1))
    upstairs_ceiling = (2, 6.0, ((-5, 5), (-5, 5)), -1.0)
    assert needs([FLOOR, ceiling, upstairs, upstairs_ceiling], (0.0, 0.0, 0.1))


def test_the_far_side_of_a_solid_does_not_count_but_what_lies_behind_it_does():
    # A light on a wall facing +x, a block in front of it, nothing else in that half.
    block = box((2.0, -1.0, 0.0), (3.0, 1.0, 2.0))
    sideways = np.array([[1.0, 0.0, 0.0]])
    assert not needs(block, (0.0, 0.0, 1.0), sideways)
    wall = [(0, 6.0, ((-5, 5), (-4, 4)), -1.0)]
    assert needs(block + wall, (0.0, 0.0, 1.0), sideways)


def test_a_floor_under_a_resting_block_errs_towards_a_shadow():
    # The block's bottom and the floor under it are one plane: a ray through the block can
    # meet the floor there, which nobody sees. Automatic then shadows: the safe side.
    block = box((2.0, -1.0, 0.0), (3.0, 1.0, 2.0))
    assert needs([FLOOR] + block, (0.0, 0.0, 1.0), np.array([[1.0, 0.0, 0.0]]))


def test_a_small_building_far_off_is_found_by_the_aimed_rays():
    # 40 m away a 2 m hut, a wall behind its front: random rays seldom meet it.
    hut = box((40.0, -1.0, 0.0), (42.0, 1.0, 2.0)) + [(0, 41.0, ((-1, 1), (0, 2)), -1.0)]
    boxes = [[(40.0, -1.0, 0.0), (42.0, 1.0, 2.0)]]
    assert needs([FLOOR] + hut, (0.0, 0.0, 0.1), UP, boxes)
    assert not needs([FLOOR] + hut, (0.0, 0.0, 0.1), UP)  # the random rays alone miss it


def test_a_light_found_in_the_first_round_casts_no_more():
    ceiling = (2, 3.0, ((-50, 50), (-50, 50)), -1.0)
    beyond = (2, 5.0, ((-50, 50), (-50, 50)), -1.0)
    level = Rectangles([FLOOR, ceiling, beyond])
    found = shadows.occluded_lights(level, np.array([[0.0, 0.0, 0.1]]), UP, 100.0)
    # Each ray of the first round: one cast to the ceiling, one on to the surface beyond.
    assert found[0] and level.rays <= 2 * shadows.FIRST_ROUND


@pytest.mark.parametrize("mode, expected", [("ON", True), ("OFF", False)])
def test_on_and_off_are_what_they_say(mode, expected):
    flags = shadows.shadow_flags(mode, Rectangles([FLOOR]), np.zeros((3, 3)),
                                 np.tile(UP, (3, 1)), 10.0)
    assert flags.tolist() == [expected] * 3


def test_no_lights_no_rays():
    level = Rectangles([FLOOR])
    assert shadows.occluded_lights(level, np.zeros((0, 3)), np.zeros((0, 3)), 1.0).size == 0


def test_the_back_of_a_single_sided_plane_counts_like_any_surface_behind_the_first():
    # Two planes across the light's view whose fronts both face away from it: a level of
    # planes, or flipped faces. No solid is entered, so the second one is lit through the
    # first (the renderers light both sides of a surface).
    sideways = np.array([[1.0, 0.0, 0.0]])
    near = (0, 2.0, ((-50, 50), (-50, 50)), 1.0)
    assert not needs([near], (0.0, 0.0, 1.0), sideways)
    far = (0, 6.0, ((-50, 50), (-50, 50)), 1.0)
    assert needs([near, far], (0.0, 0.0, 1.0), sideways)


def _with_receivers(rectangles, at, direction, points, normals, rectangle=None):
    level = Rectangles(rectangles)
    return shadows.occluded_lights(level, np.array([at], float), direction, 100.0,
                                   receivers=[(np.array(points, float), np.array(normals, float))],
                                   rectangles=rectangle)[0]


def test_a_receiver_that_a_solid_hides_from_the_light_needs_its_shadow():
    # A block before the light, nothing behind it that a ray could meet: only the point the
    # camera sees behind it (a receiver) says that the light would pass through the block.
    block = box((2.0, -1.0, 0.0), (3.0, 1.0, 2.0))
    sideways = np.array([[1.0, 0.0, 0.0]])
    assert not needs(block, (0.0, 0.0, 1.0), sideways)
    assert _with_receivers(block, (0.0, 0.0, 1.0), sideways, [(5.0, 0.0, 1.0)],
                           [(-1.0, 0.0, 0.0)])
    # The same receiver in sight, or facing away from the light, needs nothing.
    assert not _with_receivers(block, (0.0, 0.0, 1.0), sideways, [(5.0, 0.0, 6.0)],
                               [(-1.0, 0.0, 0.0)])
    assert not _with_receivers(block, (0.0, 0.0, 1.0), sideways, [(5.0, 0.0, 1.0)],
                               [(1.0, 0.0, 0.0)])


def test_an_area_light_s_corners_are_judged_too():
    # An area light on a wall, facing +x, 4 m square; a block off to one side. The point
    # in front of the light's centre is in its sight, but from the rectangle's upper corners
    # the block stands in the way.
    block = box((2.0, 1.0, -3.0), (3.0, 3.0, 3.0))
    sideways = np.array([[1.0, 0.0, 0.0]])
    receiver = ([(5.0, 0.0, 0.0)], [(-1.0, 0.0, 0.0)])
    assert not _with_receivers(block, (0.0, 0.0, 0.0), sideways, *receiver)
    square = (np.array([[0.0, 1.0, 0.0]]), np.array([[4.0, 4.0]]))
    assert _with_receivers(block, (0.0, 0.0, 0.0), sideways, *receiver, rectangle=square)
