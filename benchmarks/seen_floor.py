"""An experiment for issue #33: where the camera-view estimate (seen_estimate.py) goes wrong.

Bakes each level with each method (level_suite's), and for every sun's solve estimates the
error where the camera looks with the truth gathered in several ways: hit points looked up
by 3D distance to a texel (the first version) or in the sun's view (a texel's footprint
there), with 64 or 256 gather rays. Prints each beside the measured error of the recorded
table (docs/levels-recorded.json: Cycles renders, RSM 256, 96 px). No rendering here.

Run: .venv/bin/python benchmarks/seen_floor.py [--scenes cornell,interior] [--methods area]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

SPLIT = int(os.environ.get("SEEN_SPLIT", "4"))
"""The "rect" column: each area light as SPLIT x SPLIT Lambertian points over its
rectangle (the truth as sun-256), instead of one point softened by its size."""


def _exact_irradiance(lights, receivers, visible, texel_size_m: float):
    """(m,) W/m²: as seen_estimate.candidate_irradiance, but every shadowed light's
    visibility tested at every receiver it would light (no sampling)."""
    import numpy as np
    import seen_estimate
    from indirect_spotlights.bake.core import estimate

    unshadowed = estimate.irradiance(
        lights.emitted_m, lights.directions, lights.flux_w,
        lights.radius2_m2 + (seen_estimate.NEAR_TEXELS ** 2 - 1.0) * texel_size_m ** 2,
        lights.lambertian, receivers.positions_m, receivers.normals, texel_size_m)
    total = unshadowed[~lights.shadows].sum(axis=0)
    shadowed = np.flatnonzero(lights.shadows)
    rows, columns = np.nonzero(unshadowed[shadowed] > 0.0)
    ends = receivers.positions_m[columns] + receivers.normals[columns] * (0.05 * texel_size_m)
    seen = np.asarray(visible(lights.emitted_m[shadowed[rows]], ends), dtype=bool)
    weights = unshadowed[shadowed[rows], columns] * seen
    return total + np.bincount(columns, weights=weights, minlength=len(receivers))


def _split_rectangles(lights, area):
    """The candidate with each area light cut into SPLIT x SPLIT points on its rectangle."""
    import numpy as np
    import seen_estimate

    if area is None or not lights.lambertian.any():
        return lights
    k = len(lights.flux_w)
    across = np.cross(lights.directions, area.edges)
    steps = (np.arange(SPLIT) + 0.5) / SPLIT - 0.5
    a, b = np.meshgrid(steps, steps, indexing="ij")
    a, b = a.ravel(), b.ravel()  # (SPLIT², )
    centres = (lights.emitted_m[:, None, :]
               + (a[None, :, None] * area.sides_m[:, 0, None, None]) * area.edges[:, None, :]
               + (b[None, :, None] * area.sides_m[:, 1, None, None]) * across[:, None, :])
    parts = SPLIT * SPLIT
    piece = area.sides_m.prod(axis=1) / parts
    return seen_estimate.Candidate(
        centres.reshape(-1, 3), np.repeat(lights.directions, parts, axis=0),
        np.repeat(lights.flux_w / parts, parts), np.repeat(piece / np.pi, parts),
        np.repeat(lights.lambertian, parts), np.repeat(lights.shadows, parts))


def _recorded(root: str) -> dict:
    with open(os.path.join(root, "docs", "levels-recorded.json"), encoding="utf-8") as stream:
        rows = json.load(stream)["rows"]
    return {(row["scene"], row["method"]): row["error"] for row in rows}


COLUMNS = ("points, 3D look-up, 64", "rect, view look-up, 256", "rect, 256",
           "rect, 1,024", "rect, all visibility, 1,024", "rect, stratified 256",
           "noise 256", "stratified noise 256")
"""The lights (softened points or rectangles; visibility sampled, or tested for every
shadowed light) against the truth gathered with that many rays, hit points looked up by 3D
distance, by distance in the sun's view, or (unnamed) by the sun view's pixel; noise: the
truth against itself with another seed."""


def _estimates(captured: list) -> dict:
    """Per column, the flux-weighted estimate over the captured solves."""
    import seen_estimate
    from indirect_spotlights.bake.core import landing, seen

    totals = dict.fromkeys(COLUMNS, 0.0)
    weight = 0.0
    for rsm, settings, level, solved in captured:
        if level.seen is None or not len(level.seen):
            continue
        receivers = seen.shifted(level.seen, rsm.origin_m)
        local_m = rsm.positions_m - rsm.origin_m
        lights = seen_estimate.candidate(solved.lights, solved.shadows, settings.light_model,
                                         rsm.texel_size_m,
                                         solved.area.clearance_m if solved.area else None)
        visible = landing.visibility_test(level.rays, rsm.origin_m)
        split = _split_rectangles(lights, solved.area)
        point = seen_estimate.candidate_irradiance(lights, receivers, visible,
                                                   rsm.texel_size_m)
        rect = seen_estimate.candidate_irradiance(split, receivers, visible, rsm.texel_size_m)
        exact = _exact_irradiance(split, receivers, visible, rsm.texel_size_m)

        def truth(rays, lookup="grid", seed=seen_estimate.SEED, stratified=False):
            return seen_estimate.gathered_truth(
                level.rays, rsm.origin_m, local_m, rsm.normals, rsm.flux_w.sum(axis=1),
                rsm.surface_area_m2, rsm.texel_size_m, receivers, level.reach_m, seed=seed,
                sun_direction=None if lookup == "3d" else rsm.sun_direction,
                gather_rays=rays, stratified=stratified,
                pixels=(rsm.pixel_index, rsm.image_shape) if lookup == "grid" else None)

        grid256, grid1024 = truth(256), truth(1024)
        strat = truth(256, stratified=True)
        found = {"points, 3D look-up, 64": (point, truth(64, "3d")),
                 "rect, view look-up, 256": (rect, truth(256, "view")),
                 "rect, 256": (rect, grid256), "rect, 1,024": (rect, grid1024),
                 "rect, all visibility, 1,024": (exact, grid1024),
                 "rect, stratified 256": (rect, strat),
                 "noise 256": (truth(256, seed=seen_estimate.SEED + 7), grid256),
                 "stratified noise 256": (truth(256, seed=seen_estimate.SEED + 7,
                                                stratified=True), strat)}
        flux = float(rsm.flux_w.sum())
        weight += flux
        for name, (baked, reference) in found.items():
            totals[name] += flux * seen_estimate.block_error(baked, reference, receivers)
    return {name: total / weight for name, total in totals.items()} if weight else {}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default=",".join(("cornell", "interior", "outdoor",
                                                        "samurai", "nave", "storeys", "hall",
                                                        "cloister", "basilica", "castle")))
    parser.add_argument("--methods", default="thesis,spots,area")
    parser.add_argument("--resolution", type=int, default=256)
    args = parser.parse_args(argv)

    import bpy
    import indirect_spotlights
    import level_suite
    from indirect_spotlights.bake.blender import pipeline
    from indirect_spotlights.bake.core.settings import BakeSettings

    indirect_spotlights.register()
    recorded = _recorded(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    original = pipeline.solve_steps
    print("scene | method | measured | " + " | ".join(COLUMNS) + " | seconds", flush=True)
    for scene in args.scenes.split(","):
        level_suite.build(scene)
        for method in args.methods.split(","):
            captured = []

            def solve_steps(rsm, settings, limits, level, sun_color=(1.0, 1.0, 1.0)):
                solved = yield from original(rsm, settings, limits, level, sun_color)
                captured.append((rsm, settings, level, solved))
                return solved

            pipeline.solve_steps = solve_steps
            try:
                pipeline.bake(bpy.context, BakeSettings(
                    resolution=args.resolution, **level_suite.METHODS[method],
                    fixed_effects=frozenset(level_suite.FIXED.get(method, ()))))
            finally:
                pipeline.solve_steps = original
            tick = time.perf_counter()
            found = _estimates(captured)
            measured = recorded.get((scene, method))
            print(f"{scene} | {method} | "
                  + (f"{measured:.1%}" if measured is not None else "-") + " | "
                  + " | ".join(f"{found.get(name, float('nan')):.1%}" for name in COLUMNS)
                  + f" | {time.perf_counter() - tick:.1f}", flush=True)
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code)
