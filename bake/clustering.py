"""Cluster reflective spotlights into aggregate lights (Orsvärn 2014, sections 3.3-3.4).

Pure NumPy, no bpy. Two modes:
  * "thesis": sampler refinement (appendix B) then aggregation of every texel into its
    closest matching sampler;
  * "texel": one light per texel, the reference the thesis compares against.
Both are deterministic for a given texel order and conserve flux exactly: a light's flux is
the sum of its texels' flux.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .matching import MatchLimits, chromaticity, match_mask
from .spatial import UniformGrid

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
    """

    positions_m: np.ndarray
    directions: np.ndarray
    flux_w: np.ndarray
    texel_count: np.ndarray
    area_m2: np.ndarray
    labels: np.ndarray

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
    # A cluster's normals all lie within the direction limit of its sampler, so their sum
    # cannot vanish; the fallback (the first texel's normal) only guards degenerate input.
    first_normal = normals[np.unique(labels, return_index=True)[1]] if k else normals[:0]
    return AggregateLights(
        positions_m=sums[:, 0:3] / count[:, None],
        directions=_normalised(sums[:, 3:6], first_normal),
        flux_w=sums[:, 6:9],
        texel_count=count.astype(np.int64),
        area_m2=sums[:, 9],
        labels=labels,
    )


def _sampler_of(indices: np.ndarray, positions_m: np.ndarray, normals: np.ndarray,
                flux_w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Aggregate spotlight data of a set of texels: (mean position, unit direction, chroma)."""
    position = positions_m[indices].mean(axis=0)
    direction = _normalised(normals[indices].sum(axis=0), normals[indices[0]])
    chroma = chromaticity(flux_w[indices].sum(axis=0))
    return position, direction, chroma


def thesis_labels(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                  limits: MatchLimits, progress: ProgressCallback | None = None) -> np.ndarray:
    """Cluster labels (n,) int64 by the thesis's sampler refinement and aggregation.

    Refinement (appendix B): the first unused texel seeds a sampler; while the aggregate of
    the sampler's unused matches has more unused matches than the sampler, it replaces the
    sampler. The final matches are marked used and their aggregate becomes a sampler.
    Aggregation (3.4): every texel joins its closest matching sampler. The aggregate of a
    sampler's matches need not match all of them again; a texel that matches no final
    sampler stays with the sampler that claimed it during refinement, so none is lost.
    """
    n = len(positions_m)
    chroma = chromaticity(flux_w)
    grid = UniformGrid(positions_m, limits.distance_m)
    used = np.zeros(n, dtype=bool)
    owner = np.full(n, -1, dtype=np.int64)
    samplers: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def unused_matches(sampler):
        position, direction, color = sampler
        near = grid.candidates(position)
        near = near[~used[near]]
        ok = match_mask(position, direction, color, positions_m[near], normals[near],
                        chroma[near], limits)
        return near[ok]

    seed = 0
    done = 0
    while seed < n:
        if used[seed]:
            seed += 1
            continue
        current = (positions_m[seed], normals[seed], chroma[seed])
        matches = unused_matches(current)  # contains the seed itself: all four tests are 0
        while True:
            test = _sampler_of(matches, positions_m, normals, flux_w)
            test_matches = unused_matches(test)
            if len(test_matches) <= len(matches):
                break
            matches = test_matches
        samplers.append(_sampler_of(matches, positions_m, normals, flux_w))
        owner[matches] = len(samplers) - 1
        used[matches] = True
        done += len(matches)
        if progress is not None:
            progress(0.5 * done / n)

    # Aggregation: closest matching sampler, ties to the earlier sampler.
    best_distance2 = np.full(n, np.inf)
    labels = owner.copy()
    for index, (position, direction, color) in enumerate(samplers):
        near = grid.candidates(position)
        ok = match_mask(position, direction, color, positions_m[near], normals[near],
                        chroma[near], limits)
        near = near[ok]
        offset = positions_m[near] - position
        distance2 = np.einsum("ij,ij->i", offset, offset)
        closer = distance2 < best_distance2[near]
        best_distance2[near[closer]] = distance2[closer]
        labels[near[closer]] = index
        if progress is not None and index % 64 == 0:
            progress(0.5 + 0.5 * index / len(samplers))
    # Samplers that every texel left for a closer one emit nothing: renumber compactly.
    _, compact = np.unique(labels, return_inverse=True)
    return compact.astype(np.int64)


def cluster(positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
            area_m2: np.ndarray, mode: str = "thesis", limits: MatchLimits = MatchLimits(),
            progress: ProgressCallback | None = None) -> AggregateLights:
    """Cluster texels into aggregate lights.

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
    if n and np.prod(np.ptp(positions_m, axis=0) / limits.distance_m + 3.0) > 2.0 ** 62:
        raise ValueError(f"the texels span too many distance limits ({limits.distance_m:g} m) "
                         "for the spatial index; raise the distance limit")
    if n and np.max(np.abs(np.einsum("ij,ij->i", normals, normals) - 1.0)) > 1e-3:
        raise ValueError("normals must be unit vectors")
    if n == 0:
        return aggregate(np.empty(0, dtype=np.int64), positions_m, normals, flux_w, area_m2)
    if mode == "texel":
        labels = np.arange(n, dtype=np.int64)
    else:
        labels = thesis_labels(positions_m, normals, flux_w, limits, progress)
    if progress is not None:
        progress(1.0)
    return aggregate(labels, positions_m, normals, flux_w, area_m2)
