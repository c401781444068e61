"""Connected surfaces of the sun's view, where an adaptive bake starts from. NumPy, no bpy.

Two texels side by side in the reflective shadow map lie on one surface when each lies
within CONTINUOUS_TEXELS of the other's plane and their normals turn less than TURN_COS
apart; the surfaces are the connected components of that relation over the map's image.
A floor seen through a window or a façade's openings is then a surface apart from the roof
and the ground around it, though all face up: the adaptive mode's splits by spread
(refine._split) weigh a small interior against a large roof by flux and would keep them in
one cluster, whose light sits on the roof.
"""

from __future__ import annotations

import numpy as np

from . import reach

CONTINUOUS_TEXELS = 0.5
"""Neighbours lie on one surface if each is within this many texel edges of the other's
plane."""
TURN_COS = 0.5
"""...and their normals are less than 60 degrees apart."""
SURFACE_SHARE = 0.5
"""At most this share of the light budget goes to starting clusters of their own; the rest
is left to the splits."""
MIN_FLUX_SHARE = reach.NEGLIGIBLE_SHARE
"""A surface of its own carries at least this share of a light's mean flux (flux / budget):
a lesser one's light would be merged into its neighbours' (reach.py)."""
MIN_BUDGET = 32
"""Below this budget a run starts as without surfaces: half of a handful of lights would
leave the splits too few (and surfaces and the six normal axes could exceed the budget)."""


def components(pixel_index: np.ndarray, image_shape: tuple[int, int], positions_m: np.ndarray,
               normals: np.ndarray, texel_size_m: float) -> np.ndarray:
    """(n,) int64 surface of each texel, numbered from 0 by its smallest texel index.
    pixel_index (n,) each texel's row-major pixel in the image of image_shape (h, w);
    positions_m, normals (n, 3)."""
    n = len(pixel_index)
    h, w = image_shape
    texel_at = np.full(h * w, -1, dtype=np.int64)
    texel_at[pixel_index] = np.arange(n)
    grid = texel_at.reshape(h, w)
    pairs = [np.stack([grid[:, :-1].ravel(), grid[:, 1:].ravel()], axis=1),
             np.stack([grid[:-1, :].ravel(), grid[1:, :].ravel()], axis=1)]
    a, b = np.concatenate(pairs).T
    present = (a >= 0) & (b >= 0)
    a, b = a[present], b[present]
    offset = positions_m[b] - positions_m[a]
    limit = CONTINUOUS_TEXELS * float(texel_size_m)
    joined = ((np.abs(np.einsum("ij,ij->i", offset, normals[a])) < limit)
              & (np.abs(np.einsum("ij,ij->i", offset, normals[b])) < limit)
              & (np.einsum("ij,ij->i", normals[a], normals[b]) > TURN_COS))
    return _connected(n, a[joined], b[joined])


def _connected(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) int64 component of each of n nodes joined by the edges (a, b): each node's
    smallest member, renumbered from 0 (hooking roots to the smaller, then path halving)."""
    parent = np.arange(n)
    while True:
        root_a, root_b = parent[a], parent[b]
        low, high = np.minimum(root_a, root_b), np.maximum(root_a, root_b)
        apart = low != high
        if not apart.any():
            break
        np.minimum.at(parent, high[apart], low[apart])
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
    _, numbered = np.unique(parent, return_inverse=True)
    return numbered.astype(np.int64)


def initial_labels(surface: np.ndarray, normals: np.ndarray, weight: np.ndarray,
                   flux_w: np.ndarray, budget: int) -> np.ndarray | None:
    """(n,) int64 starting clusters of an adaptive run: the surfaces that weigh most (up to
    SURFACE_SHARE of the budget, only those with weight and at least MIN_FLUX_SHARE of a
    light's mean flux), each a cluster of its own; the other texels one cluster per dominant
    normal axis and sign, as refine starts without surfaces. None below MIN_BUDGET.
    surface (n,) from components; weight (n,) what each texel's light matters for (the
    landing rays that left it); flux_w (n,) W."""
    if budget < MIN_BUDGET:
        return None
    count = int(surface.max()) + 1 if len(surface) else 0
    weighs = np.bincount(surface, weights=weight, minlength=count)
    flux = np.bincount(surface, weights=flux_w, minlength=count)
    enough = (weighs > 0.0) & (flux >= MIN_FLUX_SHARE * flux.sum() / budget)
    order = np.lexsort((np.arange(count), -weighs))
    kept = order[enough[order]][:int(SURFACE_SHARE * budget)]
    rank = np.full(count, -1, dtype=np.int64)
    rank[kept] = np.arange(len(kept))
    own = rank[surface]
    bucket = _buckets(normals, np.where(own >= 0, 0.0, flux_w),
                      MIN_FLUX_SHARE * flux.sum() / budget)
    labels = np.where(own >= 0, own, len(kept) + bucket)
    _, labels = np.unique(labels, return_inverse=True)
    return labels.astype(np.int64)


def _buckets(normals: np.ndarray, flux_w: np.ndarray, least_w: float) -> np.ndarray:
    """(n,) the dominant normal axis and sign of each texel (0..5), those of a bucket whose
    texels' flux_w (n,) W is under least_w given to the bucket of the most flux: a sliver
    of texels left over by the surfaces makes no light of its own."""
    axis = np.argmax(np.abs(normals), axis=1)
    bucket = 2 * axis + (normals[np.arange(len(normals)), axis] < 0.0)
    flux = np.bincount(bucket, weights=flux_w, minlength=6)
    return np.where(flux[bucket] < least_w, int(np.argmax(flux)), bucket)
