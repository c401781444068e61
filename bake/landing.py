"""Where the sun's bounce light lands: receivers found by ray casts from the lit texels (bpy).

The rays leave the texels as their reflected light does (estimate.landing_rays); every ray
that hits geometry within the level gives a receiver: the hit point, with the normal of the
surface it hit turned towards the light. These steer the adaptive mode's splits and the
bake's self-estimate (estimate.py). Without them both would judge the lights only at the lit
texels, which are not where the bounce light lands: in a room lit through a window the
receivers would be the roof and the sunlit patch, and the walls that the patch lights would
count for nothing.
"""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Vector

from . import estimate, returning

EPSILON_M = 1e-4
"""Rays start at least this far along their direction and the texel's normal (ray_offset_m)."""
FLOAT32_STEPS = 4
"""...and at least this many float32 steps of their coordinates (ray_offset_m)."""
MAX_RAYS = 16384
"""At most this many rays per set of receivers (about 0.1-0.4 s of ray casts)."""


def ray_offset_m(points_m: np.ndarray) -> float:
    """How far (m) rays from these world-space points (r, 3) m start off them: EPSILON_M, or
    FLOAT32_STEPS float32 steps at their largest coordinate where that is more. Blender casts
    rays in float32: 20 km from the origin a step is 2 mm, and a ray started 0.1 mm off its
    surface could start behind it and hit that surface (an adaptive bake there estimated
    35 % error against 6 % at the origin, and split its clusters after that)."""
    points_m = np.asarray(points_m, dtype=np.float64)
    if points_m.size == 0:
        return EPSILON_M
    largest = np.float32(min(float(np.abs(points_m).max()), 3e38))
    return max(EPSILON_M, FLOAT32_STEPS * float(np.spacing(largest)))


MAX_PASSES = 8
"""A ray passes through at most this many surfaces that do not render before it stops."""


class _Renders:
    """Whether a hit object renders (cached per object): not hidden for render itself, and in
    at least one collection that is not. Excluded view-layer collections do not count:
    scene.ray_cast reports an instanced collection's objects, which often live in one."""

    def __init__(self):
        self._known: dict[int, bool] = {}

    def __call__(self, ob: bpy.types.Object) -> bool:
        key = ob.as_pointer()
        if key not in self._known:
            self._known[key] = not ob.hide_render and any(
                not collection.hide_render for collection in ob.users_collection)
        return self._known[key]


def first_hit(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph, start: Vector,
              direction: Vector, distance_m: float, renders=None):
    """(found, location, normal) of the first surface that renders along a ray from `start`
    (world space) within distance_m. scene.ray_cast sees the viewport: a helper the artist
    keeps visible there but hidden for render (a blocker, a collision mesh) would otherwise
    catch the bounce light the renders let through (a 3 m plane 5 cm over a sunlit floor
    took an adaptive bake's estimated error from 6 % to 57 %)."""
    renders = renders or _Renders()
    for _ in range(MAX_PASSES):
        found, location, normal, _, ob, _ = scene.ray_cast(depsgraph, start, direction,
                                                           distance=distance_m)
        if not found or ob is None or renders(ob):
            return found, location, normal
        offset_m = ray_offset_m(np.array([tuple(location)]))
        travelled = (location - start).length + offset_m
        distance_m -= travelled
        if distance_m <= 0.0:
            break
        start = location + direction * offset_m
    return False, Vector(), Vector()


def cast_rays(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph, origins: np.ndarray,
              directions: np.ndarray, distance_m: float):
    """(hit (r,) bool, locations (r, 3) m, normals (r, 3)) of rays (r, 3) cast in the scene
    (world space), each starting ray_offset_m along its direction; only surfaces that render
    stop them (first_hit)."""
    hit = np.zeros(len(origins), dtype=bool)
    locations, normals = np.zeros((len(origins), 3)), np.zeros((len(origins), 3))
    starts = origins + directions * ray_offset_m(origins)
    renders = _Renders()
    for row, (origin, direction) in enumerate(zip(starts, directions)):
        found, location, normal = first_hit(scene, depsgraph, Vector(origin.tolist()),
                                            Vector(direction.tolist()), distance_m, renders)
        if found:
            hit[row], locations[row], normals[row] = True, location, normal
    return hit, locations, normals


