"""What holding NumPy's BLAS to one thread during a bake gives, on idle and on busy cores.

Bakes the Cornell box (thesis defaults) at each RSM resolution, first with the bake's
limit (bake/core/threads.py) and then with BLAS free to use every core, alternating, in one
process; then again while `--busy` processes spin on the cores (as a rendering viewport or
other farm jobs would). Prints each stage's median seconds and the ratio free / limited.

Run: .venv/bin/python benchmarks/blas_threads.py [--resolutions 64,128,256] [--repeat 3]
       [--busy 2]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import subprocess
import sys
import time

import bpy

import indirect_spotlights
from indirect_spotlights.bake.blender import pipeline
from indirect_spotlights.bake.core import threads
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.demo import cornell_box

STAGES = ("capture", "cluster", "emit", "estimate", "total")


@contextlib.contextmanager
def busy_cores(count: int, seconds: float):
    """`count` processes that spin for at most `seconds`, stopped on leaving."""
    spin = f"import time\nend = time.time() + {seconds}\nwhile time.time() < end: pass"
    workers = [subprocess.Popen([sys.executable, "-c", spin]) for _ in range(count)]
    try:
        time.sleep(0.5)
        yield
    finally:
        for worker in workers:
            worker.kill()
            worker.wait()


def timings(resolution: int, limited: bool) -> dict[str, float]:
    kept = pipeline.threads.single_threaded_blas
    if not limited:
        pipeline.threads.single_threaded_blas = contextlib.nullcontext
    try:
        report = pipeline.bake(bpy.context, BakeSettings(mode="thesis", resolution=resolution))
    finally:
        pipeline.threads.single_threaded_blas = kept
    return {stage: report.seconds[stage] for stage in STAGES}


def measure(resolutions, repeat: int, label: str) -> None:
    for resolution in resolutions:
        runs = {True: [], False: []}
        timings(resolution, True)  # warm: shaders, caches, the first render
        for _ in range(repeat):
            for limited in (True, False):
                runs[limited].append(timings(resolution, limited))
        cells = []
        for stage in STAGES:
            one = statistics.median(run[stage] for run in runs[True])
            free = statistics.median(run[stage] for run in runs[False])
            cells.append(f"{one:.3f} / {free:.3f} ({free / max(one, 1e-9):.1f}x)")
        print(f"| {label} | {resolution} | " + " | ".join(cells) + " |", flush=True)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolutions", default="64,128,256")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--busy", type=int, default=2)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    cornell_box.build()
    resolutions = [int(value) for value in args.resolutions.split(",")]
    print(f"OpenBLAS libraries found: {len(threads.blas_controls())}")
    print("| cores | RSM | " + " | ".join(f"{stage} s: one thread / free" for stage in STAGES)
          + " |")
    print("|---|---|" + "---|" * len(STAGES))
    measure(resolutions, args.repeat, "idle")
    with busy_cores(args.busy, 1800.0):
        measure(resolutions, args.repeat, f"{args.busy} busy")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
