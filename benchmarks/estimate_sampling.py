"""How far the reported estimate's sampling moves it: against every texel counted, per level.

Each level is baked with the thesis defaults, adaptive spots and adaptive area lights at each
RSM resolution; the bake's arguments to refine.estimated_error are kept and the estimate is
made three ways at the same held-out receivers:
- shown: what the bake reports (held_out.py: every texel within NEAR_TEXELS of a receiver,
  a sample of each cluster beyond);
- every texel: the same with every texel a sample (estimate.FAR_SHARE = 1), the figure the
  sampling stands for;
- before: 64 samples per cluster and a reference of 16,384 texels (estimate.
  cluster_differences and reference_irradiance, as the held-out estimate was made until
  this benchmark's commit).
Seconds are refine.estimated_error's alone (fastest of 2), without the landing rays.

Run: .venv/bin/python benchmarks/estimate_sampling.py [--scenes cornell,interior,...]
        [--resolutions 128,256]
Scenes: cornell, interior, outdoor, samurai (accuracy_sweep.py), cloister, hall
(occluded_levels.py), level (block_level.py).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import pipeline  # noqa: E402
from indirect_spotlights.bake.core import estimate, refine  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402

import estimate_truth  # noqa: E402
from block_level import build_block_level  # noqa: E402
from recording import Recorder  # noqa: E402

METHODS = {"thesis": dict(mode="thesis"), "adaptive spots": dict(mode="adaptive"),
           "adaptive area": dict(mode="adaptive", light_model="AREA")}


def before(lights, positions_m, normals, flux_w, area_m2, texel_size_m, model="SPOT",
           landing=None, area=None) -> float:
    """The held-out estimate as it was made before held_out.py (no cluster subset: every
    level here has fewer lights than refine._ESTIMATE_MAX_CLUSTERS)."""
    texels = refine._Texels(positions_m, normals, flux_w, area_m2, texel_size_m,
                            held_out=True, landing=landing)
    members, starts, found = texels.groups(lights.labels)
    rectangles = None
    if model == "AREA" and area is not None:
        rectangles = (area.clearance_m[found], area.edges[found], area.sides_m[found])
    diffs = texels.cluster_differences(members, starts, lights.positions_m[found],
                                       lights.directions[found], lights.area_m2[found], model,
                                       rectangles)
    return estimate.relative_error(diffs.sum(axis=0), texels.reference)


def timed(function, *args, **kwargs) -> tuple[float, float]:
    """(value, fastest of 2 calls in s)."""
    times = []
    for _ in range(2):
        tick = time.perf_counter()
        value = function(*args, **kwargs)
        times.append(time.perf_counter() - tick)
    return value, min(times)


def every_texel(*args, **kwargs) -> float:
    share = estimate.FAR_SHARE
    estimate.FAR_SHARE = 1.0
    try:
        return refine.estimated_error(*args, **kwargs)
    finally:
        estimate.FAR_SHARE = share


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="cornell,interior,outdoor,samurai,cloister,hall,"
                                            "level")
    parser.add_argument("--resolutions", default="128,256")
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    recorder = Recorder(refine.estimated_error)
    refine.estimated_error = recorder
    print(f"bpy {bpy.app.version_string}, load average {os.getloadavg()[0]:.2f}")
    print("| scene | RSM | method | lights | shown | every texel | before | shown s | "
          "every texel s | before s |\n|---|---|---|---|---|---|---|---|---|---|")
    for name in args.scenes.split(","):
        build_block_level() if name == "level" else estimate_truth.build(name)
        for resolution in (int(value) for value in args.resolutions.split(",")):
            for label, options in METHODS.items():
                pipeline.bake(bpy.context, BakeSettings(resolution=resolution, **options))
                call_args, call_kwargs = recorder.last
                figures = [timed(function, *call_args, **call_kwargs)
                           for function in (recorder.function, every_texel, before)]
                print(f"| {name} | {resolution} | {label} | {call_args[0].count} | "
                      + " | ".join(f"{value:.1%}" for value, _ in figures) + " | "
                      + " | ".join(f"{seconds:.3f}" for _, seconds in figures) + " |",
                      flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
