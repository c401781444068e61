"""The adaptive mode's starting surfaces (connectivity.py) and whether lights see their texels
(visibility.py), on small hand-made maps. NumPy only."""

import numpy as np

from indirect_spotlights.bake.core import connectivity, estimate, refine, visibility

UP = np.array([0.0, 0.0, 1.0])


def window_map(size=12, hole=(4, 8), texel_m=0.5):
    """A size x size sun's view straight down on a roof at 5 m, with a square hole through
    which a floor at 0 m is lit: (pixel_index, positions_m, normals, inside (n,) bool)."""
    rows, columns = np.mgrid[0:size, 0:size]
    inside = ((rows >= hole[0]) & (rows < hole[1]) & (columns >= hole[0])
              & (columns < hole[1])).ravel()
    positions = np.stack([columns.ravel() * texel_m, -rows.ravel() * texel_m,
                          np.where(inside, 0.0, 5.0)], axis=1)
    return np.arange(size * size), positions, np.tile(UP, (size * size, 1)), inside


def test_a_floor_seen_through_a_hole_is_a_surface_apart_from_the_roof():
    pixels, positions, normals, inside = window_map()
    surface = connectivity.components(pixels, (12, 12), positions, normals, 0.5)
    assert len(np.unique(surface[inside])) == 1 and len(np.unique(surface[~inside])) == 1
    assert surface[inside][0] != surface[~inside][0]


def test_a_slope_stays_one_surface_and_a_fold_does_not():
    # 30 texels along a roof at 60 degrees to the sun's view: far apart in depth, continuous.
    steps = np.arange(30)
    tilt = np.radians(60.0)
    slope = np.stack([steps * 0.5, np.zeros(30), steps * 0.5 * np.tan(tilt)], axis=1)
    normal = np.array([-np.sin(tilt), 0.0, np.cos(tilt)])
    surface = connectivity.components(steps, (1, 30), slope, np.tile(normal, (30, 1)), 0.5)
    assert np.all(surface == 0)
    # A floor folding up into a 70 degree slope: continuous, but turned too far.
    steep = np.radians(70.0)
    folded = np.stack([steps * 0.5, np.zeros(30),
                       np.maximum(steps - 14, 0) * 0.5 * np.tan(steep)], axis=1)
    turned = np.tile(UP, (30, 1))
    turned[15:] = (-np.sin(steep), 0.0, np.cos(steep))
    surface = connectivity.components(steps, (1, 30), folded, turned, 0.5)
    assert len(np.unique(surface)) == 2 and surface[14] != surface[15]


def test_components_join_long_chains_whatever_the_texel_order():
    # A comb: one long row joins many columns, found in few passes.
    size = 40
    grid = np.zeros((size, size), dtype=bool)
    grid[0, :] = True
    grid[:, ::2] = True
    rows, columns = np.nonzero(grid)
    order = np.random.default_rng(3).permutation(len(rows))
    rows, columns = rows[order], columns[order]
    positions = np.stack([columns * 0.1, -rows * 0.1, np.zeros(len(rows))], axis=1)
    surface = connectivity.components(rows * size + columns, (size, size), positions,
                                      np.tile(UP, (len(rows), 1)), 0.1)
    assert np.all(surface == 0)


def test_starting_clusters_give_weighted_surfaces_their_own_within_the_budget_share():
    pixels, positions, normals, inside = window_map()
    surface = connectivity.components(pixels, (12, 12), positions, normals, 0.5)
    weight = inside.astype(float)  # only the floor's light lands: the roof's escapes
    flux = np.ones(len(positions))
    labels = connectivity.initial_labels(surface, normals, weight, flux, budget=32)
    assert len(np.unique(labels[inside])) == 1
    assert labels[inside][0] not in labels[~inside]
    # A small budget starts as without surfaces: they and the axes could exceed it.
    assert connectivity.initial_labels(surface, normals, weight, flux, budget=31) is None
    # No weight anywhere: nothing lands, the axes as before.
    assert np.all(connectivity.initial_labels(surface, normals, 0.0 * weight, flux,
                                              budget=32) == 0)
    # A floor too dim for a light of its own (under 1% of a light's mean flux) neither.
    dim = np.where(inside, 1e-5, 1.0)
    assert np.all(connectivity.initial_labels(surface, normals, weight, dim, budget=32) == 0)


def _labels(steps):
    try:
        while True:
            next(steps)
    except StopIteration as finished:
        return finished.value[0]


def test_an_adaptive_run_starts_from_the_surfaces_it_is_given():
    pixels, positions, normals, inside = window_map()
    flux = np.full((len(positions), 3), 0.1)
    area = np.full(len(positions), 0.25)
    surface = connectivity.components(pixels, (12, 12), positions, normals, 0.5)
    start = connectivity.initial_labels(surface, normals, inside.astype(float),
                                        np.ones(len(positions)), budget=32)
    labels = _labels(refine.adaptive_label_steps(positions, normals, flux, area, 0.5,
                                                 budget=32, initial=start))
    assert not set(labels[inside]) & set(labels[~inside])
    # Without the surfaces, the floor under the roof starts in the roof's cluster.
    mixed = _labels(refine.adaptive_label_steps(positions, normals, flux, area, 0.5, budget=32))
    assert set(mixed[inside]) & set(mixed[~inside])


def behind_wall(from_m, to_m):
    """A visibility test: a wall in the plane x = 0 stands between the two sides."""
    return np.sign(from_m[:, 0]) == np.sign(to_m[:, 0])


def test_visible_shares_say_which_lights_see_their_texels():
    positions = np.array([[-2.0, 0, 0], [-1, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]])
    normals = np.tile(UP, (5, 1))
    labels = np.array([0, 0, 0, 1, 1])
    lights = np.array([[-1.5, 0, 0], [2.5, 0, 0]])
    shares = visibility.visible_shares(behind_wall, labels, lights, np.tile(UP, (2, 1)),
                                       positions, normals, np.ones(5),
                                       estimate.position_hash(positions), 0.1)
    np.testing.assert_allclose(shares, [2.0 / 3.0, 1.0])
    summary = visibility.blind_summary(np.array([0.2, 1.0, 0.9]), np.array([1.0, 2.0, 1.0]))
    assert summary == {"blind_area_share": 0.25, "median_visible_share": 0.9}
    # Landed light: three rays from texel 2 (the light across the wall), one from texel 4.
    share = visibility.landed_seen_share(behind_wall, labels, lights, np.tile(UP, (2, 1)),
                                         positions, normals, np.array([2, 2, 2, 4]), 0.1)
    assert share == 0.25
