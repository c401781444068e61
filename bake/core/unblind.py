"""Adaptive clusters whose light cannot see most of their texels get a light for the rest.

NumPy only; the rays go through a visibility test (landing.visibility_test). A cluster's
light stands on its anchor texel (refine.anchored). Where a cluster holds texels on two sides
of a wall, or a roof and the floor below it, that light sends both sides' flux from one of
them: a dark interior gets the sunlit outside's light, or loses its own. After the adaptive
splits, each light is tested against a sample of its texels (visibility.visible_shares); in
a cluster whose light sees less than visibility.BLIND of their area, every texel is tested,
and those it cannot see become a cluster of their own, anchored among them. The budget
holds: the adaptive run is taken at one light fewer for each such cluster
(refine.Splits.labels_within), at most MAX_SHARE of the budget.
"""

from __future__ import annotations

import numpy as np

from . import visibility
from .clustering import AggregateLights
from .decisions import Decision

MAX_SHARE = 0.1
"""At most this share of the light budget goes to blind clusters' unseen texels."""


def blind(visible, lights: AggregateLights, positions_m, normals, area_m2, key,
          texel_size_m: float) -> np.ndarray:
    """(k,) bool: the lights that see less than visibility.BLIND of their sampled texels'
    area. lights.labels (n,) index them; positions_m, normals (n, 3) m in the test's frame;
    area_m2 (n,); key (n,) position hashes."""
    shares = visibility.visible_shares(visible, lights.labels, lights.positions_m,
                                       lights.directions, positions_m, normals, area_m2, key,
                                       texel_size_m)
    return shares < visibility.BLIND


def split_unseen(visible, lights: AggregateLights, chosen: np.ndarray, positions_m,
                 normals, texel_size_m: float) -> tuple[np.ndarray, int]:
    """(labels (n,) int64, clusters split): the texels of the lights `chosen` (indices)
    that their light does not see, each light's as one new cluster numbered from k."""
    labels = lights.labels.copy()
    members = np.flatnonzero(np.isin(labels, chosen))
    owner = labels[members]
    seen = visibility.seen(visible, lights.positions_m[owner], lights.directions[owner],
                           positions_m[members], normals[members], texel_size_m)
    k, split = lights.count, 0
    for light in np.asarray(chosen, dtype=np.int64):
        mine = owner == light
        unseen = members[mine & ~seen]
        if 0 < len(unseen) < int(mine.sum()):
            labels[unseen] = k
            k += 1
            split += 1
    return labels, split


def decision(split: int, blind_before: int, lights: int, sun_name: str) -> Decision:
    """What the pass did, for the report."""
    if blind_before == 0:
        return Decision("blind lights", "none", "every light sees most of its patch",
                        {"blind": 0, "split": 0, "lights": lights, "sun": sun_name})
    return Decision(
        "blind lights", f"{split} of {blind_before} given a second light",
        "a light that cannot see most of its patch would light the far side of a wall with "
        "the near side's light", {"blind": blind_before, "split": split, "lights": lights,
                                  "sun": sun_name})
