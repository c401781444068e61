"""Adaptive bakes at growing capture sizes: light count, cluster-stage seconds and where they go.

Issue #35's goals: the same level at RSM 256, 512 and 1024 gets light counts within +-15% of
each other (the default budget is set by a 256 capture's texels, refine.default_budget);
the adaptive cluster stage costs at most 3 s per million texels and the thesis's 1.5 s.
This script bakes suite levels (level_suite.build) at each resolution with each method, in
one process, and prints per bake: lit texels, lights, the cluster stage's seconds and seconds
per million texels, and its parts (each function's own clock; "rest" is what none of them
holds: aggregation, anchoring, ray casts of return lights, bookkeeping).

Run: .venv/bin/python benchmarks/adaptive_scale.py [--levels outdoor,interior]
     [--resolutions 256,512,1024] [--methods thesis,spots,area]
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import inspect
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from level_suite import METHODS, build  # noqa: E402

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import pipeline  # noqa: E402
from indirect_spotlights.bake.blender.pipeline import bake  # noqa: E402
from indirect_spotlights.bake.core import (clustering, landing, refine, scene_decisions,  # noqa: E402
                                           solve, unblind)
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402

PARTS = {
    "splits": (refine, "adaptive_label_steps"),
    "thesis": (clustering, "cluster_steps"),
    "reach": (scene_decisions, "decide_reach"),
    "landing": (landing, "landing_receivers"),
    "return rays": (landing, "return_rays"),
    "choice": (refine, "estimated_error"),
    "blind": (unblind, "blind"),
    "shadows": (solve, "_shadow_flags"),
    "area": (solve, "_shape_area_lights"),
}
"""Named parts of the cluster stage: (module, function), timed where the bake calls them."""


@contextlib.contextmanager
def timed_parts(seconds: dict):
    """While inside, each PARTS function adds its wall seconds to seconds[name] while a
    sun's solve (the cluster stage) runs: the self-estimate after it casts landing
    receivers and estimates too."""
    inside = [False]
    originals = [(pipeline, "solve_steps", pipeline.solve_steps)]

    def solve_steps(*args, **kwargs):
        inside[0] = True
        try:
            return (yield from originals[0][2](*args, **kwargs))
        finally:
            inside[0] = False

    pipeline.solve_steps = solve_steps
    for name, (module, attribute) in PARTS.items():
        function = getattr(module, attribute)
        originals.append((module, attribute, function))
        setattr(module, attribute, _timer(function, name, seconds, inside))
    try:
        yield
    finally:
        for module, attribute, function in originals:
            setattr(module, attribute, function)


def _timer(function, name: str, seconds: dict, inside: list):
    def add(elapsed_s: float) -> None:
        if inside[0]:
            seconds[name] = seconds.get(name, 0.0) + elapsed_s

    if inspect.isgeneratorfunction(function):
        @functools.wraps(function)
        def generator(*args, **kwargs):
            steps = function(*args, **kwargs)
            value = None
            while True:
                tick = time.perf_counter()
                try:
                    fraction = steps.send(value)
                except StopIteration as done:
                    add(time.perf_counter() - tick)
                    return done.value
                add(time.perf_counter() - tick)
                value = yield fraction
        return generator

    @functools.wraps(function)
    def plain(*args, **kwargs):
        tick = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            add(time.perf_counter() - tick)
    return plain


def row(level: str, method: str, resolution: int) -> str:
    seconds: dict = {}
    with timed_parts(seconds):
        report = bake(bpy.context, BakeSettings(resolution=resolution, **METHODS[method]))
    cluster_s = report.seconds["cluster"]
    parts = " ".join(f"{name} {seconds[name]:.2f}" for name in PARTS if seconds.get(name))
    rest = cluster_s - sum(seconds.values())
    return (f"| {level} | {method} | {resolution} | {report.texels:,} | {report.lights:,} | "
            f"{cluster_s:.2f} | {cluster_s / report.texels * 1e6:.2f} | {parts} rest "
            f"{rest:.2f} |")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--levels", default="outdoor,interior")
    parser.add_argument("--resolutions", default="256,512,1024")
    parser.add_argument("--methods", default="thesis,spots,area")
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    print(f"Blender {bpy.app.version_string}; {os.cpu_count()} cores")
    print("| level | method | RSM | texels | lights | cluster s | s per M texels | parts (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for level in args.levels.split(","):
        build(level)
        # A first small bake: Blender's first render and the module imports are not measured.
        bake(bpy.context, BakeSettings(resolution=64))
        for resolution in (int(value) for value in args.resolutions.split(",")):
            for method in args.methods.split(","):
                print(row(level, method, resolution), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