def _towards_origin(hit_normals: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """The hit surfaces' normals (r, 3), each turned to face the ray (r, 3) that hit it."""
    return np.where(np.einsum("ij,ij->i", hit_normals, directions)[:, None] > 0.0,
                    -hit_normals, hit_normals)


def visibility_test(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph,
                    origin_m: np.ndarray):
    """A test (from_m (r, 3), to_m (r, 3)) -> (r,) bool, points relative to origin_m: True
    where no geometry that renders stands between the two points (first_hit, ray_offset_m
    short at each end). estimate.Landing.visible."""
    origin_m = np.asarray(origin_m, dtype=np.float64)

    def visible(from_m: np.ndarray, to_m: np.ndarray) -> np.ndarray:
        start = np.asarray(from_m, dtype=np.float64) + origin_m
        offset = np.asarray(to_m, dtype=np.float64) + origin_m - start
        length = np.linalg.norm(offset, axis=1)
        clear = np.ones(len(start), dtype=bool)
        short_m = ray_offset_m(np.concatenate([start, start + offset]))
        renders = _Renders()
        for row in np.flatnonzero(length > 2.0 * short_m):
            direction = offset[row] / length[row]
            found, *_ = first_hit(
                scene, depsgraph, Vector((start[row] + direction * short_m).tolist()),
                Vector(direction.tolist()), float(length[row] - 2.0 * short_m), renders)
            clear[row] = not found
        return clear

    return visible


def landing_receivers(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph,
                      positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                      origin_m: np.ndarray, count: int, seed: int,
                      distance_m: float) -> estimate.Landing:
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
    found_m, found_n, found_source = [], [], []
    cast, landed, rays = 0, 0, count
    lift_m = ray_offset_m(positions_m)
    while landed < count and cast < MAX_RAYS:
        rays = min(rays, MAX_RAYS - cast)
        origins, directions, sources = estimate.landing_rays(
            positions_m, normals, scalar_flux_w, key, rays, seed + cast, lift_m=lift_m)
        if len(origins) == 0:
            break
        hit, locations, hit_normals = cast_rays(scene, depsgraph, origins, directions,
                                                distance_m)
        facing = _towards_origin(hit_normals, directions)
        found_m.append(locations[hit])
        found_n.append(facing[hit])
        found_source.append(sources[hit])
        landed += int(hit.sum())
        cast += rays
        # Enough rays next time for the receivers still missing, at the hit rate so far.
        rays = max(count - landed, 1) * cast // max(landed, 1)
    test = visibility_test(scene, depsgraph, origin_m)
    if not found_m:
        return estimate.Landing(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64), test)
    return estimate.Landing(np.concatenate(found_m)[:count] - origin_m,
                            np.concatenate(found_n)[:count],
                            np.concatenate(found_source)[:count], test)


def return_rays(scene: bpy.types.Scene, depsgraph: bpy.types.Depsgraph,
                positions_m: np.ndarray, normals: np.ndarray, flux_w: np.ndarray,
                origin_m: np.ndarray, count: int, seed: int,
                distance_m: float) -> returning.ReturnRays:
    """`count` rays from the texels (world space, as landing_receivers takes them), cast in
    the scene, relative to origin_m: what returning.returned_shares measures. The same texels
    give the same rays whatever their order."""
    origin_m = np.asarray(origin_m, dtype=np.float64)
    positions_m = np.asarray(positions_m, dtype=np.float64)
    key = estimate.position_hash(positions_m - origin_m)
    origins, directions, sources = estimate.landing_rays(
        positions_m, normals, np.asarray(flux_w, dtype=np.float64).sum(axis=1), key, count,
        seed, lift_m=ray_offset_m(positions_m))
    hit, locations, hit_normals = cast_rays(scene, depsgraph, origins, directions, distance_m)
    facing = _towards_origin(hit_normals, directions)
    return returning.ReturnRays(sources, hit, np.where(hit[:, None], locations - origin_m, 0.0),
                                facing)
