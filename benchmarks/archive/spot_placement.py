"""Tried for issue #18, not kept: move the spots that stand too near a surface in front.

A spot stands one texel off its cluster's anchor. Where a surface in front of it (a pillar
beside a floor spot) is nearer than the radius of a disk of the cluster's area, the spot
lights that surface more than the cluster could (docs/levels.md, "The hall at RSM 256").
This bakes the level suite's methods with one more step after each sun's solve: for each
spot light, RAYS cosine-distributed rays over its hemisphere find the nearest surface in
front; a spot whose nearest surface is nearer than NEAR x its cluster's radius r moves to
another of its cluster's texels (up to CANDIDATES of them, chosen by position hash), which
gets the same test:
  * rule "max": the texel with the most room in front (up to r);
  * rule "NEAR,TARGET": of the texels with at least TARGET x r of room, the one nearest the
    cluster's mean; else the one with the most room;
and only where that texel has more room than the spot had. Shadows are decided again for the
moved lights. Everything else is benchmarks/level_suite.py's (its arguments follow the rule).

Run: .venv/bin/python benchmarks/archive/spot_placement.py RULE --resolution 256 --methods spots
       --scenes hall,cornell,interior,nave [--out out/spot_placement]
     RULE: none | max | NEAR,TARGET (fractions of r, e.g. 0.5,0.5)
"""

from __future__ import annotations

import dataclasses
import os
import sys

import numpy as np

# Archived: the siblings it imports (level_suite, ...) are in benchmarks/, one folder up.
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import level_suite  # noqa: E402
from indirect_spotlights.bake.blender import pipeline  # noqa: E402
from indirect_spotlights.bake.core import bounce, estimate, light_models, solve  # noqa: E402

RAYS = 24
CANDIDATES = 48


def nearest_in_front_m(level: solve.Level, points_m: np.ndarray, normals: np.ndarray):
    """(p,) m: the nearest surface that RAYS cosine-weighted rays from each world-space
    point (p, 3) over its normal's (p, 3) hemisphere meet; inf where none."""
    count = len(points_m)
    directions = np.concatenate([bounce.reflected_rays(normals, seed) for seed in range(RAYS)])
    starts_m = np.tile(points_m, (RAYS, 1))
    hit, locations_m, _ = level.rays.cast(starts_m, directions, level.reach_m)
    distance_m = np.where(hit, np.linalg.norm(locations_m - starts_m, axis=1), np.inf)
    return distance_m.reshape(RAYS, count).min(axis=0)


def placed(rule: str, lights, rsm, level: solve.Level) -> tuple[np.ndarray, int, int]:
    """(the lights' new positions (k, 3) relative to the RSM's origin, spots near a surface,
    spots moved) under `rule`."""
    near_share, target = (1.0, None) if rule == "max" else (float(v) for v in rule.split(","))
    local_m = rsm.positions_m - rsm.origin_m
    texel_m = rsm.texel_size_m
    emitted_m = lights.positions_m + lights.directions * texel_m + rsm.origin_m
    room_m = nearest_in_front_m(level, emitted_m, lights.directions)
    radius_m = light_models.equal_area_radius_m(lights.area_m2)
    near = np.flatnonzero(room_m < near_share * radius_m)
    key = estimate.position_hash(local_m)
    positions_m = lights.positions_m.copy()
    moved = 0
    for light in near:
        cluster = np.flatnonzero(lights.labels == light)
        members = cluster[np.argsort(key[cluster], kind="stable")][:CANDIDATES]
        their_room_m = nearest_in_front_m(
            level, local_m[members] + rsm.normals[members] * texel_m + rsm.origin_m,
            rsm.normals[members])
        capped_m = np.minimum(their_room_m, radius_m[light])
        enough = (np.flatnonzero(capped_m >= target * radius_m[light]) if target is not None
                  else np.zeros(0, dtype=np.int64))
        if len(enough):
            mean_m = local_m[cluster].mean(axis=0)
            pick = enough[np.argmin(np.linalg.norm(local_m[members[enough]] - mean_m, axis=1))]
        else:
            pick = int(np.argmax(capped_m))
        if their_room_m[pick] > 1.05 * room_m[light]:
            positions_m[light] = local_m[members[pick]]
            moved += 1
    return positions_m, len(near), moved


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):  # else RULE "--help" would run the suite
        print("usage: " + __doc__.split("Run: ", 1)[1].strip())
        return 0
    rule, rest = argv[0], argv[1:]
    original = pipeline.solve_steps

    def solve_steps(rsm, settings, limits, level, sun_color=(1.0, 1.0, 1.0)):
        solved = yield from original(rsm, settings, limits, level, sun_color)
        if settings.light_model != "SPOT" or rule == "none" or not solved.lights.count:
            return solved
        positions_m, near, moved = placed(rule, solved.lights, rsm, level)
        print(f"  {rule}: {near} of {solved.lights.count} spots near a surface, "
              f"{moved} moved", flush=True)
        solved.lights = dataclasses.replace(solved.lights, positions_m=positions_m)
        solved.shadows = solve._shadow_flags(solved, rsm, settings, level)
        return solved

    pipeline.solve_steps = solve_steps
    return level_suite.main(rest)


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code or 0)  # the bpy module's teardown can hang after a run (tests/conftest.py)
