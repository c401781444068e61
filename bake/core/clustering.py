"""Cluster reflective spotlights into aggregate lights (Orsvärn 2014, sections 3.3-3.4).

Pure NumPy, no bpy. Three modes:
  * "thesis": sampler refinement (appendix B) then aggregation of every texel into its
    closest matching sampler;
  * "texel": one light per texel, the reference the thesis compares against;
  * "draft": Live's drafts, at most grid_clustering.DRAFT_LIGHTS lights from the cubes of a
    world-aligned grid (grid_clustering.py).
All are deterministic for a given texel order and conserve flux exactly: a light's flux is
the sum of its texels' flux.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import grid_clustering
from .matching import MatchLimits, chromaticity, match_mask
from .spatial import CellIndex

MODES = ("thesis", "texel", "draft")

ProgressCallback = Callable[[float], None]
"""Called with the fraction done, 0..1; may raise to cancel."""


@dataclass(frozen=True)
class AggregateLights:
    """Aggregate lights, one row each.

    positions_m : (k, 3) float64, metres, the mean of the cluster's texel positions.
    directions : (k, 3) float64, unit, the normalised sum of the texels' normals.
    flux_w : (k, 3) float64, W per RGB channel, the sum of the texels' flux.
    texel_count : (k,) int64.
    area_m2 : (k,) float64, summed surface area of the cluster's texels.
    labels : (n,) int64, the light each input texel went to.
    radius_m : (k,) float64, metres, the farthest texel's distance from the light's position.
    """

    positions_m: np.ndarray
    directions: np.ndarray
    flux_w: np.ndarray
    texel_count: np.ndarray
    area_m2: np.ndarray
    labels: np.ndarray
    radius_m: np.ndarray

    def shifted(self, offset_m: np.ndarray) -> "AggregateLights":
        """The same lights moved by offset_m (3,), metres."""
        return AggregateLights(self.positions_m + offset_m, self.directions, self.flux_w,
                               self.texel_count, self.area_m2, self.labels, self.radius_m)

    @property
    def count(self) -> int:
        return len(self.positions_m)


def aggregate(labels: np.ndarray, positions_m: np.ndarray, normals: np.ndarray,
              flux_w: np.ndarray, area_m2: np.ndarray) -> AggregateLights:
    """Sum texels into lights by label (thesis section 3.4).

    labels : (n,) int, values 0..k-1 with every value used. Other arrays as in cluster().
    """
    labels = np.asarray(labels, dtype=np.int64)
    k = int(labels.max()) + 1 if len(labels) else 0
    count = np.bincount(labels, minlength=k)
    sums = np.empty((k, 10))
    stacked = np.hstack([positions_m, normals, flux_w, area_m2[:, None]])
    for column in range(10):
        sums[:, column] = np.bincount(labels, weights=stacked[:, column], minlength=k)
    directions = sums[:, 3:6].copy()
    length = np.linalg.norm(directions, axis=1)
    # A cluster's normals all lie within the direction limit of its sampler, so their sum
    # cannot vanish; a degenerate cluster (opposed normals, given labels) takes the normal
    # of its first texel.
    for row in np.flatnonzero(length <= 1e-12):
        directions[row] = normals[np.flatnonzero(labels == row)[0]]
        length[row] = 1.0
    means = sums[:, 0:3] / np.maximum(count, 1)[:, None]
    radius = np.zeros(k)
    if k:
        offset = positions_m - means[labels]
        np.maximum.at(radius, labels, np.sqrt(np.einsum("ij,ij->i", offset, offset)))
    return AggregateLights(
        positions_m=means,
        radius_m=radius,
        directions=directions / length[:, None],
        flux_w=sums[:, 6:9],
        texel_count=count.astype(np.int64),
        area_m2=sums[:, 9],
        labels=labels,
    )


Sampler = tuple
"""A sampler as nine floats: position (m, about the texels' centre), unit direction, chroma."""


class _SortedTexels:
    """The texels sorted by cell, laid out so that one matrix product tests a whole block.

    Each texel's column holds [p, n, c, |p|², |c|², 1, flux] (p position, n normal, c
    chroma; 15 rows). For a sampler (p_s, n_s, c_s) the product of five weight rows with the
    first twelve gives, less their bounds (the weights of the constant row),
        |p|² - 2 p.p_s   (< distance² - |p_s|²)
        p.n_s, -p.n_s    (< p_s.n_s + depth, < depth - p_s.n_s)
        -n.n_s           (< direction - 1)
        |c|² - 2 c.c_s   (< colour² - |c_s|²)
    so the four thesis tests become one sign test of five rows, and one product of all
    fifteen rows with the match mask sums the matches' positions, normals, count and flux.
    """

    def __init__(self, positions_m, normals, flux_w, limits: MatchLimits):
        # Distances expand as |p|² - 2 p.p_s + |p_s|²: taken about the texels' centre, the
        # cancellation is relative to the level's size, not to its distance from the origin.
        if len(positions_m):
            positions_m = positions_m - positions_m.mean(axis=0)
        # Cells of half the distance limit: a block's cells overhang its ball less.
        self.index = CellIndex(positions_m, limits.distance_m / 2.0)
        order = self.index.order
        n = len(order)
        # Feature-major (15, n): the product, comparison and masked sums run along
        # contiguous rows, several times faster than over (n, 15) rows.
        self.rows = np.empty((15, n))
        np.take(positions_m.T, order, axis=1, out=self.rows[0:3])
        np.take(normals.T, order, axis=1, out=self.rows[3:6])
        np.take(flux_w.T, order, axis=1, out=self.rows[12:15])
        flux = self.rows[12:15]
        length = np.sqrt(np.einsum("ij,ij->j", flux, flux))
        np.divide(flux, length, out=self.rows[6:9], where=length > 0)
        self.rows[6:9, length <= 0] = 0.0
        self.rows[9] = np.einsum("ij,ij->j", self.rows[0:3], self.rows[0:3])
        self.rows[10] = np.einsum("ij,ij->j", self.rows[6:9], self.rows[6:9])
        self.rows[11] = 1.0
        self.limits = limits

    def texel_sampler(self, at: int) -> Sampler:
        """A single texel (sorted index `at`) as a sampler."""
        return tuple(self.rows[0:9, at].tolist())

    @staticmethod
    def sampler_of(sums: list, fallback_normal: tuple) -> Sampler:
        """The aggregate of matched texels from their row sums (15 floats): mean position,
        normalised normal sum (or fallback_normal (3 floats) if it vanishes), chroma of the
        summed flux."""
        # Three-element vectors: Python arithmetic beats NumPy's per-call cost here.
        sx, sy, sz, nx, ny, nz = sums[0:6]
        count = sums[11]
        fr, fg, fb = sums[12:15]
        normal_length = math.sqrt(nx * nx + ny * ny + nz * nz)
        direction = ((nx / normal_length, ny / normal_length, nz / normal_length)
                     if normal_length > 1e-12 else fallback_normal)
        flux_length = math.sqrt(fr * fr + fg * fg + fb * fb)
        chroma = ((fr / flux_length, fg / flux_length, fb / flux_length)
                  if flux_length > 0.0 else (0.0, 0.0, 0.0))
        return (sx / count, sy / count, sz / count) + direction + chroma

    def _weights(self, sampler: Sampler):
        """(5, 12) weights and |p_s|²: a texel matches when every row of
        weights @ rows[0:12] is negative (see the class docstring)."""
        px, py, pz, dx, dy, dz, cr, cg, cb = sampler
        limits = self.limits
        depth = px * dx + py * dy + pz * dz
        position2 = px * px + py * py + pz * pz
        weights = np.array([
            [-2.0 * px, -2.0 * py, -2.0 * pz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
             position2 - limits.distance_m ** 2],
            [dx, dy, dz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -depth - limits.depth_m],
            [-dx, -dy, -dz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, depth - limits.depth_m],
            [0.0, 0.0, 0.0, -dx, -dy, -dz, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0 - limits.direction],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0 * cr, -2.0 * cg, -2.0 * cb, 0.0, 1.0,
             (cr * cr + cg * cg + cb * cb) - limits.color ** 2]])
        return weights, position2

    def block_near(self, centre: Sampler, radius_m: float,
                   used: np.ndarray | None = None) -> "_Block":
        """The texels within radius_m of the position of `centre`, copied into one
        contiguous block, less those flagged in `used` (n,) bool, sorted order."""
        cx, cy, cz = centre[0:3]
        candidates = indices = self.index.indices_near((cx, cy, cz), radius_m)
        if used is not None:
            indices = indices[~used[indices]]
        if len(indices) > BALL_FILTER_MIN:
            # Only the ball: the cube's corners would be tested by every query of the block.
            position = self.rows[0:3].take(indices, axis=1)
            distance2 = self.rows[9].take(indices) - 2.0 * (
                cx * position[0] + cy * position[1] + cz * position[2])
            indices = indices[distance2 <= radius_m * radius_m - (cx * cx + cy * cy + cz * cz)]
        return _Block(cx, cy, cz, radius_m, self.rows.take(indices, axis=1), indices,
                      candidates)

    def match_mask(self, sampler: Sampler, block: "_Block") -> tuple[np.ndarray, list]:
        """Which texels of `block` match `sampler` (the block must cover its distance
        limit): mask (m,) bool, and the matches' row sums (15 floats; the twelfth is
        their count)."""
        weights, _ = self._weights(sampler)
        ok = np.less(weights @ block.rows[0:12], 0.0).all(axis=0)
        return ok, (block.rows @ ok.astype(np.float64)).tolist()

    def matches(self, sampler: Sampler, candidates: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
        """Every texel, used or not, that matches `sampler`: sorted indices (m,) and squared
        distances (m,), m². `candidates` (sorted indices) must hold every texel within the
        distance limit if given; else the index finds them."""
        indices = (self.index.indices_near(sampler, self.limits.distance_m)
                   if candidates is None else candidates)
        weights, position2 = self._weights(sampler)
        dots = weights @ self.rows[0:12].take(indices, axis=1)
        hits = np.flatnonzero(np.less(dots, 0.0).all(axis=0))
        # The first row less its bound is |p - p_s|² - distance².
        return indices[hits], dots[0, hits] + self.limits.distance_m ** 2


@dataclass(frozen=True)
class _Block:
    """The texels of _SortedTexels within radius_m of (x, y, z), less the ones used when
    the block was made: rows (15, m) as _SortedTexels.rows, indices (m,) their sorted-order
    indices; candidates: the sorted indices of every texel, used or not, of the cells the
    block was cut from (every texel within radius_m among them)."""

    x: float
    y: float
    z: float
    radius_m: float
    rows: np.ndarray
    indices: np.ndarray
    candidates: np.ndarray

    def covers(self, sampler: Sampler, radius_m: float) -> bool:
        """Whether every texel within radius_m of the sampler's position is in the block."""
        dx, dy, dz = sampler[0] - self.x, sampler[1] - self.y, sampler[2] - self.z
        return math.sqrt(dx * dx + dy * dy + dz * dz) + radius_m <= self.radius_m


BALL_FILTER_MIN = 4096
"""Blocks of more candidates than this keep only the ball (about half of the cube's cells
hold texels outside it); smaller ones cost less to test whole than to filter."""
BLOCK_REACH = 1.5
"""A seed's refinement copies the unused texels within this many distance limits of the
seed once; its test samplers (means of matches, which drift little) are matched within that
block until one leaves it. One copy per seed costs less than a cell search per test
sampler."""


def _next_unused(used: np.ndarray, start: int, chunk: int = 4096) -> int:
    """First index >= start with used False, or len(used); reads `used` in chunks."""
    n = len(used)
    while start < n:
        window = used[start:start + chunk]
        free = np.flatnonzero(~window)
        if len(free):
            return start + int(free[0])
        start += chunk
    return n


def drain(steps, progress: ProgressCallback | None):
    """Run a step generator to its end, passing each fraction to progress; its result."""
    while True:
        try:
            fraction = next(steps)
        except StopIteration as finished:
            return finished.value
        if progress is not None:
            progress(fraction)


def thesis_label_steps(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                       limits: MatchLimits):
    """Generator: yields the fraction done (0..1) after each sampler, returns the labels.

    Labels (n,) int64 by the thesis's sampler refinement and aggregation.

    Refinement (appendix B): the first unused texel (in input order) seeds a sampler; while
    the aggregate of the sampler's unused matches has more unused matches than the sampler,
    it replaces the sampler. The final matches are marked used and their aggregate becomes
    a sampler. Aggregation (3.4): every texel joins its closest matching sampler. The
    aggregate of a sampler's matches need not match all of them again; a texel that matches
    no final sampler stays with the sampler that claimed it during refinement, so none is
    lost.
    """
    n = len(positions_m)
    texels = _SortedTexels(positions_m, normals, flux_w, limits)
    order = texels.index.order
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    used = np.zeros(n, dtype=bool)        # sorted order
    used_input = np.zeros(n, dtype=bool)  # input order, for finding the next seed
    owner = np.full(n, -1, dtype=np.int64)
    samplers = []

    # Aggregation (closest matching sampler, ties to the earlier one) needs only the
    # samplers, which are final once made: each updates the texels' closest as it is made.
    best_distance2 = np.full(n, np.inf)
    closest = np.full(n, -1, dtype=np.int64)
    distance_m = limits.distance_m
    reach_m = BLOCK_REACH * distance_m
    seed, done = 0, 0
    while True:
        seed = _next_unused(used_input, seed)
        if seed >= n:
            break
        at = int(rank[seed])
        # The seed matches itself (all four tests are 0), so no match set is empty.
        sampler = texels.texel_sampler(at)
        seed_normal = sampler[3:6]
        block = texels.block_near(sampler, reach_m, used)
        mask, sums = texels.match_mask(sampler, block)
        matches = block.indices[mask]
        while True:
            test = texels.sampler_of(sums, seed_normal)
            if not block.covers(test, distance_m):
                block = texels.block_near(test, reach_m, used)
            mask, test_sums = texels.match_mask(test, block)
            if test_sums[11] <= sums[11]:
                break
            matches, sums = block.indices[mask], test_sums
        sampler = texels.sampler_of(sums, seed_normal)
        number = len(samplers)
        samplers.append(sampler)
        owner[matches] = number
        used[matches] = True
        used_input[order[matches]] = True
        # A small block's cells usually hold the final sampler's whole distance limit too:
        # testing their few extra texels costs less than another search of the index.
        reuse = len(block.candidates) <= BALL_FILTER_MIN and block.covers(sampler, distance_m)
        near, distance2 = texels.matches(sampler, block.candidates if reuse else None)
        closer = distance2 < best_distance2[near]
        best_distance2[near[closer]] = distance2[closer]
        closest[near[closer]] = number
        done += len(matches)
        yield done / n
    # A texel that matches no final sampler stays with the one that claimed it.
    labels = np.where(closest >= 0, closest, owner)
    # Samplers that every texel left for a closer one emit nothing: renumber compactly,
    # keeping the samplers' order, and return to input order.
    kept = np.bincount(labels, minlength=len(samplers)) > 0
    compact = (np.cumsum(kept) - 1)[labels]
    result = np.empty(n, dtype=np.int64)
    result[order] = compact
    return result


def cluster(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
            area_m2: np.ndarray, mode: str = "thesis", limits: MatchLimits = MatchLimits(),
            progress: ProgressCallback | None = None) -> AggregateLights:
    """Cluster texels into aggregate lights; see cluster_steps for the arguments."""
    return drain(cluster_steps(positions_m, normals, flux_w, area_m2, mode, limits), progress)


def cluster_steps(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                  area_m2: np.ndarray, mode: str = "thesis",
                  limits: MatchLimits = MatchLimits(),
                  colour_flux_w: np.ndarray | None = None):
    """Generator: yields the fraction done (0..1) as it goes, returns AggregateLights.

    A caller that stops iterating (closes the generator) cancels at no cost.

    positions_m : (n, 3) float, metres; pass them relative to a local origin for scenes far
        from the world origin (float64 keeps millimetres at 10^5 m either way).
    normals : (n, 3) unit vectors facing the light source.
    flux_w : (n, 3) reflected flux, W per RGB channel, finite and non-negative.
    area_m2 : (n,) surface area per texel, m².
    mode : "thesis", "texel" (one light per texel) or "draft" (grid_clustering: cubes of
        at least the distance limit, at most DRAFT_LIGHTS lights).
    colour_flux_w : (n, 3) the flux the colour test sees (a texture-smoothed one, say);
        None: flux_w. The lights always carry flux_w.
    """
    positions_m = np.asarray(positions_m, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    flux_w = np.asarray(flux_w, dtype=np.float64)
    area_m2 = np.asarray(area_m2, dtype=np.float64)
    colour_flux_w = (flux_w if colour_flux_w is None
                     else np.asarray(colour_flux_w, dtype=np.float64))
    n = len(positions_m)
    if mode not in MODES:
        raise ValueError(f"unknown clustering mode {mode!r}; expected one of {', '.join(MODES)}")
    for name, arr, shape in (("positions_m", positions_m, (n, 3)), ("normals", normals, (n, 3)),
                             ("flux_w", flux_w, (n, 3)), ("area_m2", area_m2, (n,)),
                             ("colour_flux_w", colour_flux_w, (n, 3))):
        if arr.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or infinite values")
    if np.any(flux_w < 0.0) or np.any(colour_flux_w < 0.0):
        raise ValueError("flux_w must be non-negative")
    # Finite values can still overflow once summed into a light (1e308 W, say).
    for name, arr in (("positions_m", positions_m), ("flux_w", flux_w), ("area_m2", area_m2)):
        with np.errstate(over="ignore"):
            total = arr.sum(axis=0)
        if not np.all(np.isfinite(total)):
            raise ValueError(f"{name} is too large to sum into lights")
    # The cell index's keys count cells of half the distance limit.
    if n and np.prod(2.0 * np.ptp(positions_m, axis=0) / limits.distance_m + 3.0) > 2.0 ** 62:
        raise ValueError(f"the texels span too many distance limits ({limits.distance_m:g} m) "
                         "for the spatial index; raise the distance limit")
    if n and np.max(np.abs(np.einsum("ij,ij->i", normals, normals) - 1.0)) > 1e-3:
        raise ValueError("normals must be unit vectors")
    if n == 0:
        return aggregate(np.empty(0, dtype=np.int64), positions_m, normals, flux_w, area_m2)
    if mode == "texel":
        labels = np.arange(n, dtype=np.int64)
    elif mode == "draft":
        labels = grid_clustering.grid_labels(positions_m, normals, limits.distance_m,
                                             grid_clustering.DRAFT_LIGHTS)
    else:
        labels = yield from thesis_label_steps(positions_m, normals, colour_flux_w, limits)
    yield 1.0
    return aggregate(labels, positions_m, normals, flux_w, area_m2)


def merge_to_budget(lights: AggregateLights, positions_m: np.ndarray, normals: np.ndarray,
                    flux_w: np.ndarray, area_m2: np.ndarray, budget: int) -> AggregateLights:
    """At most `budget` lights: the weakest lights' texels join the nearest kept light.

    Lights are ranked by summed flux (W, all channels); the `budget` strongest stay. Each
    texel of a dropped light goes to the nearest kept light whose direction faces the same
    way (n . n_kept > 0), or the nearest kept light if none does. Flux is conserved exactly.
    Arrays as in cluster(); budget >= 1.
    """
    if budget < 1:
        raise ValueError(f"light budget must be at least 1, got {budget}")
    if lights.count <= budget:
        return lights
    strength = lights.flux_w.sum(axis=1)
    ranking = np.lexsort((np.arange(lights.count), -strength))  # ties: earlier light first
    kept = np.sort(ranking[:budget])
    is_kept = np.zeros(lights.count, dtype=bool)
    is_kept[kept] = True
    labels = lights.labels.copy()
    moving = np.flatnonzero(~is_kept[labels])
    kept_positions, kept_directions = lights.positions_m[kept], lights.directions[kept]
    chunk = max(1, 2_000_000 // max(len(kept), 1))  # bounds the (texels x kept) work array
    for start in range(0, len(moving), chunk):
        rows = moving[start:start + chunk]
        offset = positions_m[rows, None, :] - kept_positions[None, :, :]
        distance2 = np.einsum("ijk,ijk->ij", offset, offset)
        facing = normals[rows] @ kept_directions.T > 0.0
        penalised = np.where(facing, distance2, distance2 + 1e30)
        labels[rows] = kept[np.argmin(penalised, axis=1)]
    remap = np.full(lights.count, -1, dtype=np.int64)
    remap[kept] = np.arange(len(kept))
    return aggregate(remap[labels], positions_m, normals, flux_w, area_m2)
