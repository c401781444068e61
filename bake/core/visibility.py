"""Whether each light sees its own texels: a cluster's light must go where its texels' light
goes. NumPy only; the rays go through a visibility test (landing.visibility_test answers it
with the bake's ray casts). benchmarks/level_suite.py measures every bake with it
(docs/levels.md).

Where a small sunlit interior shares a cluster with a large roof or ground outside that
faces the same way (a nave lit through small windows), the cluster's light sits outside,
behind the wall, and the interior's light lands where that light is. visible_shares says,
per light, which share of its texels it sees; landed_seen_share weighs the texels by the
bounce light that lands from them, which a roof whose light escapes to the sky does not
dilute.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

VisibilityTest = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(from_m (r, 3), to_m (r, 3)) -> (r,) bool: nothing stands between each pair of points."""

SAMPLES = 32
"""Texels per cluster a light is tested against (the smallest position hashes)."""
LIFT_TEXELS = 0.5
"""Both ends of a test ray stand this many texels off their surface, along its normal: a ray
along a flat floor does not graze the floor it runs over."""
BLIND = 0.5
"""A light that sees less than this share of its texels' flux cannot see most of them
(the measurement of issue #18)."""


def sampled(labels: np.ndarray, key: np.ndarray, samples: int = SAMPLES) -> np.ndarray:
    """Indices of up to `samples` texels of each cluster, those of smallest key.
    labels : (n,) int cluster of each texel; key : (n,) uint64 position hashes."""
    order = np.lexsort((key, labels))
    grouped = labels[order]
    starts = np.flatnonzero(np.diff(grouped, prepend=grouped[:1] - 1))
    rank = np.arange(len(order)) - np.repeat(starts, np.diff(np.append(starts, len(order))))
    return order[rank < samples]


def seen(visible: VisibilityTest, light_m: np.ndarray, light_normals: np.ndarray,
         positions_m: np.ndarray, normals: np.ndarray, texel_size_m: float) -> np.ndarray:
    """(r,) bool: whether each light at light_m (r, 3) m, on a surface of normal light_normals
    (r, 3), sees the texel at positions_m (r, 3) m of normal normals (r, 3); both ends
    LIFT_TEXELS texels off their surfaces."""
    lift_m = LIFT_TEXELS * float(texel_size_m)
    return np.asarray(visible(light_m + light_normals * lift_m, positions_m + normals * lift_m),
                      dtype=bool)


def visible_shares(visible: VisibilityTest, labels: np.ndarray, light_m: np.ndarray,
                   light_normals: np.ndarray, positions_m: np.ndarray, normals: np.ndarray,
                   weight: np.ndarray, key: np.ndarray, texel_size_m: float,
                   samples: int = SAMPLES) -> np.ndarray:
    """(k,) per light, the share of its sampled texels it sees, each texel weighted by
    weight (n,) (its area, its flux; 1 for a light whose samples weigh nothing).
    labels (n,) int index light_m, light_normals (k, 3); positions_m, normals (n, 3);
    key (n,) position hashes."""
    k = len(light_m)
    chosen = sampled(labels, key, samples)
    owner = labels[chosen]
    found = seen(visible, light_m[owner], light_normals[owner], positions_m[chosen],
                 normals[chosen], texel_size_m)
    total = np.bincount(owner, weights=weight[chosen], minlength=k)
    visible_weight = np.bincount(owner, weights=weight[chosen] * found, minlength=k)
    return np.where(total > 0.0, visible_weight / np.where(total > 0.0, total, 1.0), 1.0)


def landed_seen_share(visible: VisibilityTest, labels: np.ndarray, light_m: np.ndarray,
                      light_normals: np.ndarray, positions_m: np.ndarray, normals: np.ndarray,
                      sources: np.ndarray, texel_size_m: float) -> float:
    """The share of the landed bounce light whose light sees the texel it left: sources (r,)
    int, the texel of each landing ray (estimate.Landing.sources, drawn by flux), each
    tested against its cluster's light (labels (n,) index light_m, light_normals (k, 3));
    1 where none landed. The texel area weighs roofs and ground that light nothing; this
    weighs what the bounce light lights."""
    if len(sources) == 0:
        return 1.0
    owner = labels[sources]
    return float(np.mean(seen(visible, light_m[owner], light_normals[owner],
                              positions_m[sources], normals[sources], texel_size_m)))


def blind_summary(shares: np.ndarray, area_m2: np.ndarray) -> dict:
    """What visible_shares says of a bake: blind_area_share, the share of the texel area
    held by lights that see less than BLIND of their texels; median_visible_share, the
    area-weighted median of the lights' shares. shares (k,), area_m2 (k,) each cluster's
    texel area."""
    area_m2 = np.asarray(area_m2, dtype=np.float64)
    total = float(area_m2.sum())
    if total <= 0.0 or len(shares) == 0:
        return {"blind_area_share": 0.0, "median_visible_share": 1.0}
    order = np.argsort(shares, kind="stable")
    cumulative = np.cumsum(area_m2[order])
    median = float(shares[order][np.searchsorted(cumulative, 0.5 * total)])
    return {"blind_area_share": float(area_m2[shares < BLIND].sum() / total),
            "median_visible_share": median}
