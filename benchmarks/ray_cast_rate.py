"""What a batch of bake rays costs through RenderedSurfaces.cast_from, against the row-by-row
loop it replaced, in the same process on the same tree.

The casts themselves are mathutils BVHTree.ray_cast calls in a Python loop; before, each hit
was written into three NumPy arrays row by row, which cost about as much again as the casts.
cast_from now collects the hits in one comprehension and converts them once. Prints rays per
second both ways, their ratio, and whether the two agree on every ray.

Run: .venv/bin/python benchmarks/ray_cast_rate.py [--scene interior] [--rays 200000]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np


def _row_by_row(surfaces, starts_m, directions, distance_m):
    """The loop cast_from used before: (hit, locations, normals) as cast_from returns them."""
    caster, shift_m = surfaces._tree, surfaces.origin_m
    hit = np.zeros(len(starts_m), dtype=bool)
    locations, normals = np.zeros((len(starts_m), 3)), np.zeros((len(starts_m), 3))
    for row, (start, direction) in enumerate(zip((starts_m - shift_m).tolist(),
                                                 directions.tolist())):
        location, normal, _, _ = caster.ray_cast(start, direction, distance_m)
        if location is not None:
            hit[row], locations[row], normals[row] = True, location, normal
    locations[hit] += shift_m
    return hit, locations, normals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="interior",
                        help="a scene of accuracy_sweep.py (cornell, interior, outdoor)")
    parser.add_argument("--rays", type=int, default=200_000, help="rays per way")
    args = parser.parse_args()

    import bpy
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from accuracy_sweep import build
    import indirect_spotlights  # noqa: F401
    from indirect_spotlights.bake.blender import surfaces as surfaces_module

    scene = build(args.scene)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    corners = np.array([ob.matrix_world @ v.co for ob in scene.objects if ob.type == "MESH"
                        for v in ob.data.vertices])
    surfaces = surfaces_module.RenderedSurfaces(bpy.context.view_layer, depsgraph,
                                                corners.mean(axis=0)).build()
    rng = np.random.default_rng(0)
    starts = rng.uniform(corners.min(axis=0), corners.max(axis=0), (args.rays, 3))
    directions = rng.normal(size=(args.rays, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    timings = {}
    for name, cast in (("row by row", lambda: _row_by_row(surfaces, starts, directions, 1e4)),
                       ("cast_from", lambda: surfaces.cast_from(starts, directions, 1e4))):
        tick = time.perf_counter()
        result = cast()
        timings[name] = (time.perf_counter() - tick, result)
    (old_s, old), (new_s, new) = timings["row by row"], timings["cast_from"]
    same = all(np.array_equal(a, b) for a, b in zip(old, new))
    print(f"{args.scene}: {args.rays} rays, {int(old[0].sum())} hits")
    print(f"row by row  {args.rays / old_s:,.0f} rays/s")
    print(f"cast_from   {args.rays / new_s:,.0f} rays/s  ({old_s / new_s:.2f}x)  same: {same}")


if __name__ == "__main__":
    main()
