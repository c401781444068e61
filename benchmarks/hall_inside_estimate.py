"""Why the self-estimate misses the hall: its estimate at receivers inside the hall alone.

The hall (occluded_levels.py) is baked in four modes; for each, the held-out landing
receivers are cast again with up to landing.MAX_RAYS rays, and the bake's estimate is made
at all of them and at those inside the hall (by its walls' coordinates). Then, at the inside
receivers, the share of the no-shadow reference that comes from texels outside the hall:
light the reference sends through walls and roof. Compare with the measured errors of
docs/adaptive.md (benchmarks/estimate_truth.py --scenes hall).

Run: .venv/bin/python benchmarks/hall_inside_estimate.py [--resolution 128]
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import pipeline  # noqa: E402
from indirect_spotlights.bake.core import estimate, landing, refine  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402

import occluded_levels  # noqa: E402
from recording import Recorder  # noqa: E402

MODES = {"thesis": {"mode": "thesis"}, "thesis area": {"mode": "thesis", "light_model": "AREA"},
         "adaptive spots": {"mode": "adaptive"},
         "adaptive area": {"mode": "adaptive", "light_model": "AREA"}}
HALF_X_M, HALF_Y_M, HEIGHT_M = 12.0, 5.0, 8.0
"""The hall's inside (occluded_levels.build_hall), world space."""


def inside(world_m: np.ndarray, floor_m: float) -> np.ndarray:
    """(n,) bool: points (n, 3) within the hall's walls, above floor_m and under the roof."""
    return ((np.abs(world_m[:, 0]) < HALF_X_M) & (np.abs(world_m[:, 1]) < HALF_Y_M)
            & (world_m[:, 2] > floor_m) & (world_m[:, 2] < HEIGHT_M))


def outside_share(args, origin_m, receivers: estimate.Landing) -> str:
    """At the receivers, the share of the reference from texels outside the hall; and how
    many of the lit texels are inside."""
    _, local_m, normals, flux_w, _, texel_size_m = args[:6]
    outside = (~inside(local_m + origin_m, -0.01)).astype(np.int64)
    order = np.argsort(outside, kind="stable")
    sums = estimate.texel_sums(order, outside[order], local_m, normals, flux_w.sum(axis=1),
                               receivers.positions_m, receivers.normals, texel_size_m)
    share = float(sums[-1].sum() / sums.sum()) if len(sums) == 2 else 0.0
    return f"{share:.0%} | {int((outside == 0).sum())} of {len(outside)}"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolution", type=int, default=128)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    estimated, cast = Recorder(refine.estimated_error), Recorder(landing.landing_receivers)
    refine.estimated_error, landing.landing_receivers = estimated, cast
    occluded_levels.build_hall()
    print(f"bpy {bpy.app.version_string}, RSM {args.resolution}")
    print("| mode | lights | shown | all receivers | inside receivers | estimate inside | "
          "reference inside from outside texels | lit texels inside |\n"
          "|---|---|---|---|---|---|---|---|")
    for mode, options in MODES.items():
        report = pipeline.bake(bpy.context, BakeSettings(resolution=args.resolution, **options))
        (surfaces, positions_m, normals, flux_w, origin_m, _, seed, reach_m), _ = cast.last
        found = cast.function(surfaces, positions_m, normals, flux_w, origin_m,
                              landing.MAX_RAYS, seed, reach_m)
        chosen = np.flatnonzero(inside(found.positions_m + origin_m, 0.05))
        within = replace(found, positions_m=found.positions_m[chosen],
                         normals=found.normals[chosen], sources=found.sources[chosen])
        call_args, call_kwargs = estimated.last
        held_out = estimate.HELD_OUT_RECEIVERS
        estimate.HELD_OUT_RECEIVERS = len(found)
        try:
            figures = [estimated.function(*call_args[:7], receivers, *call_args[8:],
                                          **call_kwargs) for receivers in (found, within)]
        finally:
            estimate.HELD_OUT_RECEIVERS = held_out
        print(f"| {mode} | {report.lights} | {report.estimated_error:.1%} | {len(found)}: "
              f"{figures[0]:.1%} | {len(chosen)} | {figures[1]:.1%} | "
              f"{outside_share(call_args, origin_m, within)} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
