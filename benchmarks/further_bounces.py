"""Further bounces against Cycles with 2 and 3 diffuse bounces, on the suite scenes.

For each scene (out/suite/*.blend, from benchmarks/suite_blends.py) the ground truth is
rendered with 1, 2 and 3 diffuse bounces (DiffInd, two seeds each, evaluation/evaluate.py): the
truths' energies give each further bounce's real share of the first bounce's light in the
camera's view, to hold against the bake's estimate. Then the scene is baked with max bounces
1, 2 and 3 (the bake decides which further bounces to simulate) and the lights alone are
rendered with Cycles and compared with each truth of as many bounces or more.

Run: .venv/bin/python benchmarks/further_bounces.py [--scenes cornell,interior,outdoor,samurai]
        [--size 64] [--samples 64] [--resolution 128] [--json out/further_bounces.json]
Prints one line per scene, bake and truth, and writes every figure as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from dataclasses import replace

import bpy

import indirect_spotlights
from indirect_spotlights.bake.evaluation import evaluate as ev
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _bake_and_render(temp, layer, bake_settings, truth, settings, directory):
    try:
        with bpy.context.temp_override(scene=temp, view_layer=temp.view_layers[layer]):
            report = bake(bpy.context, bake_settings)
        lights = ev.render_lights(temp, layer, "CYCLES", truth, settings, directory)
    finally:
        ev.remove_baked(temp)
    return report, lights


def run_scene(name: str, args) -> list[dict]:
    bpy.ops.wm.open_mainfile(filepath=os.path.join(args.suite, f"{name}.blend"))
    scene, layer = bpy.context.scene, bpy.context.view_layer.name
    base = ev.EvaluateSettings(bake=BakeSettings(mode="thesis", resolution=args.resolution),
                               image_px=args.size, truth_samples=args.samples,
                               light_samples=args.samples, eevee=False, light_noise=False,
                               texel_resolution=0)
    suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"
            and not ob.hide_render]
    rows = []
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_bounces_")
    try:
        with ev.evaluation_scene(scene) as temp:
            truths = {}
            for bounces in (1, 2, 3):
                truths[bounces] = ev.render_truth(temp, layer, suns,
                                                  replace(base, bounces=bounces), directory)
            energy = {n: float(truth.image[truth.mask].sum()) for n, truth in truths.items()}
            shares = {"bounce 2": energy[2] / energy[1] - 1.0,
                      "bounce 3": (energy[3] - energy[2]) / energy[1]}
            print(f"{name}: the truths' further bounces, in the camera's view: bounce 2 "
                  f"{shares['bounce 2']:.1%}, bounce 3 {shares['bounce 3']:.1%} of bounce 1",
                  flush=True)
            for max_bounces in (1, 2, 3):
                settings = replace(base, bake=replace(base.bake, max_bounces=max_bounces))
                # The lights do not depend on the truth they are compared with: render once.
                report, lights = _bake_and_render(temp, layer, settings.bake, truths[1],
                                                  settings, directory)
                for bounces, truth in truths.items():
                    if max_bounces > bounces:
                        continue
                    error = ev.metrics.compare(lights.image, truth.image, truth.mask)
                    row = {"scene": name, "truth_bounces": bounces, "max_bounces": max_bounces,
                           "lights": report.lights, "bake_s": report.seconds["total"],
                           "bounce_s": report.seconds.get("bounces", 0.0),
                           "error": error.block_relative_l1, "energy_ratio": error.energy_ratio,
                           "truth_noise": truth.noise.block_relative_l1,
                           "truth_shares": shares,
                           "decisions": report.decisions}
                    rows.append(row)
                    decided = "; ".join(f"{d['effect']} {d['decided']} "
                                        f"({d['figures']['estimated_fraction']:.1%})"
                                        for d in report.decisions) or "-"
                    print(f"{name}: truth {bounces} bounces, bake max {max_bounces}: "
                          f"{report.lights} lights, bake {report.seconds['total']:.2f} s, "
                          f"error {error.block_relative_l1:.1%}, energy "
                          f"{error.energy_ratio:.3f} (truth noise "
                          f"{truth.noise.block_relative_l1:.1%}); {decided}", flush=True)
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    return rows


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="cornell,interior,outdoor,samurai")
    parser.add_argument("--suite", default=os.path.join(ROOT, "out", "suite"))
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--samples", type=int, default=64)
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--json", default=os.path.join(ROOT, "out", "further_bounces.json"))
    args = parser.parse_args(argv)
    if not hasattr(bpy.types.Scene, "indirect_spotlights"):
        indirect_spotlights.register()
    rows = []
    started = time.perf_counter()
    for name in args.scenes.split(","):
        rows.extend(run_scene(name, args))
    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    with open(args.json, "w", encoding="utf-8") as stream:
        json.dump(rows, stream, indent=2)
    print(f"wrote {args.json} in {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
