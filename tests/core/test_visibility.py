"""Whether lights see their own texels (bake/evaluation/visibility.py, what
benchmarks/level_suite.py measures), on a small hand-made map. NumPy only."""

import numpy as np

from indirect_spotlights.bake.core import estimate
from indirect_spotlights.bake.core import visibility

UP = np.array([0.0, 0.0, 1.0])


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
