"""What the self-estimate costs against the whole bake, per method, at RSM 256.

The four suite scenes (benchmarks/accuracy_sweep.py) and the 12 m block level
(block_level.py), each baked with the thesis defaults, adaptive spots and adaptive area
lights; of 3 bakes in one process the first is left out (the ray-cast tree, caches) and the
faster of the other two kept. Prints the self-estimate's seconds, the whole bake's (the
bake's own clock: capture, clustering, emission and the estimate) and the estimate's share.

Run: .venv/bin/python benchmarks/estimate_cost.py [--resolution 256]
"""

from __future__ import annotations

import argparse
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import pipeline  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402

import accuracy_sweep  # noqa: E402
from block_level import build_block_level  # noqa: E402

METHODS = {"thesis": dict(mode="thesis"), "adaptive spots": dict(mode="adaptive"),
           "adaptive area": dict(mode="adaptive", light_model="AREA")}
SCENES = ("cornell", "interior", "outdoor", "samurai", "12 m level")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolution", type=int, default=256)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    print(f"bpy {bpy.app.version_string}, RSM {args.resolution}, "
          f"load average {os.getloadavg()[0]:.2f}")
    print("| scene | method | lights | self-estimate s | whole bake s | share | estimated |\n"
          "|---|---|---|---|---|---|---|")
    for name in SCENES:
        if name == "12 m level":
            build_block_level()
        else:
            accuracy_sweep.build(name)
        for label, options in METHODS.items():
            settings = BakeSettings(resolution=args.resolution, **options)
            reports = [pipeline.bake(bpy.context, settings) for _ in range(3)][1:]
            best = min(reports, key=lambda report: report.seconds["total"])
            estimate_s, total_s = best.seconds["estimate"], best.seconds["total"]
            print(f"| {name} | {label} | {best.lights} | {estimate_s:.2f} | {total_s:.2f} | "
                  f"{estimate_s / total_s:.0%} | {best.estimated_error:.1%} |", flush=True)
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code)  # the bpy module's teardown can hang after a run (tests/conftest.py)
