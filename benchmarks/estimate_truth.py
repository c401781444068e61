"""The bake's self-estimate against the rendered error, scenes x modes.

For each scene the one-bounce ground truth is rendered once; then thesis, adaptive spots and
adaptive area lights are baked at one RSM resolution and their lights rendered with Cycles
(evaluation/evaluate.py). Each row prints the measured error (block L1 against the truth), the
truth's own noise, the bake's estimate as shown (est), and what the estimate would be with its
area lights as one softened point each (as before the rectangles), each with its ratio to the measured error; then the range the bake
shows (estimate.shown_range) and whether the measured error lies in it.

Run:  PYTHONPATH=... python benchmarks/estimate_truth.py [--scenes cornell,interior,...]
        [--resolution 64] [--size 64] [--samples 128]
Scenes: cornell, interior, outdoor, samurai (benchmarks/accuracy_sweep.py), cloister, hall
(benchmarks/occluded_levels.py), nave, storeys (benchmarks/enclosed_levels.py).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.core import estimate, refine  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402
from indirect_spotlights.bake.evaluation import evaluate as ev  # noqa: E402

import accuracy_sweep  # noqa: E402
import enclosed_levels  # noqa: E402
import occluded_levels  # noqa: E402
from recording import Recorder  # noqa: E402

MODES = {"thesis": {"mode": "thesis"}, "thesis area": {"mode": "thesis", "light_model": "AREA"},
         "adaptive spot": {"mode": "adaptive"},
         "adaptive area": {"mode": "adaptive", "light_model": "AREA"}}


def build(name: str) -> None:
    if name in occluded_levels.BUILDERS:
        occluded_levels.build(name)
    elif name in enclosed_levels.BUILDERS:
        enclosed_levels.build(name)
    else:
        accuracy_sweep.build(name)


def as_points(recorder: Recorder) -> float:
    """The last bake's estimate with its area lights as one softened point each (one sun in
    every scene here). The pipeline passes the rectangles as the ninth argument."""
    args, kwargs = recorder.last
    return recorder.function(*args[:8], **kwargs)


def verdict(row: dict) -> str:
    """'yes' where the measured error lies in the shown range, 'noise' where it lies outside
    by no more than the truth's noise, else 'NO'."""
    low, high = row["range"]
    outside = max(low - row["measured"], row["measured"] - high, 0.0)
    return "yes" if outside == 0.0 else "noise" if outside <= row["noise"] else "NO"


def scene_rows(name: str, args, recorder: Recorder) -> list[dict]:
    build(name)
    scene, layer = bpy.context.scene, bpy.context.view_layer
    settings = ev.EvaluateSettings(image_px=args.size, truth_samples=args.samples,
                                   light_samples=args.samples, eevee=False,
                                   texel_resolution=0, light_noise=False)
    suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_estimate_")
    rows = []
    try:
        with ev.evaluation_scene(scene) as temp:
            truth = ev.render_truth(temp, layer.name, suns, settings, directory)
            for mode, options in MODES.items():
                bake = BakeSettings(resolution=args.resolution, **options)
                result = ev.bake_and_render(temp, layer.name, bake, truth, settings,
                                            directory, eevee=False)
                report = result.report
                rows.append({"scene": name, "mode": mode, "lights": report.lights,
                             "measured": result.cycles.error.block_relative_l1,
                             "noise": truth.noise.block_relative_l1,
                             "est": report.estimated_error, "point": as_points(recorder),
                             "range": estimate.shown_range(report.estimated_error,
                                                           bake.light_model),
                             "estimate_s": report.seconds["estimate"],
                             "bake_s": report.seconds["total"] - report.seconds["estimate"]})
                print_row(rows[-1])
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    return rows


def print_row(row: dict) -> None:
    measured = max(row["measured"], 1e-9)
    figures = " | ".join(f"{row[key]:.1%} ({row[key] / measured:.2f}x)" for key in ("est", "point"))
    print(f"| {row['scene']} | {row['mode']} | {row['lights']} | {row['measured']:.1%} | "
          f"{row['noise']:.1%} | {figures} | {estimate.range_text(*row['range'])} | "
          f"{verdict(row)} | {row['estimate_s']:.2f} / {row['bake_s']:.2f} |", flush=True)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default="cornell,interior,outdoor")
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--samples", type=int, default=128)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    recorder = Recorder(refine.estimated_error)
    refine.estimated_error = recorder
    print(f"RSM {args.resolution}, {args.size} px, {args.samples} samples, "
          f"load {os.getloadavg()[0]:.1f}; bpy {bpy.app.version_string}")
    print("| scene | mode | lights | measured | truth noise | estimate (ratio) | as one point "
          "(ratio) | shown | measured in it | estimate / rest of bake (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    tick = time.perf_counter()
    for name in args.scenes.split(","):
        scene_rows(name, args, recorder)
    print(f"{time.perf_counter() - tick:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
