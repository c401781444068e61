"""Blind clusters get a light for what their light cannot see (bake/core/unblind.py), on a
floor parted by a wall, against the rectangles of test_shadows. NumPy only."""

import dataclasses

import numpy as np

from indirect_spotlights.bake.core import clustering, estimate, landing, unblind
from test_shadows import FLOOR, Rectangles, box

TEXEL_M = 0.25


def _floor_texels(x_low, x_high):
    xs = np.arange(x_low, x_high, TEXEL_M) + TEXEL_M / 2
    ys = np.arange(-1.0, 1.0, TEXEL_M) + TEXEL_M / 2
    grid = np.array([(x, y, 0.0) for x in xs for y in ys])
    return grid


def _level():
    west, east = _floor_texels(-2.0, -0.5), _floor_texels(0.5, 4.0)
    positions = np.vstack([west, east])
    normals = np.tile([0.0, 0.0, 1.0], (len(positions), 1))
    flux = np.ones((len(positions), 3))
    area = np.full(len(positions), TEXEL_M ** 2)
    wall = box((-0.2, -5.0, -1.0), (0.2, 5.0, 3.0))
    visible = landing.visibility_test(Rectangles(wall + [FLOOR]), np.zeros(3))
    return positions, normals, flux, area, visible, len(west)


def _one_light_on(positions, normals, flux, area, index):
    lights = clustering.aggregate(np.zeros(len(positions), dtype=np.int64), positions,
                                  normals, flux, area)
    return dataclasses.replace(lights, positions_m=positions[index:index + 1].copy())


def test_a_light_west_of_the_wall_holding_the_larger_east_floor_is_blind():
    positions, normals, flux, area, visible, west = _level()
    key = estimate.position_hash(positions)
    on_west = _one_light_on(positions, normals, flux, area, 0)
    assert unblind.blind(visible, on_west, positions, normals, area, key, TEXEL_M).tolist() \
        == [True]
    on_east = _one_light_on(positions, normals, flux, area, west + 3)
    assert unblind.blind(visible, on_east, positions, normals, area, key, TEXEL_M).tolist() \
        == [False]


def test_the_unseen_side_becomes_a_cluster_of_its_own():
    positions, normals, flux, area, visible, west = _level()
    on_west = _one_light_on(positions, normals, flux, area, 0)
    labels, split = unblind.split_unseen(visible, on_west, np.array([0]), positions, normals,
                                         TEXEL_M)
    assert split == 1
    assert np.all(labels[:west] == 0) and np.all(labels[west:] == 1)


def test_a_light_that_sees_all_its_texels_or_none_is_left_alone():
    positions, normals, flux, area, visible, west = _level()
    east_only = slice(west, None)
    lights = _one_light_on(positions[east_only], normals[east_only], flux[east_only],
                           area[east_only], 0)
    labels, split = unblind.split_unseen(visible, lights, np.array([0]), positions[east_only],
                                         normals[east_only], TEXEL_M)
    assert split == 0 and np.all(labels == 0)
    decision = unblind.decision(split, 0, 1, "Sun")
    assert decision.decided == "none"
