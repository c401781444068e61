"""Which texels a re-bake leaves alone, and which lights need shadows. Pure NumPy, no bpy.

A generated light the artist kept (marked, moved, re-coloured, re-powered) or deleted owns
the surface it was baked from: its *source*, the texels nearest to the cluster's mean
position on the cluster's plane. A re-bake drops the new texels that fall on an owned
source, so a kept light is never doubled and a deleted one stays deleted.
The source is where the light was baked from, not where the light stands now: an artist
who moves a kept light across the room has moved that bounce on purpose, and the re-bake
does not put it back.
"""

from __future__ import annotations

import numpy as np

from .estimate import position_hash
from .matching import MatchLimits
from .spatial import CellIndex


def source_extents(positions_m: np.ndarray, normals: np.ndarray, labels: np.ndarray,
                   light_positions_m: np.ndarray, light_directions: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """How far each cluster's own texels lie from its light's plane and direction, recorded
    with its source so that a re-bake finds those texels again (claimed_texels).

    positions_m, normals : (n, 3) texels (metres, unit; the frame of light_positions_m);
    labels : (n,) int, the light of each texel; light_positions_m, light_directions : (k, 3).
    Returns depth_m (k,) metres, the farthest texel off its light's plane, and turn (k,),
    the largest 1 - n.d between a texel's normal n and its light's direction d (0: all
    facing the light's way, 2: one facing the opposite way). Adaptive clusters are not held
    to the thesis's limits: a cluster of a ribbed roof holds texels facing 45 degrees either
    side of its light.
    """
    k = len(light_positions_m)
    depth_m, turn = np.zeros(k), np.zeros(k)
    labels = np.asarray(labels, dtype=np.int64)
    if k and len(labels):
        towards = np.asarray(light_directions, dtype=np.float64)[labels]
        offset_m = np.asarray(positions_m, dtype=np.float64) - light_positions_m[labels]
        np.maximum.at(depth_m, labels, np.abs(np.einsum("ij,ij->i", offset_m, towards)))
        np.maximum.at(turn, labels, 1.0 - np.einsum("ij,ij->i", normals, towards))
    return depth_m, turn


def claimed_texels(positions_m: np.ndarray, normals: np.ndarray, area_m2: np.ndarray,
                   source_positions_m: np.ndarray, source_normals: np.ndarray,
                   source_radius_m: np.ndarray, source_depth_m: np.ndarray,
                   source_turn: np.ndarray, source_area_m2: np.ndarray, owned: np.ndarray,
                   limits: MatchLimits, texel_size_m: float) -> np.ndarray:
    """Mask (n,) bool of the texels whose source is owned by a kept or deleted light.

    positions_m, normals : (n, 3) texels (metres, unit); area_m2 : (n,) their surface areas.
    source_* : (k, 3), (k, 3), (k,) m, (k,) m, (k,), (k,) m² for every light of the previous
    bake: where it was baked from, its radius, its texels' depth off its plane and turn from
    its direction (source_extents), their surface area (0 where a record has none); owned :
    (k,) bool, the ones the re-bake must leave.

    A texel matches a source within the source's radius plus one texel, off its plane by no
    more than the plane-depth limit or the source's own depth plus one texel, and turned from
    its normal by no more than the direction limit or the source's own turn, whichever is
    larger. As in the thesis's aggregation, a texel belongs to the closest source it matches,
    so a kept light's neighbours keep their own texels. An adaptive cluster is no ball round
    its light, though: where an owned source's texels so found cover less surface than its
    cluster did, it also takes the matching texels nearest to it (ties by position hash)
    until they do, to the nearest texel. Surface area, unlike flux, stays the same when the sun changes; the
    kept light carries what it carries, and its texels are not baked a second time.
    """
    n = len(positions_m)
    if n == 0 or len(source_positions_m) == 0 or not np.any(owned):
        return np.zeros(n, dtype=bool)
    reach = np.asarray(source_radius_m, dtype=np.float64) + texel_size_m
    index = CellIndex(positions_m, max(float(reach.max()), texel_size_m))
    ordered_positions = positions_m[index.order]
    ordered_normals = normals[index.order]
    best_distance2 = np.full(n, np.inf)  # sorted order
    best_source = np.full(n, -1, dtype=np.int64)
    depth_m = np.maximum(limits.depth_m, np.asarray(source_depth_m, dtype=np.float64)
                         + texel_size_m)
    turn = np.maximum(limits.direction, np.asarray(source_turn, dtype=np.float64))
    for source, (centre, normal, radius) in enumerate(zip(source_positions_m, source_normals,
                                                          reach)):
        near = index.indices_near(centre, float(radius))
        offset = ordered_positions[near] - centre
        distance2 = np.einsum("ij,ij->i", offset, offset)
        closer = ((distance2 <= radius * radius)
                  & (np.abs(offset @ normal) <= depth_m[source])
                  & (1.0 - ordered_normals[near] @ normal <= turn[source])
                  & (distance2 < best_distance2[near]))
        best_distance2[near[closer]] = distance2[closer]
        best_source[near[closer]] = source
    owned = np.asarray(owned, dtype=bool)
    taken = np.zeros(n, dtype=bool)  # sorted order
    found = best_source >= 0
    taken[found] = owned[best_source[found]]
    ordered_area_m2 = np.asarray(area_m2, dtype=np.float64)[index.order]
    recorded_m2 = np.asarray(source_area_m2, dtype=np.float64)
    short_m2 = recorded_m2 - np.bincount(best_source[found], weights=ordered_area_m2[found],
                                         minlength=len(owned))
    key = position_hash(ordered_positions)
    # Short by more than the records' float32 rounding.
    for source in np.flatnonzero(owned & (short_m2 > 1e-5 * recorded_m2)):
        centre, normal, wanted_m2 = (source_positions_m[source], source_normals[source],
                                     short_m2[source])
        radius = float(reach[source])
        near = index.indices_near(centre, radius)
        offset = ordered_positions[near] - centre
        distance2 = np.einsum("ij,ij->i", offset, offset)
        free = ((distance2 <= radius * radius) & ~taken[near]
                & (np.abs(offset @ normal) <= depth_m[source])
                & (1.0 - ordered_normals[near] @ normal <= turn[source]))
        near, distance2 = near[free], distance2[free]
        ranked = near[np.lexsort((key[near], distance2))]
        # Nearest first, each texel of which at least half is wanted.
        areas_m2 = ordered_area_m2[ranked]
        halfway_m2 = np.cumsum(areas_m2) - 0.5 * areas_m2
        taken[ranked[:int(np.searchsorted(halfway_m2, wanted_m2))]] = True
    claimed = np.zeros(n, dtype=bool)
    claimed[index.order] = taken
    return claimed



def lights_needing_shadows(light_positions_m: np.ndarray, light_directions: np.ndarray,
                           labels: np.ndarray, positions_m: np.ndarray, reach_m: float,
                           clearance_m: float) -> np.ndarray:
    """Mask (k,) bool: lights with lit geometry of other clusters in front of them.

    A light can only be shadowed by geometry in its front hemisphere. Where the RSM shows no
    surface of another cluster within reach_m in front of a light (farther than clearance_m
    from its plane), nothing the sun lights can occlude it, and a shadow would cost render
    time for nothing. Unlit geometry (walls in shade) is not in the RSM, so the test is a
    heuristic: it errs towards shadows off in dark interiors' far corners.
    light_*: (k, 3); labels : (n,) cluster of each texel; positions_m : (n, 3).
    """
    k = len(light_positions_m)
    needs = np.zeros(k, dtype=bool)
    if k == 0 or len(positions_m) == 0:
        return needs
    index = CellIndex(positions_m, reach_m)
    ordered_positions, ordered_labels = positions_m[index.order], labels[index.order]
    for light in range(k):
        centre, direction = light_positions_m[light], light_directions[light]
        # Slices in turn, so that a light stops at the first occluder it finds.
        for start, stop in index.slices_near(centre, reach_m):
            offset = ordered_positions[start:stop] - centre
            ahead = ((offset @ direction > clearance_m)
                     & (np.einsum("ij,ij->i", offset, offset) < reach_m * reach_m)
                     & (ordered_labels[start:stop] != light))
            if ahead.any():
                needs[light] = True
                break
    return needs
