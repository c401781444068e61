"""The adaptive clustering at RSM 256 before and after its speed-up, idle and on busy cores.

The Cornell box and the 12 m block level (block_level.py), adaptive bakes with spot and with
area lights, each baked with the product's clustering and self-estimate ("after") and with
the code before the speed-up ("before": adaptive_before.py, patched in for the bake),
alternating, in one process. Per cell, the fastest of --repeat: the clustering itself
(refine.adaptive_label_steps: the splits and their estimates), the rest of the cluster stage
(the steering and return rays, reach, area shapes, shadows), the self-estimate stage and the
whole bake; and whether both bakes gave the same lights (matrix, power, colour, size, each
to 1e-9 relative) and the same estimated error (to 1e-9 relative). Then the same while --busy
processes spin on the cores (blas_threads.busy_cores). (synthetic_level.py's NumPy map of the
12 m level does not serve here: with the texels as receivers, every texel faces up and no
light reaches a receiver, so nothing splits.)

Run: .venv/bin/python benchmarks/adaptive_clustering.py [--resolution 256] [--repeat 3]
       [--busy 2]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import adaptive_before  # noqa: E402
from blas_threads import busy_cores  # noqa: E402
from block_level import build_block_level  # noqa: E402

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import emit  # noqa: E402
from indirect_spotlights.bake.blender.pipeline import bake  # noqa: E402
from indirect_spotlights.bake.core import refine  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402
from indirect_spotlights.demo import cornell_box  # noqa: E402

VARIANTS = ("before", "after")
SCENES = {"Cornell box": cornell_box.build, "12 m level": build_block_level}
MODELS = ("SPOT", "AREA")


def _timed(steps, clock: list):
    """The generator `steps`, its own seconds (not its caller's) added to clock[0]."""
    start = time.perf_counter()
    try:
        while True:
            value = next(steps)
            clock[0] += time.perf_counter() - start
            yield value
            start = time.perf_counter()
    except StopIteration as stop:
        clock[0] += time.perf_counter() - start
        return stop.value


def _before_steps(*args, report_error: bool = True, **kwargs):
    return adaptive_before.adaptive_label_steps(*args, **kwargs)


@contextlib.contextmanager
def variant(name: str, clock: list):
    """Within the block a bake clusters and estimates with the `name` code, and clock[0]
    gathers the clustering's seconds."""
    steps = refine.adaptive_label_steps if name == "after" else _before_steps
    kept = refine.adaptive_label_steps, refine.estimated_error
    refine.adaptive_label_steps = lambda *args, **kwargs: _timed(steps(*args, **kwargs), clock)
    if name == "before":
        refine.estimated_error = adaptive_before.estimated_error
    try:
        yield
    finally:
        refine.adaptive_label_steps, refine.estimated_error = kept


def _lights() -> np.ndarray:
    """(k, 24) the generated lights, sorted: matrix, power, colour, sizes."""
    rows = []
    for ob in emit.generated_lights(bpy.context.scene):
        data = ob.data
        sizes = ((data.size, data.size_y) if data.type == "AREA"
                 else (data.spot_size, data.shadow_soft_size))
        rows.append([value for row in ob.matrix_world for value in row]
                    + [data.energy, *data.color, *sizes, float(ob.hide_render)])
    return np.array(sorted(rows))


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 1e-9 * np.maximum(np.abs(a), 1.0)))


def _bake(name: str, model: str, resolution: int) -> dict:
    clock = [0.0]
    with variant(name, clock):
        report = bake(bpy.context, BakeSettings(mode="adaptive", resolution=resolution,
                                                light_model=model))
    return {"clustering": clock[0], "rest": report.seconds["cluster"] - clock[0],
            "estimate": report.seconds["estimate"], "bake": report.seconds["total"],
            "lights": _lights(), "error": report.estimated_error}


def measure(label: str, resolution: int, repeat: int) -> None:
    for scene, build in SCENES.items():
        build()
        for model in MODELS:
            _bake("after", model, resolution)  # warm: the first render, the tree
            best = {name: {} for name in VARIANTS}
            runs = {}
            for _ in range(repeat):
                for name in VARIANTS:
                    runs[name] = _bake(name, model, resolution)
                    for stage in ("clustering", "rest", "estimate", "bake"):
                        best[name][stage] = min(best[name].get(stage, np.inf),
                                                runs[name][stage])
            before, after = runs["before"], runs["after"]
            cells = [f"{best['before'][stage]:.2f} / {best['after'][stage]:.2f} "
                     f"({best['before'][stage] / max(best['after'][stage], 1e-9):.1f}x)"
                     for stage in ("clustering", "rest", "estimate", "bake")]
            same_error = abs(before["error"] - after["error"]) <= 1e-9 * abs(before["error"])
            print(f"| {label} | {scene} | {model.lower()} | {len(after['lights'])} | "
                  + " | ".join(cells)
                  + f" | {_same(before['lights'], after['lights'])} | {same_error} "
                  f"| {os.getloadavg()[0]:.1f} |", flush=True)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--busy", type=int, default=2)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    print(f"RSM {args.resolution}, fastest of {args.repeat}, seconds before / after (ratio)")
    print("| cores | level | light model | lights | clustering s | rest of the cluster stage s "
          "| self-estimate s | whole bake s | same lights | same estimate | load average |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for label, busy in (("idle", contextlib.nullcontext()),
                        (f"{args.busy} busy", busy_cores(args.busy, 3600.0))):
        with busy:
            measure(label, args.resolution, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
