"""The reported estimate's texels: exact near each receiver, sampled farther (held_out.py)."""

from __future__ import annotations

import numpy as np
import pytest

from indirect_spotlights.bake.core import estimate, held_out, refine
from indirect_spotlights.bake.core.clustering import aggregate

from test_refine import _room


def _receivers(count: int = 200, seed: int = 1):
    """Receivers (count, 3) m in the room's air, on and near its floor and wall, facing
    random ways (count, 3)."""
    rng = np.random.default_rng(seed)
    points = np.c_[rng.uniform(0, 3, count), rng.uniform(0, 3, count),
                   rng.uniform(0.01, 1.5, count)]
    facing = rng.normal(size=(count, 3))
    return points, facing / np.linalg.norm(facing, axis=1)[:, None]


def _one_cluster(p):
    """members (n,) in key order and starts [0]: the whole room as one cluster."""
    return np.argsort(estimate.position_hash(p), kind="stable"), np.array([0])


def test_near_pairs_are_every_pair_within_the_radius():
    rng = np.random.default_rng(4)
    texels, receivers = rng.uniform(0, 2, (3000, 3)), rng.uniform(-0.2, 2.2, (50, 3))
    rows, found = held_out.near_pairs(texels, receivers, 0.3)
    apart = np.linalg.norm(receivers[:, None, :] - texels[None, :, :], axis=2)
    expected = set(zip(*np.nonzero(apart < 0.3)))
    assert set(zip(rows.tolist(), found.tolist())) == expected
    assert len(rows) == len(expected)


def test_every_texel_a_sample_gives_the_texels_exactly(monkeypatch):
    # With every texel a sample the near and far parts must add up to the texels' own sum.
    p, n, f, a, t = _room()
    s = f.sum(axis=1)
    rx, rn = _receivers()
    monkeypatch.setattr(estimate, "FAR_SHARE", 1.0)
    members, starts = _one_cluster(p)
    side = held_out.texel_side(members, starts, p, n, s, rx, rn, t)
    exact = estimate.texel_sums(members, np.zeros(len(p), dtype=np.int64), p, n, s, rx, rn, t)
    np.testing.assert_allclose(side, exact, rtol=1e-9, atol=1e-12 * exact.max())


def test_a_large_cluster_stands_for_its_texels_at_every_receiver():
    # One cluster of 5,400 texels: its sample, with every texel near a receiver counted, is
    # near all its texels receiver by receiver; the steering's 64 scaled samples alone are
    # not (their few samples near a receiver are noise). The samples are hash-chosen, so the
    # figures are means over eight rooms moved by less than a texel (one room's: L1 0.07 to
    # 0.14 against the steering's 0.25 to 0.37).
    room, n, f, a, t = _room()
    s = f.sum(axis=1)
    rx, rn = _receivers()
    figures = []
    for moved in range(8):
        p = room + moved * 1e-7
        members, starts = _one_cluster(p)
        exact = estimate.texel_sums(members, np.zeros(len(p), dtype=np.int64), p, n, s, rx,
                                    rn, t)[0]
        side = held_out.texel_side(members, starts, p, n, s, rx, rn, t)[0]
        s_members, s_group, scale, _ = estimate.samples(members, starts, s)
        steering = scale[0] * estimate.texel_sums(s_members, s_group, p, n, s, rx, rn, t)[0]
        lit = exact > 1e-3 * exact.max()
        figures.append([(np.abs(values - exact).sum() / exact.sum(),
                         # the 95th percentile of the receivers' relative deviation
                         np.quantile(np.abs(values[lit] / exact[lit] - 1.0), 0.95))
                        for values in (side, steering)])
    (side_l1, side_worst), (steering_l1, steering_worst) = np.mean(figures, axis=0)
    assert side_l1 < 0.12 and side_worst < 0.45
    assert steering_l1 > 2.0 * side_l1 and steering_worst > 1.8 * side_worst


def test_estimated_error_ignores_texel_order_and_compares_a_subset_with_its_own(monkeypatch):
    p, n, f, a, t = _room()
    labels = (np.floor(p[:, 0] / 0.5) + 6 * np.floor(p[:, 1] / 0.5)
              + 36 * (n[:, 1] != 0)).astype(np.int64)
    lights = aggregate(np.unique(labels, return_inverse=True)[1], p, n, f, a)
    error = refine.estimated_error(lights, p, n, f, a, t, "AREA")
    shuffle = np.random.default_rng(7).permutation(len(p))
    moved = aggregate(lights.labels[shuffle], p[shuffle], n[shuffle], f[shuffle], a[shuffle])
    assert refine.estimated_error(moved, p[shuffle], n[shuffle], f[shuffle], a[shuffle], t,
                                  "AREA") == pytest.approx(error, rel=1e-9)
    # Beyond _ESTIMATE_MAX_CLUSTERS lights a subset is judged against its own texels:
    # an area light per texel stays near the reference, one per cluster stays off it.
    assert lights.count > 40 and error > 0.05
    monkeypatch.setattr(refine, "_ESTIMATE_MAX_CLUSTERS", 20)
    per_texel = aggregate(np.arange(len(p)), p, n, f, a)
    assert refine.estimated_error(per_texel, p, n, f, a, t, "AREA") < 0.01
    assert refine.estimated_error(lights, p, n, f, a, t, "AREA") == pytest.approx(error,
                                                                                  rel=0.3)
