"""Where the sun's bounce light lands: receivers found by ray casts from the lit texels.

The rays leave the texels as their reflected light does (estimate.landing_rays); every ray
that hits geometry within the level gives a receiver: the hit point, with the normal of the
surface it hit turned towards the light. These steer the adaptive mode's splits and the
bake's self-estimate (estimate.py). Without them both would judge the lights only at the lit
texels, which are not where the bounce light lands: in a room lit through a window the
receivers would be the roof and the sunlit patch, and the walls that the patch lights would
count for nothing. The rays are cast against the surfaces that render (rays.RayCaster;
bake/blender/surfaces.py in Blender).
"""

from __future__ import annotations

import numpy as np

from . import estimate, returning
from .rays import RayCaster, facing_rays

MAX_RAYS = 16384
"""At most this many rays per set of receivers (about 0.1-0.4 s of ray casts)."""


def visibility_test(surfaces: RayCaster, origin_m: np.ndarray):
    """A test (from_m (r, 3), to_m (r, 3)) -> (r,) bool, points relative to origin_m: True
    where no surface that renders stands between the two points (surfaces.offset_m short at
    each end). estimate.Landing.visible."""
    origin_m = np.asarray(origin_m, dtype=np.float64)

    def visible(from_m: np.ndarray, to_m: np.ndarray) -> np.ndarray:
        start = np.asarray(from_m, dtype=np.float64) + origin_m
        offset = np.asarray(to_m, dtype=np.float64) + origin_m - start
        length = np.linalg.norm(offset, axis=1)
        short_m = surfaces.offset_m(np.concatenate([start, start + offset]))
        clear = np.ones(len(start), dtype=bool)
        rows = np.flatnonzero(length > 2.0 * short_m)
        directions = offset[rows] / length[rows, None]
        found, _, _ = surfaces.cast_from(start[rows] + directions * short_m, directions,
                                         length[rows] - 2.0 * short_m)
        clear[rows] = ~found
        return clear

    return visible


def landing_receivers(surfaces: RayCaster, positions_m: np.ndarray,
                      normals: np.ndarray, flux_w: np.ndarray, origin_m: np.ndarray,
                      count: int, seed: int, distance_m: float) -> estimate.Landing:
    """At most `count` points where the texels' reflected light lands (fewer when fewer of
    MAX_RAYS rays land), relative to origin_m, with a visibility test in the same frame.

    positions_m, normals : (n, 3) the texels in world space; flux_w : (n, 3) W; origin_m :
    (3,) the frame the receivers are returned in (the RSM's origin); distance_m : how far a
    ray may travel (the level's diagonal). The same texels give the same receivers whatever
    their order (estimate.landing_rays); Landing.sources index the texels as given.
    """
    origin_m = np.asarray(origin_m, dtype=np.float64)
    positions_m = np.asarray(positions_m, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    scalar_flux_w = np.asarray(flux_w, dtype=np.float64).sum(axis=1)
    key = estimate.position_hash(positions_m - origin_m)
    order = estimate.key_order(positions_m, key)
    found_m, found_n, found_source = [], [], []
    cast, landed, rays = 0, 0, count
    lift_m = surfaces.offset_m(positions_m)
    while landed < count and cast < MAX_RAYS:
        rays = min(rays, MAX_RAYS - cast)
        origins, directions, sources = estimate.landing_rays(
            positions_m, normals, scalar_flux_w, key, rays, seed + cast, lift_m=lift_m,
            order=order)
        if len(origins) == 0:
            break
        hit, locations, hit_normals = surfaces.cast(origins, directions, distance_m)
        facing = facing_rays(hit_normals, directions)
        found_m.append(locations[hit])
        found_n.append(facing[hit])
        found_source.append(sources[hit])
        landed += int(hit.sum())
        cast += rays
        # Enough rays next time for the receivers still missing, at the hit rate so far.
        rays = max(count - landed, 1) * cast // max(landed, 1)
    test = visibility_test(surfaces, origin_m)
    if not found_m:
        return estimate.Landing(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64), test)
    return estimate.Landing(np.concatenate(found_m)[:count] - origin_m,
                            np.concatenate(found_n)[:count],
                            np.concatenate(found_source)[:count], test)


def return_rays(surfaces: RayCaster, positions_m: np.ndarray, normals: np.ndarray,
                flux_w: np.ndarray, origin_m: np.ndarray, count: int, seed: int,
                distance_m: float) -> returning.ReturnRays:
    """`count` rays from the texels (world space, as landing_receivers takes them), cast in
    the scene, relative to origin_m: what returning.returned_shares measures. The same texels
    give the same rays whatever their order."""
    origin_m = np.asarray(origin_m, dtype=np.float64)
    positions_m = np.asarray(positions_m, dtype=np.float64)
    key = estimate.position_hash(positions_m - origin_m)
    origins, directions, sources = estimate.landing_rays(
        positions_m, normals, np.asarray(flux_w, dtype=np.float64).sum(axis=1), key, count,
        seed, lift_m=surfaces.offset_m(positions_m))
    hit, locations, hit_normals = surfaces.cast(origins, directions, distance_m)
    facing = facing_rays(hit_normals, directions)
    return returning.ReturnRays(sources, hit, np.where(hit[:, None], locations - origin_m, 0.0),
                                facing)
