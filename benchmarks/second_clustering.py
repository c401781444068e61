"""What the adaptive bake's second clustering costs, with and without the first run's splits.

Where return lights do not fit the light budget, an adaptive bake clusters again into fewer
clusters (pipeline.bake_steps). That clustering is a shorter run of the same splits, so the
first run's refine.Splits give its labels without estimating again. This script bakes the
monastery (the suite scene where return lights fire) at a few RSM resolutions twice in one
process: with the splits replayed (the bake as it is) and with the replay refused (both
clusterings estimated, as before), and prints the cluster stage's seconds, their ratio and
whether the lights came out the same.

Run: .venv/bin/python benchmarks/second_clustering.py [--resolutions 128,256,512] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from accuracy_sweep import build  # noqa: E402

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake import emit, refine  # noqa: E402
from indirect_spotlights.bake.pipeline import BakeSettings, bake  # noqa: E402


def _bake(resolution: int, replay: bool):
    """(cluster stage seconds, total seconds, lights (k, 3) positions m sorted) of one bake."""
    original = refine.Splits.labels_within
    if not replay:
        refine.Splits.labels_within = lambda self, budget: None
    try:
        tick = time.perf_counter()
        report = bake(bpy.context, BakeSettings(mode="adaptive", resolution=resolution,
                                                light_model="AREA"))
        total_s = time.perf_counter() - tick
    finally:
        refine.Splits.labels_within = original
    positions = np.array(sorted(tuple(ob.location) for ob in emit.generated_lights(
        bpy.context.scene)))
    return report.seconds["cluster"], total_s, positions


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolutions", default="128,256,512")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    build("samurai")
    print("RSM | lights | cluster s, both estimated | cluster s, splits replayed | ratio | "
          "same lights")
    for resolution in (int(value) for value in args.resolutions.split(",")):
        runs = {True: [], False: []}
        lights = {}
        for _ in range(args.repeat):
            for replay in (False, True):
                cluster_s, _, positions = _bake(resolution, replay)
                runs[replay].append(cluster_s)
                lights[replay] = positions
        fresh, replayed = min(runs[False]), min(runs[True])
        same = (lights[True].shape == lights[False].shape
                and np.allclose(lights[True], lights[False], atol=1e-6))
        print(f"{resolution} | {len(lights[True])} | {fresh:.2f} | {replayed:.2f} | "
              f"{replayed / fresh:.2f} | {same}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
