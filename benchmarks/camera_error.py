"""The bake's own error where the camera looks (report.camera_error, bake/core/seen_error.py)
beside the error measured with Cycles in the recorded table (docs/levels-recorded.json: the
lights rendered alone against Cycles' one-bounce truth, 96 px, RSM 256), and what the figure
costs.

Bakes each level of the suite (level_suite.py) with each method at RSM 256, as the button
does (no rendering), and prints per bake: the figure, its spread over --seeds other gather
seeds (its own noise), the measured error, their ratio, the figure's seconds and the bake's
(with the figure once), and the range the panel shows with whether the measured error lies
in it. --gather sets the gather rays per receiver (seen_error.GATHER_RAYS).

Run: .venv/bin/python benchmarks/camera_error.py [--scenes cornell,nave] [--methods
        thesis,spots,area] [--gather 128] [--seeds 2] [--out out/camera_error.md]
        [--measured out/levels/results.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
METHODS = ("thesis", "spots", "area")


def _recorded(path: str | None = None) -> dict:
    """(scene, method) -> measured error at RSM 256: the rows of a level_suite results.json
    at path, else of the recorded table (docs/levels-recorded.json)."""
    path = path or os.path.join(ROOT, "docs", "levels-recorded.json")
    with open(path, encoding="utf-8") as stream:
        rows = json.load(stream)["rows"]
    return {(row["scene"], row["method"]): row["error"] for row in rows
            if int(row.get("resolution", 256)) == 256}


def _with_spread(seen_error, seeds: int, spreads: list, seconds: list, found: list):
    """seen_error.camera_error, also run with `seeds` other seeds: how far they stray from
    the first goes into spreads, the first's seconds into seconds, the first into found."""
    original = seen_error.camera_error

    def camera_error(*args):
        tick = time.perf_counter()
        first = original(*args)
        seconds.append(time.perf_counter() - tick)
        others, kept = [], seen_error.SEED
        try:
            for extra in range(seeds):
                seen_error.SEED = kept + 100 * (extra + 1)
                others.append(original(*args))
        finally:
            seen_error.SEED = kept
        if first is not None:
            spreads.append(max([abs(other.error - first.error) for other in others
                                if other is not None], default=0.0))
            found.append(first)
        return first

    return camera_error


def _row(name, method, report, found, spread, figure_s, measured) -> str:
    figure = report.camera_error
    shown = "none" if figure is None else f"{figure:.1%}"
    ratio = "" if figure is None or not measured else f"{figure / measured:.2f}"
    low, high = report.camera_range or (0.0, 0.0)
    said = f"under {high:.1%}" if low <= 0.0 else f"{low:.1%}–{high:.1%}"
    inside = "" if measured is None else ("yes" if low <= measured <= high else "**no**")
    raw = " / ".join(f"{one.raw:.1%} / {one.noise:.1%}" for one in found)
    seconds = report.seconds
    return (f"| {name} | {method} | {shown} | {raw} | ±{spread:.1%} | {said} | {inside} | "
            f"{'' if measured is None else f'{measured:.1%}'} | {ratio} | "
            f"{figure_s:.2f} | {seconds['total'] - seconds['estimate'] + figure_s:.2f} |")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default=None, help="comma-separated; all by default")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--gather", type=int, default=None, help="gather rays per receiver")
    parser.add_argument("--seeds", type=int, default=2, help="other gather seeds, for noise")
    parser.add_argument("--out", default=None, help="also write the table to this file")
    parser.add_argument("--measured", default=None,
                        help="a level_suite results.json (RSM 256) to compare with, instead "
                             "of docs/levels-recorded.json")
    args = parser.parse_args(argv)

    import bpy
    import level_suite
    import indirect_spotlights
    from indirect_spotlights.bake.blender.pipeline import bake
    from indirect_spotlights.bake.core import seen_error
    from indirect_spotlights.bake.core.settings import BakeSettings

    if args.gather:
        seen_error.GATHER_RAYS = args.gather
    spreads: list[float] = []
    seconds: list[float] = []
    found: list = []
    seen_error.camera_error = _with_spread(seen_error, args.seeds, spreads, seconds, found)
    indirect_spotlights.register()
    recorded = _recorded(args.measured)
    scenes = args.scenes.split(",") if args.scenes else list(level_suite.SCENES)
    lines = [f"`benchmarks/camera_error.py {' '.join(argv)}` (bpy {bpy.app.version_string}, "
             f"{seen_error.GATHER_RAYS} gather rays)", "",
             "| level | bake | figure | raw / truth noise | figure's noise | shown | measured inside "
             "| measured | figure / measured | figure s | bake s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    for name in scenes:
        for method in args.methods.split(","):
            level_suite.build(name)
            spreads.clear()
            seconds.clear()
            found.clear()
            report = bake(bpy.context, BakeSettings(resolution=256,
                                                    **level_suite.METHODS[method]))
            lines.append(_row(name, method, report, found, max(spreads, default=0.0),
                              sum(seconds),
                              recorded.get((name, method))))
            print(lines[-1], flush=True)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as stream:
            stream.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
