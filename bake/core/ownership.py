"""Which texels a re-bake leaves alone. Pure NumPy, no bpy.

A generated light the artist kept (marked, moved, re-coloured, re-powered) or deleted owns
the surface it was baked from: its *source*, the texels of its cluster. Each bake records,
per cluster, how far its texels lay from its light's plane and direction and where they
were (cluster_sources); a re-bake drops the new texels that fall on an owned source
(claimed_texels), so a kept light is never doubled and a deleted one stays deleted.
The source is where the light was baked from, not where the light stands now: an artist
who moves a kept light across the room has moved that bounce on purpose, and the re-bake
does not put it back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .estimate import position_hash
from .matching import MatchLimits
from .spatial import NEIGHBOURS, CellIndex


MAX_SEEDS = 262144
"""At most this many texel positions recorded per bake (3 MiB of float32): beyond it each
cluster records a share of its texels in proportion, chosen by position hash."""


TURN_MARGIN = 0.01
"""Added to a source's own turn (1 - cos; about a degree at 45 degrees): its texels of the
largest turn match still when its record, in float32, rounds their normals or its own."""


@dataclass(frozen=True)
class ClusterSources:
    """What a re-bake needs to find each cluster's texels again (claimed_texels).

    depth_m : (k,) m, the farthest of its texels off its light's plane.
    turn : (k,), the largest 1 - n.d between a texel's normal n and its light's direction d
        (0: all facing the light's way, 2: one facing the opposite way).
    seeds_m : k arrays (m_i, 3) float32 m, the positions of (up to MAX_SEEDS in all of) its
        texels; empty for a cluster of one texel, whose light's position is its texel.
    """

    depth_m: np.ndarray
    turn: np.ndarray
    seeds_m: list


def cluster_sources(positions_m: np.ndarray, normals: np.ndarray, labels: np.ndarray,
                    light_positions_m: np.ndarray, light_directions: np.ndarray,
                    max_seeds: int = MAX_SEEDS) -> ClusterSources:
    """The records of k clusters: positions_m, normals (n, 3) texels (metres, unit; the frame
    of light_positions_m), labels (n,) int the light of each, light_positions_m,
    light_directions (k, 3). Adaptive clusters are not held to the thesis's limits (a
    cluster of a ribbed roof holds texels facing 45 degrees either side of its light), and
    no ball round its light describes a cluster's shape: the records hold both."""
    k = len(light_positions_m)
    depth_m, turn = np.zeros(k), np.zeros(k)
    labels = np.asarray(labels, dtype=np.int64)
    positions_m = np.asarray(positions_m, dtype=np.float64)
    if not (k and len(labels)):
        return ClusterSources(depth_m, turn, [np.zeros((0, 3), np.float32)] * k)
    towards = np.asarray(light_directions, dtype=np.float64)[labels]
    offset_m = positions_m - light_positions_m[labels]
    np.maximum.at(depth_m, labels, np.abs(np.einsum("ij,ij->i", offset_m, towards)))
    np.maximum.at(turn, labels, 1.0 - np.einsum("ij,ij->i", normals, towards))
    counts = np.bincount(labels, minlength=k)
    keep = (counts if len(labels) <= max_seeds
            else np.ceil(counts * (max_seeds / len(labels))).astype(np.int64))
    order = np.lexsort((position_hash(positions_m), labels))
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rank = np.arange(len(labels)) - starts[labels[order]]
    chosen = order[rank < keep[labels[order]]]
    seeds = positions_m[chosen].astype(np.float32)
    kept = np.minimum(keep, counts)
    ends = np.cumsum(kept)
    seeds_m = [seeds[end - taken:end] if count > 1 else seeds[:0]
               for end, taken, count in zip(ends.tolist(), kept.tolist(), counts.tolist())]
    return ClusterSources(depth_m, turn, seeds_m)


@dataclass(frozen=True)
class Sources:
    """The previous bake's sources of one sun and bounce, as claimed_texels takes them.

    positions_m, normals : (k, 3) where each light was baked from, and which way it faced.
    radius_m : (k,) m its farthest texel; area_m2 : (k,) m² its texels' surface area (0
    where a record has none); depth_m, turn, seeds_m : as ClusterSources (zeros and empty
    arrays where a record has none); owned : (k,) bool, kept, edited or deleted lights'.
    """

    positions_m: np.ndarray
    normals: np.ndarray
    radius_m: np.ndarray
    area_m2: np.ndarray
    depth_m: np.ndarray
    turn: np.ndarray
    seeds_m: list
    owned: np.ndarray


