"""Live's draft clustering: the texels of each world-aligned cube and facing make one light.

Pure NumPy, no bpy. A draft has to come back while the sun is still being dragged, and its
cost is per light: the thesis's sampler refinement takes about 0.2 ms a cluster and writing a
light into Blender about 0.1-0.2 ms (docs/performance.md, "Live"). So a draft holds at most
DRAFT_LIGHTS lights, whatever the level's size, and finds them in one pass over the texels
(a sort of integer keys) instead of a loop over clusters.

The cubes are fixed in the level's frame (the RSM's render origin, which the level's bounds
set), not in the sun's view: a turn of the sun changes which texels a cube holds, not where
the cubes are. The texels themselves are samples of the sun's view and move with it, so the
lights still move a little from draft to draft (docs/performance.md, "Live").

Each light then stands on its cluster's texel nearest the cluster's mean (solve, as the
adaptive mode's do), not at the mean, which a cube can put inside a wall.
"""

from __future__ import annotations

import math

import numpy as np

DRAFT_LIGHTS = 128
"""At most this many lights in a draft of one sun, whatever the level's size."""

CUBE_GROWTH = math.sqrt(2.0)
"""A cube edge that leaves more than the draft's lights is grown by this factor until it
leaves few enough; the edges are the distance limit times its powers, so a small change of
the lit area leaves the cubes where they were."""

GRID_PHASE = 0.381966
"""The cubes' corners sit this fraction of an edge off the render origin (1 - 1/golden
ratio): levels put floors and walls on whole and half metres, and a surface lying on a
cube's face would split into two rows of lights along float rounding."""

LAYER_FRACTION = 0.5
"""Along the way a texel faces, its cube is cut into layers of this fraction of an edge, so
parallel surfaces nearer than an edge part (the floors of a building's storeys, a floor
inside and the roof over it): at RSM 64 the storeys level's draft went from 87% error
(energy 0.13) with whole cubes to 55% (1.11), docs/performance.md, "Live"."""


def facing(normals: np.ndarray) -> np.ndarray:
    """(n,) int64 in 0..5, which way each unit normal (n, 3) faces most: 2 x its largest
    axis, plus 1 where that component is negative."""
    axis = np.argmax(np.abs(normals), axis=1)
    negative = normals[np.arange(len(normals)), axis] < 0.0
    return 2 * axis + negative


def grid_labels(local_m: np.ndarray, normals: np.ndarray, cube_m: float,
                max_lights: int = DRAFT_LIGHTS) -> np.ndarray:
    """Labels (n,) int64, 0..k-1 with every value used: texels share a label when they face
    one way (facing) and lie in one layer (LAYER_FRACTION) of one cube.

    local_m : (n, 3) m, texel positions relative to a fixed origin of the level.
    normals : (n, 3) unit.
    cube_m : the smallest cube edge, m (the clustering's distance limit); grown by
        CUBE_GROWTH until at most max_lights labels are left, or one cube holds every texel.
    Labels are numbered in the cubes' key order, so the same lit cubes give the same lights.
    """
    n = len(local_m)
    if n == 0:
        return np.empty(0, dtype=np.int64)
    if not (cube_m > 0.0 and math.isfinite(cube_m)):
        raise ValueError(f"the cube edge must be positive, got {cube_m!r}")
    if max_lights < 1:
        raise ValueError(f"a draft needs at least one light, got {max_lights}")
    faces = facing(normals)
    # Each texel's coordinates in cube units: along its facing axis in layers.
    scale = np.ones((n, 3))
    scale[np.arange(n), faces // 2] = 1.0 / LAYER_FRACTION
    local_m = local_m * scale
    span_m = float(np.max(np.ptp(local_m, axis=0)))
    edge_m = cube_m
    while True:
        labels, count = _cube_labels(local_m, faces, edge_m)
        if count <= max_lights or edge_m > 2.0 * span_m:
            return labels
        edge_m *= CUBE_GROWTH


def _cube_labels(local_m: np.ndarray, faces: np.ndarray, edge_m: float
                 ) -> tuple[np.ndarray, int]:
    """(labels (n,), how many) of the cubes of edge edge_m and the facings (n,)."""
    cells = np.floor(local_m / edge_m - GRID_PHASE).astype(np.int64)
    cells -= cells.min(axis=0)
    extent = cells.max(axis=0) + 1
    if float(np.prod(extent.astype(np.float64))) * 6.0 < 2.0 ** 62:
        # One integer per (cube, facing): one sort of n integers.
        keys = ((cells[:, 0] * extent[1] + cells[:, 1]) * extent[2] + cells[:, 2]) * 6 + faces
        unique, labels = np.unique(keys, return_inverse=True)
    else:  # a level of more cubes than 64-bit keys hold: rows, in the same order
        unique, labels = np.unique(np.column_stack([cells, faces]), axis=0,
                                   return_inverse=True)
    return labels.astype(np.int64).ravel(), len(unique)
