"""Live's draft clustering (bake/core/grid_clustering.py): a bounded number of lights, each
from one cube of a grid fixed in the level and one facing, through clustering's "draft" mode."""

import numpy as np
import pytest

from indirect_spotlights.bake.core import grid_clustering
from indirect_spotlights.bake.core.clustering import cluster
from indirect_spotlights.bake.core.grid_clustering import facing, grid_labels
from indirect_spotlights.bake.core.matching import MatchLimits

from test_clustering import combine, patch


def _floor_and_wall(size_m: float = 20.0, spacing_m: float = 0.25):
    """A floor at z = 0 (a whole metre: a cube face would lie on it without the phase) and a
    wall facing +x standing on it."""
    floor = patch((0, 0, 0), (1, 0, 0), (0, 1, 0), size_m, size_m, spacing_m, (0, 0, 1),
                  (1, 1, 1))
    wall = patch((0, 0, 0), (0, 1, 0), (0, 0, 1), size_m, 4.0, spacing_m, (1, 0, 0),
                 (0.5, 0.2, 0.1))
    return combine(floor, wall), len(floor[0])


def test_facing_names_the_largest_axis_and_its_sign():
    normals = np.array([[0, 0, 1], [0, 0, -1], [0.9, 0.1, 0.4], [0.1, -0.8, 0.5]], float)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    assert facing(normals).tolist() == [4, 5, 0, 3]


def test_a_large_level_gets_at_most_the_draft_lights_each_in_one_cube_and_facing():
    (positions, normals, _, _), _ = _floor_and_wall()
    labels = grid_labels(positions, normals, cube_m=0.5, max_lights=40)
    count = labels.max() + 1
    assert 20 <= count <= 40
    assert sorted(set(labels.tolist())) == list(range(count))
    faces = facing(normals)
    for label in range(count):
        members = labels == label
        assert len(set(faces[members].tolist())) == 1
    # Grown edges are the distance limit times powers of sqrt 2: every light's texels span
    # less than one such edge.
    spans = np.array([np.ptp(positions[labels == label], axis=0).max() for label in range(count)])
    edges = 0.5 * grid_clustering.CUBE_GROWTH ** np.arange(20)
    edge = edges[np.searchsorted(edges, spans.max())]
    assert np.all(spans < edge)


def test_a_small_level_keeps_cubes_of_the_distance_limit():
    (positions, normals, _, _), _ = _floor_and_wall(size_m=4.0)
    labels = grid_labels(positions, normals, cube_m=1.0, max_lights=1000)
    # The floor at z = 0 is one layer: 4 x 4 m in cubes of 1 m, offset by the phase, are
    # 5 x 5 cubes; the wall 4 m long and 4 m high, 5 x 5 more.
    assert labels.max() + 1 == 50


def test_parallel_surfaces_nearer_than_an_edge_part():
    """A floor inside 0.6 m under a slab (both facing up), in cubes of 1 m: one layer each."""
    low = patch((0, 0, 0), (1, 0, 0), (0, 1, 0), 2.0, 2.0, 0.25, (0, 0, 1), (1, 1, 1))
    high = patch((0, 0, 0.6), (1, 0, 0), (0, 1, 0), 2.0, 2.0, 0.25, (0, 0, 1), (1, 1, 1))
    positions, normals, _, _ = combine(low, high)
    labels = grid_labels(positions, normals, cube_m=1.0, max_lights=1000)
    assert set(labels[:len(low[0])].tolist()).isdisjoint(labels[len(low[0]):].tolist())


def test_a_level_of_more_cubes_than_integer_keys_hold():
    rng = np.random.default_rng(3)
    positions = rng.uniform(-1e6, 1e6, (50, 3))
    normals = np.tile([0.0, 0.0, 1.0], (50, 1))
    labels = grid_labels(positions, normals, cube_m=1e-9, max_lights=100)
    assert sorted(labels.tolist()) == list(range(50))


def test_a_turned_sun_that_lights_part_of_the_floor_keeps_its_cubes():
    """Texels the sun still lights keep the groups they had: the grid is the level's, not
    the sun's view's."""
    (positions, normals, _, _), _ = _floor_and_wall()
    all_labels = grid_labels(positions, normals, cube_m=1.0, max_lights=10_000)
    lit = positions[:, 0] + 0.3 * positions[:, 1] < 14.0  # a shadow's edge moved in
    part_labels = grid_labels(positions[lit], normals[lit], cube_m=1.0, max_lights=10_000)
    pairs = set(zip(all_labels[lit].tolist(), part_labels.tolist()))
    assert len(pairs) == len(set(part_labels.tolist())) == len(set(all_labels[lit].tolist()))


def test_the_draft_mode_conserves_flux_and_obeys_the_draft_lights(monkeypatch):
    (positions, normals, flux, area), floor_count = _floor_and_wall()
    monkeypatch.setattr(grid_clustering, "DRAFT_LIGHTS", 25)
    lights = cluster(positions, normals, flux, area, mode="draft",
                     limits=MatchLimits(distance_m=1.0))
    assert lights.count <= 25
    np.testing.assert_allclose(lights.flux_w.sum(axis=0), flux.sum(axis=0), rtol=1e-12)
    # No light mixes the floor with the wall.
    floor_lights = set(lights.labels[:floor_count].tolist())
    assert floor_lights.isdisjoint(lights.labels[floor_count:].tolist())


def test_one_texel_and_bad_edges():
    one = grid_labels(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), cube_m=1.0, max_lights=1)
    assert one.tolist() == [0]
    assert grid_labels(np.zeros((0, 3)), np.zeros((0, 3)), 1.0).shape == (0,)
    with pytest.raises(ValueError, match="cube edge"):
        grid_labels(np.zeros((2, 3)), np.tile([0.0, 0.0, 1.0], (2, 1)), cube_m=0.0)