def claimed_texels(positions_m: np.ndarray, normals: np.ndarray, sources: Sources,
                   limits: MatchLimits, texel_size_m: float) -> np.ndarray:
    """Mask (n,) bool of the texels positions_m, normals (n, 3) (metres, unit) whose source
    is owned by a kept or deleted light.

    A texel matches a source off its plane by no more than the plane-depth limit or the
    source's own depth plus one texel, and turned from its normal by no more than the
    direction limit or the source's own turn plus TURN_MARGIN, whichever is larger. Of the
    sources it matches, it belongs to the one with the nearest recorded texel (seed),
    within one texel plus the seeds' spacing (the square root of the source's area per
    seed): an unchanged level gets its kept clusters back texel by texel. A record without
    seeds (a cluster of one texel, or a file baked before they were recorded) has its
    light's position as its one seed, within its radius plus one texel: the nearest
    matching source, as in the thesis's aggregation.
    """
    n = len(positions_m)
    owned = np.asarray(sources.owned, dtype=bool)
    if n == 0 or len(owned) == 0 or not owned.any():
        return np.zeros(n, dtype=bool)
    seeds, reach_m = [], np.empty(len(owned))
    for source, found in enumerate(sources.seeds_m):
        if len(found):
            seeds.append(np.asarray(found, dtype=np.float64))
            reach_m[source] = texel_size_m + np.sqrt(max(float(sources.area_m2[source]), 0.0)
                                                     / len(found))
        else:
            seeds.append(sources.positions_m[source][None, :])
            reach_m[source] = float(sources.radius_m[source]) + texel_size_m
    seed_source = np.repeat(np.arange(len(owned)), [len(found) for found in seeds])
    seeds_m = np.concatenate(seeds)
    depth_m = np.maximum(limits.depth_m, np.asarray(sources.depth_m, dtype=np.float64)
                         + texel_size_m)
    turn = np.maximum(limits.direction, np.asarray(sources.turn, dtype=np.float64)
                      + TURN_MARGIN)
    farthest_m = float(reach_m.max())
    # The texels within reach of an owned source's seeds; each is then given to the source
    # of its nearest matching seed, whoever owns that.
    index = CellIndex(positions_m, max(farthest_m, texel_size_m))
    candidate = np.zeros(n, dtype=bool)
    for source in np.flatnonzero(owned):
        span_m = float(np.linalg.norm(seeds[source] - sources.positions_m[source],
                                      axis=1).max()) + reach_m[source]
        candidate[index.order[index.indices_near(sources.positions_m[source], span_m)]] = True
    candidates = np.flatnonzero(candidate)
    rivals = _Rivals(sources, seeds_m, seed_source, reach_m, depth_m, turn)
    # Most texels lie within two texels of a seed; the few farther (on surfaces the sun
    # grazes, where texels lie far apart) look again among the seeds of longer reach.
    near_m = 2.0 * texel_size_m
    winner = rivals.nearest(positions_m[candidates], normals[candidates],
                            np.arange(len(seeds_m)), near_m)
    far = reach_m[seed_source] > near_m
    if far.any() and farthest_m > near_m:
        again = winner < 0
        winner[again] = rivals.nearest(positions_m[candidates[again]],
                                       normals[candidates[again]], np.flatnonzero(far),
                                       farthest_m)
    claimed = np.zeros(n, dtype=bool)
    claimed[candidates[winner >= 0]] = owned[winner[winner >= 0]]
    return claimed


@dataclass(frozen=True)
class _Rivals:
    """The previous bake's seeds, for claimed_texels: seeds_m (s, 3) m of sources
    seed_source (s,), reach_m, depth_m, turn (k,) the sources' limits."""

    sources: Sources
    seeds_m: np.ndarray
    seed_source: np.ndarray
    reach_m: np.ndarray
    depth_m: np.ndarray
    turn: np.ndarray

    def nearest(self, points_m: np.ndarray, normals: np.ndarray, seeds: np.ndarray,
                cell_m: float) -> np.ndarray:
        """(p,) int64, the source of each point's nearest matching seed among `seeds`
        (indices) within cell_m of it (and its source's reach), or -1: each point is compared
        with the seeds of its own cell of edge cell_m and the 26 round it."""
        best_source = np.full(len(points_m), -1, dtype=np.int64)
        if len(points_m) == 0 or len(seeds) == 0:
            return best_source
        best_distance2 = np.full(len(points_m), np.inf)
        index = CellIndex(self.seeds_m[seeds], cell_m)
        for offset in NEIGHBOURS:
            point, nearby = index.pairs_near(points_m, offset)
            if len(point) == 0:
                continue
            seed = seeds[index.order[nearby]]
            source = self.seed_source[seed]
            offset_m = points_m[point] - self.seeds_m[seed]
            distance2 = np.einsum("ij,ij->i", offset_m, offset_m)
            facing = self.sources.normals[source]
            off_plane_m = np.einsum("ij,ij->i", points_m[point]
                                    - self.sources.positions_m[source], facing)
            valid = ((distance2 <= np.minimum(self.reach_m[source], cell_m) ** 2)
                     & (np.abs(off_plane_m) <= self.depth_m[source])
                     & (1.0 - np.einsum("ij,ij->i", normals[point], facing)
                        <= self.turn[source]))
            point, source, distance2 = point[valid], source[valid], distance2[valid]
            # Nearest first; ties to the lower source, whatever the order of the points.
            ranked = np.lexsort((source, distance2, point))
            point, source, distance2 = point[ranked], source[ranked], distance2[ranked]
            head = np.ones(len(point), dtype=bool)
            head[1:] = point[1:] != point[:-1]
            point, source, distance2 = point[head], source[head], distance2[head]
            better = ((distance2 < best_distance2[point])
                      | ((distance2 == best_distance2[point]) & (source < best_source[point])))
            best_distance2[point[better]] = distance2[better]
            best_source[point[better]] = source[better]
        return best_source


def unclaimed(texels, sources: Sources | None, limits: MatchLimits, texel_size_m: float):
    """(the texels without those whose source a kept or deleted light owns, how many were
    dropped). texels : a ReflectiveShadowMap or bounce.BounceTexels (positions_m, normals
    (n, 3) and without(mask)); sources None: nothing is owned."""
    if sources is None or len(texels.positions_m) == 0:
        return texels, 0
    owned = claimed_texels(texels.positions_m, texels.normals, sources, limits, texel_size_m)
    return texels.without(owned), int(owned.sum())
