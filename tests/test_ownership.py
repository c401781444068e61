"""Which texels a re-bake leaves to kept and deleted lights (bake/ownership.py), NumPy only:
an identical capture of the level gives the kept clusters back texel by texel, adaptive
clusters that the thesis's limits do not describe included."""

import numpy as np

from indirect_spotlights.bake import ownership
from indirect_spotlights.bake.matching import MatchLimits

TEXEL_M = 0.25
LIMITS = MatchLimits(distance_m=2.0, direction=0.1, depth_m=0.2)


def _grid(nx: int, ny: int, x0_m: float = 0.0):
    """Texels (n, 3) m of an nx x ny patch on the ground, one TEXEL_M apart."""
    x, y = np.meshgrid(np.arange(nx) * TEXEL_M + x0_m, np.arange(ny) * TEXEL_M, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])


def _records(positions_m, normals, labels, anchors):
    """The source records of clusters `labels` whose lights stand on texels `anchors` (k,),
    facing their normals' mean, as emit writes them (claimed_texels' source_* arguments
    without owned)."""
    k = len(anchors)
    light_m = positions_m[anchors]
    directions = np.array([normals[labels == c].sum(axis=0) for c in range(k)])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radius_m = np.array([np.linalg.norm(positions_m[labels == c] - light_m[c], axis=1).max()
                         for c in range(k)])
    depth_m, turn = ownership.source_extents(positions_m, normals, labels, light_m, directions)
    area_m2 = np.bincount(labels, minlength=k) * TEXEL_M ** 2
    return light_m, directions, radius_m, depth_m, turn, area_m2


def _claimed(positions_m, normals, records, owned):
    return ownership.claimed_texels(positions_m, normals,
                                    np.full(len(positions_m), TEXEL_M ** 2), *records,
                                    np.asarray(owned), LIMITS, TEXEL_M)


def test_a_ribbed_clusters_texels_are_found_again_though_none_faces_its_light():
    # An adaptive cluster of a ribbed roof: its facets face 45 degrees either side of its
    # light, beyond the thesis's direction limit. Recorded with its own extents it is found
    # whole; held to the limits alone (a record without them) none of it was, and the
    # re-bake baked the kept light's texels a second time.
    positions_m = _grid(8, 8)
    tilt = np.where(np.arange(8)[:, None].repeat(8, axis=1).ravel() % 2 == 0, 1.0, -1.0)
    normals = np.column_stack([tilt, np.zeros(64), np.ones(64)]) / np.sqrt(2.0)
    labels = np.zeros(64, dtype=np.int64)
    records = _records(positions_m, normals, labels, np.array([27]))
    assert records[4][0] > LIMITS.direction  # turn: 1 - cos 45 degrees
    assert _claimed(positions_m, normals, records, [True]).all()
    without = records[:3] + (np.zeros(1), np.zeros(1), np.zeros(1))
    assert not _claimed(positions_m, normals, without, [True]).any()


def test_a_kept_strip_takes_its_own_area_back_from_a_nearer_neighbour():
    # A long strip beside a square cluster whose light is nearer to the strip's far end than
    # the strip's own light: the nearest source alone gives the strip only part of its
    # texels back; taking the nearest free texels up to its area recovers it whole.
    strip, square = _grid(12, 1), _grid(4, 4, x0_m=12 * TEXEL_M)
    positions_m = np.vstack([strip, square + [0.0, -1.5 * TEXEL_M, 0.0]])
    normals = np.tile([0.0, 0.0, 1.0], (len(positions_m), 1))
    labels = np.repeat([0, 1], [12, 16])
    records = _records(positions_m, normals, labels, np.array([2, 12 + 5]))
    claimed = _claimed(positions_m, normals, records, [True, False])
    nearest_only = _claimed(positions_m, normals,
                            records[:5] + (np.zeros(2),), [True, False])
    assert nearest_only[:12].sum() < 12
    np.testing.assert_array_equal(claimed, labels == 0)
    # The square kept instead: all its own texels, and of the strip's only those nearer to
    # the square's light than to the strip's (what the nearest source cannot tell apart).
    square_kept = _claimed(positions_m, normals, records, [False, True])
    assert square_kept[labels == 1].all()
    taken = np.flatnonzero(square_kept & (labels == 0))
    light_m = records[0]
    assert np.all(np.linalg.norm(positions_m[taken] - light_m[1], axis=1)
                  < np.linalg.norm(positions_m[taken] - light_m[0], axis=1))


def test_the_claim_does_not_depend_on_the_texels_order():
    rng = np.random.default_rng(3)
    positions_m = _grid(10, 10)
    normals = np.tile([0.0, 0.0, 1.0], (100, 1))
    labels = (positions_m[:, 0] > 1.2).astype(np.int64) + 2 * (positions_m[:, 1] > 1.2)
    anchors = np.array([np.flatnonzero(labels == c)[0] for c in range(4)])
    records = _records(positions_m, normals, labels, anchors)
    owned = [True, False, False, True]
    claimed = _claimed(positions_m, normals, records, owned)
    order = rng.permutation(100)
    np.testing.assert_array_equal(
        _claimed(positions_m[order], normals[order], records, owned), claimed[order])
    assert claimed.any() and not claimed.all()
