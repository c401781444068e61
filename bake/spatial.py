"""A uniform grid over points, so a neighbourhood query touches 27 cells, not every point.

The thesis indexes its spotlights in an octree whose cells are the distance limit; a hashed
uniform grid with the same cell size answers the same radius query with one sort up front.
No bpy here.
"""

from __future__ import annotations

import numpy as np

_NEIGHBOUR_OFFSETS = np.array(
    [(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)], dtype=np.int64)


class UniformGrid:
    """Points bucketed into cubic cells of edge `cell_size_m`.

    points_m : ndarray, shape (n, 3), metres. Coordinates are taken relative to the points'
    minimum corner, so cell indices stay small however far the scene is from the origin.
    """

    def __init__(self, points_m: np.ndarray, cell_size_m: float):
        if not cell_size_m > 0.0 or not np.isfinite(cell_size_m):
            raise ValueError(f"cell size must be a positive finite number, got {cell_size_m!r}")
        points_m = np.asarray(points_m, dtype=np.float64)
        self.cell_size_m = float(cell_size_m)
        self.origin_m = points_m.min(axis=0) if len(points_m) else np.zeros(3)
        cells = self._cell_of(points_m)
        # One cell of margin on every side so that neighbour keys never wrap around.
        self._dims = cells.max(axis=0) + 3 if len(points_m) else np.ones(3, dtype=np.int64)
        keys = self._key(cells)
        self._order = np.argsort(keys, kind="stable")
        self._sorted_keys = keys[self._order]

    def _cell_of(self, points_m: np.ndarray) -> np.ndarray:
        return np.floor((points_m - self.origin_m) / self.cell_size_m).astype(np.int64) + 1

    def _key(self, cells: np.ndarray) -> np.ndarray:
        return (cells[..., 0] * self._dims[1] + cells[..., 1]) * self._dims[2] + cells[..., 2]

    def candidates(self, point_m: np.ndarray) -> np.ndarray:
        """Indices (ascending) of every point within one cell of `point_m`'s cell, shape (m,).

        Includes every point closer than cell_size_m to point_m (and some farther ones).
        """
        cell = self._cell_of(np.asarray(point_m, dtype=np.float64)[None, :])[0]
        neighbours = cell[None, :] + _NEIGHBOUR_OFFSETS
        inside = np.all((neighbours >= 0) & (neighbours < self._dims), axis=1)
        keys = np.unique(self._key(neighbours[inside]))
        starts = np.searchsorted(self._sorted_keys, keys, side="left")
        stops = np.searchsorted(self._sorted_keys, keys, side="right")
        ranges = [self._order[a:b] for a, b in zip(starts, stops) if b > a]
        if not ranges:
            return np.empty(0, dtype=np.int64)
        return np.sort(np.concatenate(ranges))
