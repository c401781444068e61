"""A sorted cell index over points: a radius query becomes a few contiguous slices.

The thesis indexes its spotlights in an octree whose cells are the distance limit. Here the
points are sorted once by cell (x, then y, then z), so the cells of one (x, y) column that a
query needs are one contiguous run, and runs of neighbouring columns often join. The caller
sorts its own arrays by `order` and computes on slices (views, no copies). No bpy here.
"""

from __future__ import annotations

import math

import numpy as np

NEIGHBOURS = np.stack(np.meshgrid(*[(-1, 0, 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
"""(27, 3) int: a cell's own offset and its 26 neighbours'. Over them a query meets every
indexed point within one cell edge of it (CellIndex.pairs_near)."""


class CellIndex:
    """Points bucketed into cubic cells of edge `cell_size_m`, sorted by cell.

    points_m : ndarray, shape (n, 3), metres. Cells are counted from the points' minimum
    corner, so indices stay small however far the scene is from the origin.
    order : ndarray, shape (n,), the original index of each point in sorted order.
    """

    def __init__(self, points_m: np.ndarray, cell_size_m: float):
        if not (np.isfinite(cell_size_m) and cell_size_m > 0.0):
            raise ValueError(f"cell size must be a positive finite number, got {cell_size_m!r}")
        points_m = np.asarray(points_m, dtype=np.float64)
        self.cell_size_m = float(cell_size_m)
        self.origin_m = points_m.min(axis=0) if len(points_m) else np.zeros(3)
        cells = self._cells(points_m)
        self._dims = (cells.max(axis=0) + 1) if len(points_m) else np.ones(3, dtype=np.int64)
        keys = self._key(cells)
        self.order = np.argsort(keys, kind="stable")
        self._sorted_keys = keys[self.order]
        self._origin = tuple(float(value) for value in self.origin_m)
        self._dim_list = tuple(int(value) for value in self._dims)
        self._patterns: dict[tuple[int, int, int], np.ndarray] = {}

    def _cells(self, points_m: np.ndarray) -> np.ndarray:
        return np.floor((points_m - self.origin_m) / self.cell_size_m).astype(np.int64)

    def _key(self, cells: np.ndarray) -> np.ndarray:
        return (cells[..., 0] * self._dims[1] + cells[..., 1]) * self._dims[2] + cells[..., 2]

    def slices_near(self, point_m: np.ndarray, radius_m: float,
                    max_gap: int = 2048) -> list[tuple[int, int]]:
        """Sorted-order ranges [start, stop) that hold every point within radius_m of point_m
        (and some farther ones). Ranges are ascending and do not overlap. Ranges less than
        `max_gap` points apart are joined: reading a few extra points costs less than
        another slice."""
        # A query touches a few dozen columns: plain Python arithmetic on them costs less
        # than NumPy's per-call overhead, and two searchsorted calls find all their runs.
        cell = self.cell_size_m
        lx, ly, lz = ((float(point_m[axis]) - float(self.origin_m[axis])) / cell
                      for axis in range(3))
        reach = radius_m / cell
        nx, ny, nz = (int(d) for d in self._dims)
        x0, x1 = max(int(math.floor(lx - reach)), 0), min(int(math.floor(lx + reach)), nx - 1)
        y0, y1 = max(int(math.floor(ly - reach)), 0), min(int(math.floor(ly + reach)), ny - 1)
        z0, z1 = max(int(math.floor(lz - reach)), 0), min(int(math.floor(lz + reach)), nz - 1)
        if x1 < x0 or y1 < y0 or z1 < z0:
            return []
        reach2 = reach * reach
        firsts = []
        for cx in range(x0, x1 + 1):
            gap_x = max(cx - lx, lx - (cx + 1), 0.0)
            for cy in range(y0, y1 + 1):
                gap_y = max(cy - ly, ly - (cy + 1), 0.0)
                if gap_x * gap_x + gap_y * gap_y <= reach2:  # column within the radius
                    firsts.append((cx * ny + cy) * nz)
        if not firsts:
            return []
        column = np.array(firsts, dtype=np.int64)
        starts = np.searchsorted(self._sorted_keys, column + z0, side="left").tolist()
        stops = np.searchsorted(self._sorted_keys, column + z1, side="right").tolist()
        ranges: list[tuple[int, int]] = []
        for start, stop in zip(starts, stops):
            if stop <= start:
                continue
            if ranges and start - ranges[-1][1] <= max_gap:
                ranges[-1] = (ranges[-1][0], stop)
            else:
                ranges.append((start, stop))
        return ranges

    def indices_near(self, point_m, radius_m: float) -> np.ndarray:
        """Sorted-order indices (m,) int64, ascending, of every point in the cells of the cube
        of half-side radius_m about point_m (3 floats): every point within radius_m, and
        some farther."""
        cell = self.cell_size_m
        ox, oy, oz = self._origin
        nx, ny, nz = self._dim_list
        lx, ly, lz = ((point_m[0] - ox) / cell, (point_m[1] - oy) / cell,
                      (point_m[2] - oz) / cell)
        reach = radius_m / cell
        x0, x1 = max(math.floor(lx - reach), 0), min(math.floor(lx + reach), nx - 1)
        y0, y1 = max(math.floor(ly - reach), 0), min(math.floor(ly + reach), ny - 1)
        z0, z1 = max(math.floor(lz - reach), 0), min(math.floor(lz + reach), nz - 1)
        if x1 < x0 or y1 < y0 or z1 < z0:
            return np.empty(0, dtype=np.int64)
        # Both ends of every column run of the cube around the radius, from a cached
        # pattern of key offsets: one NumPy call instead of a loop over columns. Culling
        # the square's corner columns would cost more per query than testing their points
        # (a quarter more at most) afterwards.
        shape = (x1 - x0 + 1, y1 - y0 + 1, z1 - z0 + 1)
        pattern = self._patterns.get(shape)
        if pattern is None:
            columns = ((np.arange(shape[0])[:, None] * ny + np.arange(shape[1])) * nz).ravel()
            # Keys are integers: a column's run ends before its last cell's key + 1.
            pattern = self._patterns[shape] = np.concatenate((columns, columns + shape[2]))
        edges = np.searchsorted(self._sorted_keys, pattern + ((x0 * ny + y0) * nz + z0))
        half = len(pattern) // 2
        starts = edges[:half]
        lengths = edges[half:] - starts
        total = int(lengths.sum())
        if total == 0:
            return np.empty(0, dtype=np.int64)
        # Concatenated ranges [start, start + length) without a Python loop: a running count
        # shifted by each range's start less the points before it.
        return np.arange(total) + np.repeat(starts + lengths - np.cumsum(lengths), lengths)

    def pairs_near(self, points_m: np.ndarray,
                   offset=(0, 0, 0)) -> tuple[np.ndarray, np.ndarray]:
        """Every (query, indexed point) pair of the query points_m (q, 3) m with the indexed
        points in the cell `offset` (3 ints) cells from the query's own: (query rows (p,),
        sorted-order indices (p,)), both int64. Over the 27 NEIGHBOURS a query meets every
        indexed point within one cell edge of it, and some farther."""
        cells = self._cells(np.asarray(points_m, dtype=np.float64)) + np.asarray(offset)
        inside = np.all((cells >= 0) & (cells < self._dims), axis=1)
        rows = np.flatnonzero(inside)
        keys = self._key(cells[rows])
        starts = np.searchsorted(self._sorted_keys, keys, side="left")
        lengths = np.searchsorted(self._sorted_keys, keys, side="right") - starts
        total = int(lengths.sum())
        if total == 0:
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
        return (np.repeat(rows, lengths),
                np.arange(total) + np.repeat(starts + lengths - np.cumsum(lengths), lengths))
