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

from .matching import MatchLimits
from .spatial import CellIndex


def claimed_texels(positions_m: np.ndarray, normals: np.ndarray, source_positions_m: np.ndarray,
                   source_normals: np.ndarray, source_radius_m: np.ndarray, owned: np.ndarray,
                   limits: MatchLimits, texel_size_m: float) -> np.ndarray:
    """Mask (n,) bool of the texels whose source is owned by a kept or deleted light.

    positions_m, normals : (n, 3) texels (metres, unit). source_* : (k, 3), (k, 3), (k,) for
    every light of the previous bake; owned : (k,) bool, the ones the re-bake must leave.
    As in the thesis's aggregation, a texel belongs to the closest source that matches it:
    within the source's radius plus one texel, within the plane-depth limit of its plane and
    the direction limit of its normal. So the previous clusters are recovered texel by
    texel, and a kept light's neighbours keep their own texels.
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
    for source, (centre, normal, radius) in enumerate(zip(source_positions_m, source_normals,
                                                          reach)):
        near = index.indices_near(centre, float(radius))
        offset = ordered_positions[near] - centre
        distance2 = np.einsum("ij,ij->i", offset, offset)
        closer = ((distance2 <= radius * radius)
                  & (np.abs(offset @ normal) < limits.depth_m)
                  & (1.0 - ordered_normals[near] @ normal < limits.direction)
                  & (distance2 < best_distance2[near]))
        best_distance2[near[closer]] = distance2[closer]
        best_source[near[closer]] = source
    claimed = np.zeros(n, dtype=bool)
    found = best_source >= 0
    claimed[index.order[found]] = np.asarray(owned, dtype=bool)[best_source[found]]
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
