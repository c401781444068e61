"""Cluster reflective spotlights into aggregate lights (Orsvärn 2014, sections 3.3-3.4).

Pure NumPy, no bpy. Two modes:
  * "thesis": sampler refinement (appendix B) then aggregation of every texel into its
    closest matching sampler;
  * "texel": one light per texel, the reference the thesis compares against.
Both are deterministic for a given texel order and conserve flux exactly: a light's flux is
the sum of its texels' flux.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .matching import MatchLimits, chromaticity, match_mask
from .spatial import CellIndex

MODES = ("thesis", "texel")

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


def _normalised(vectors: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.where(length > 1e-12, vectors / np.where(length > 1e-12, length, 1.0), fallback)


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


class _SortedTexels:
    """The texels sorted by cell, laid out so that one matrix product tests a whole slice.

    Each texel's row is [p, n, c, |p|², |c|²] (p position, n normal, c chroma). For a
    sampler (p_s, n_s, c_s) the product with four weight columns gives
        |p|² - 2 p.p_s   (< distance² - |p_s|²)
        p.n_s            (within depth of p_s.n_s)
        n.n_s            (> 1 - direction)
        |c|² - 2 c.c_s   (< colour² - |c_s|²)
    so the four thesis tests become two comparisons against per-column bounds.
    """

    def __init__(self, positions_m, normals, flux_w, limits: MatchLimits):
        # Distances expand as |p|² - 2 p.p_s + |p_s|²: taken about the texels' centre, the
        # cancellation is relative to the level's size, not to its distance from the origin.
        if len(positions_m):
            positions_m = positions_m - positions_m.mean(axis=0)
        # Cells of half the distance limit: a query reads about 2.5 x 2.5 cells instead of
        # 3 x 3 per layer, so fewer candidates fail the distance test.
        self.index = CellIndex(positions_m, limits.distance_m / 2.0)
        order = self.index.order
        n = len(order)
        # Feature-major layouts (k, n): the per-query product, comparisons and masked sums
        # run along contiguous rows, several times faster than over (n, k) rows of 9-11.
        self.summands = np.empty((9, n))    # [position | normal | flux] per texel, sorted
        np.take(positions_m.T, order, axis=1, out=self.summands[0:3])
        np.take(normals.T, order, axis=1, out=self.summands[3:6])
        np.take(flux_w.T, order, axis=1, out=self.summands[6:9])
        length = np.sqrt(np.einsum("ij,ij->j", self.summands[6:9], self.summands[6:9]))
        chroma = np.divide(self.summands[6:9], length, out=np.zeros((3, n)), where=length > 0)
        self.features = np.empty((11, n))   # [position | normal | chroma | |p|² | |c|²]
        self.features[0:6] = self.summands[0:6]
        self.features[6:9] = chroma
        self.features[9] = np.einsum("ij,ij->j", self.summands[0:3], self.summands[0:3])
        self.features[10] = np.einsum("ij,ij->j", chroma, chroma)
        self.limits = limits

    def texel_sampler(self, at: int):
        """A single texel as a sampler: (position, direction, chroma)."""
        return self.summands[0:3, at], self.summands[3:6, at], self.features[6:9, at]

    @staticmethod
    def sampler_of(sums: np.ndarray, count: int, fallback_normal: np.ndarray):
        """Aggregate of matched texels from their sums (9,) [sum p, sum n, sum flux]: (mean
        position, normalised normal sum, chroma of the summed flux)."""
        # Three-element vectors: Python arithmetic beats NumPy's per-call cost here.
        nx, ny, nz, fr, fg, fb = sums[3:9].tolist()
        normal_length = math.sqrt(nx * nx + ny * ny + nz * nz)
        direction = (np.array([nx, ny, nz]) / normal_length if normal_length > 1e-12
                     else fallback_normal)
        flux_length = math.sqrt(fr * fr + fg * fg + fb * fb)
        chroma = (np.array([fr, fg, fb]) / flux_length if flux_length > 0.0 else np.zeros(3))
        return sums[0:3] / count, direction, chroma

    def _weights_and_bounds(self, sampler):
        position, direction, chroma = sampler
        limits = self.limits
        weights = np.zeros((4, 11))
        weights[0, 0:3] = -2.0 * position
        weights[0, 9] = 1.0
        weights[1, 0:3] = direction
        weights[2, 3:6] = direction
        weights[3, 6:9] = -2.0 * chroma
        weights[3, 10] = 1.0
        depth = position @ direction
        lower = np.array([-np.inf, depth - limits.depth_m, 1.0 - limits.direction, -np.inf])
        upper = np.array([limits.distance_m ** 2 - position @ position, depth + limits.depth_m,
                          np.inf, limits.color ** 2 - chroma @ chroma])
        return weights, lower, upper

    def matches(self, sampler, skip: np.ndarray | None = None, want_sums: bool = True):
        """The texels that match `sampler`: sorted indices (m,), their squared distances
        (m,) in m², and (with want_sums) their sums (9,) of position, normal and flux.
        Texels flagged in `skip` (n,) bool are left out."""
        weights, lower, upper = self._weights_and_bounds(sampler)
        position2 = sampler[0] @ sampler[0]
        found, distances = [], []
        sums = np.zeros(9)
        for start, stop in self.index.slices_near(sampler[0], self.limits.distance_m):
            dots = weights @ self.features[:, start:stop]
            ok = dots[0] < upper[0]
            ok &= dots[1] > lower[1]
            ok &= dots[1] < upper[1]
            ok &= dots[2] > lower[2]
            ok &= dots[3] < upper[3]
            if skip is not None:
                ok &= ~skip[start:stop]
            hits = np.flatnonzero(ok)
            if len(hits) == 0:
                continue
            if want_sums:
                # Summing through the mask reads the slice in place instead of gathering.
                sums += self.summands[:, start:stop] @ ok.astype(np.float64)
            found.append(hits + start)
            distances.append(dots[0, hits] + position2)
        if not found:
            return np.empty(0, dtype=np.int64), np.empty(0), sums
        return np.concatenate(found), np.concatenate(distances), sums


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


def thesis_labels(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                  limits: MatchLimits, progress: ProgressCallback | None = None) -> np.ndarray:
    """Cluster labels (n,) int64 by the thesis's method; see thesis_label_steps."""
    return drain(thesis_label_steps(positions_m, normals, flux_w, limits), progress)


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

    seed, done = 0, 0
    while True:
        seed = _next_unused(used_input, seed)
        if seed >= n:
            break
        at = rank[seed]
        seed_normal = texels.summands[3:6, at]
        # The seed matches itself (all four tests are 0), so no match set is empty.
        matches, _, sums = texels.matches(texels.texel_sampler(at), skip=used)
        while True:
            test = texels.sampler_of(sums, len(matches), seed_normal)
            test_matches, _, test_sums = texels.matches(test, skip=used)
            if len(test_matches) <= len(matches):
                break
            matches, sums = test_matches, test_sums
        samplers.append(texels.sampler_of(sums, len(matches), seed_normal))
        owner[matches] = len(samplers) - 1
        used[matches] = True
        used_input[order[matches]] = True
        done += len(matches)
        yield 0.5 * done / n

    # Aggregation: closest matching sampler, ties to the earlier sampler.
    best_distance2 = np.full(n, np.inf)
    labels = owner
    for number, sampler in enumerate(samplers):
        near, distance2, _ = texels.matches(sampler, want_sums=False)
        closer = distance2 < best_distance2[near]
        best_distance2[near[closer]] = distance2[closer]
        labels[near[closer]] = number
        if number % 64 == 0:
            yield 0.5 + 0.5 * number / len(samplers)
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
                  limits: MatchLimits = MatchLimits()):
    """Generator: yields the fraction done (0..1) as it goes, returns AggregateLights.

    A caller that stops iterating (closes the generator) cancels at no cost.

    positions_m : (n, 3) float, metres; pass them relative to a local origin for scenes far
        from the world origin (float64 keeps millimetres at 10^5 m either way).
    normals : (n, 3) unit vectors facing the light source.
    flux_w : (n, 3) reflected flux, W per RGB channel, finite and non-negative.
    area_m2 : (n,) surface area per texel, m².
    mode : "thesis" or "texel" (one light per texel).
    """
    positions_m = np.asarray(positions_m, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    flux_w = np.asarray(flux_w, dtype=np.float64)
    area_m2 = np.asarray(area_m2, dtype=np.float64)
    n = len(positions_m)
    if mode not in MODES:
        raise ValueError(f"unknown clustering mode {mode!r}; expected one of {', '.join(MODES)}")
    for name, arr, shape in (("positions_m", positions_m, (n, 3)), ("normals", normals, (n, 3)),
                             ("flux_w", flux_w, (n, 3)), ("area_m2", area_m2, (n,))):
        if arr.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or infinite values")
    if np.any(flux_w < 0.0):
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
    else:
        labels = yield from thesis_label_steps(positions_m, normals, flux_w, limits)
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
