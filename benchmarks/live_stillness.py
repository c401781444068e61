"""How far Live's draft lights move from one turn of the sun to the next.

The 12 m level of live_latency.py at Live's draft resolution: Live is turned on, warmed up,
and the sun is turned by 2 degrees --turns times; after each turn, every generated light's
distance to the nearest light of the draft before. Prints the median over the turns of each
draft's median and 90th percentile, for today's drafts (the grid) and for drafts clustered by
the thesis's limits (as before the grid).

Run: .venv/bin/python benchmarks/live_stillness.py [--turns 10]
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import emit, live  # noqa: E402
import live_latency  # noqa: E402


def _positions() -> np.ndarray:
    """(k, 3) m, the generated lights' locations."""
    return np.array([tuple(ob.location) for ob in emit.generated_lights(bpy.context.scene)])


def moves_m(count: int) -> np.ndarray:
    """(count, 2) m: per turn, the median and 90th percentile of the distance from each light
    to the nearest light of the draft before."""
    live.start(bpy.context)
    try:
        live_latency.turns(2)  # warm
        rows = []
        for _ in range(count):
            before = _positions()
            live_latency.turns(1)
            after = _positions()
            gap_m = np.linalg.norm(after[:, None] - before[None], axis=2).min(axis=1)
            rows.append((np.median(gap_m), np.percentile(gap_m, 90)))
    finally:
        live.stop()
    return np.array(rows)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--turns", type=int, default=10)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    live.QUIET_S = math.inf  # drafts only
    print("| drafts | lights | median move m | 90th percentile m |\n|---|---|---|---|")
    for label, mode in (("grid (today)", "draft"), ("thesis (before)", "thesis")):
        live_latency.build_level()
        with live_latency.drafts_clustered_by(mode):
            median_m, high_m = np.median(moves_m(args.turns), axis=0)
        print(f"| {label} | {len(_positions())} | {median_m:.2f} | {high_m:.2f} |", flush=True)
    indirect_spotlights.unregister()
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code)  # the bpy module's teardown can hang after a run (tests/conftest.py)
