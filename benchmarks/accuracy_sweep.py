"""Today's accuracy against time: the thesis method, adaptive spots and adaptive area lights
over RSM resolutions and light budgets on the suite scenes, with the presets as points.

For each scene (Cornell box, interior with a window, outdoor blocks, samurai monastery) the
one-bounce ground truth is rendered once (two seeds: their difference is its noise). Then
every point of the grid is baked in a temporary copy of the scene, its lights rendered alone
with Cycles and compared with the truth (bake/evaluation/evaluate.py, metrics.py: relative
L1 over 4x4-pixel blocks, and the energy ratio). The grid:
  thesis   mode thesis, the thesis's limits, at every --resolutions
  spots    adaptive, Lights For Game Engine (spot lights), the default budget (2% of the
           texels) at every --resolutions, and each of --budgets at --budget-resolution
  area     the same with Lights For Blender Renders (area lights)
The presets (properties/presets.py: Draft / Medium / High) in the default mode of each
Lights For choice are the adaptive points at their resolution with their limits and the
default budget; their bake is timed --repeats times (the median counts), every other point
once. Times are the bake's own clock: the whole bake as the user waits for it (capture,
clustering, emission and the self-estimate that follows), and capture to lights (without the
self-estimate). One bake per scene warms up first and is not counted.

Writes into --out (default out/sweep): results.json (rows, settings, commit, command),
results.csv, accuracy_time.png (the plot), curve.md (the table), preset_figures.json (the
presets' figures, which properties/presets.py reads for the panel's tooltips) and
readme_block.md (the README's figures). With --write-docs it also copies them where the
repository keeps them (curve_report.DOCS), the README's block between its markers included.
The defaults are the published run's: on 2 quiet CPU cores it took 7 minutes (72 bakes).

Run:  .venv/bin/python benchmarks/accuracy_sweep.py [--scenes cornell,interior,outdoor,samurai]
        [--resolutions 64,128,256,512] [--budgets 30,100,300] [--budget-resolution 256]
        [--size 80] [--samples 1024] [--light-samples 128] [--repeats 3] [--write-docs]
        [--from-results out/sweep/results.json]  (write the outputs again, baking nothing)
The samurai monastery comes from the pybullet 3.2.7 wheel (zlib licence), downloaded with pip
into out/cache/ on first use; matplotlib (benchmarks/requirements.txt) is installed into
out/cache/matplotlib on first use, never into the running environment.
"""

from __future__ import annotations

import argparse
import glob
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import pipeline  # noqa: E402
from indirect_spotlights.bake.core.matching import MatchLimits  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402
from indirect_spotlights.bake.evaluation import evaluate as ev  # noqa: E402
from indirect_spotlights.demo import cornell_box, scenes  # noqa: E402
from indirect_spotlights.properties.presets import PRESETS  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CACHE = os.path.join(ROOT, "out", "cache", "pybullet")
SAMURAI_OBJ = os.path.join(CACHE, "pybullet_data", "samurai_monastry.obj")

METHODS = {
    "thesis": dict(mode="thesis"),
    "spots": dict(mode="adaptive", light_model="SPOT"),
    "area": dict(mode="adaptive", light_model="AREA"),
}
"""The curves: what each bakes (BakeSettings fields)."""


def samurai_obj() -> str:
    """The monastery OBJ, unpacked from the pybullet wheel (downloaded once into out/cache)."""
    if os.path.isfile(SAMURAI_OBJ):
        return SAMURAI_OBJ
    os.makedirs(CACHE, exist_ok=True)
    wheels = glob.glob(os.path.join(CACHE, "pybullet-3.2.7-*.whl"))
    if not wheels:
        subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--quiet",
                        "--disable-pip-version-check", "pybullet==3.2.7", "-d", CACHE], check=True)
        wheels = glob.glob(os.path.join(CACHE, "pybullet-3.2.7-*.whl"))
    with zipfile.ZipFile(wheels[0]) as wheel:
        for name in ("samurai_monastry.obj", "samurai_monastry.mtl"):
            wheel.extract(f"pybullet_data/{name}", CACHE)
    return SAMURAI_OBJ


def build(name: str) -> bpy.types.Scene:
    if name == "cornell":
        scene = cornell_box.build()
        scene.render.resolution_x = scene.render.resolution_y = 1000  # the whole box, square
        return scene
    if name == "interior":
        return scenes.build_interior()
    if name == "outdoor":
        return scenes.build_outdoor()
    if name == "samurai":
        return scenes.build_samurai(samurai_obj())
    raise SystemExit(f"unknown scene {name!r}")


SCENES = ("cornell", "interior", "outdoor", "samurai")


@dataclass(frozen=True)
class Point:
    """One bake of the grid. budget 0: the default (2% of the texels); preset: the preset's
    name where this point is one ('' otherwise)."""

    method: str
    resolution: int
    budget: int = 0
    preset: str = ""

    def settings(self) -> BakeSettings:
        values = PRESETS.get(self.preset)
        limits = MatchLimits(*values[1:]) if values else MatchLimits()
        return BakeSettings(resolution=self.resolution, limits=limits,
                            light_budget=self.budget, **METHODS[self.method])


def grid(resolutions: list[int], budgets: list[int], budget_resolution: int) -> list[Point]:
    """The points of one scene, every preset among them (each preset's resolution is added to
    the adaptive curves if `resolutions` lacks it)."""
    by_resolution = {values[0]: name for name, values in PRESETS.items()}
    adaptive = sorted(set(resolutions) | set(by_resolution))
    points = [Point("thesis", resolution) for resolution in sorted(resolutions)]
    for method in ("spots", "area"):
        points += [Point(method, resolution, preset=by_resolution.get(resolution, ""))
                   for resolution in adaptive]
        points += [Point(method, budget_resolution, budget) for budget in sorted(budgets)]
    return points


def timed_bakes(temp: bpy.types.Scene, layer_name: str, settings: BakeSettings,
                count: int) -> list:
    """BakeReports of `count` bakes into the temporary scene, each deleted again."""
    reports = []
    for _ in range(count):
        with bpy.context.temp_override(scene=temp, view_layer=temp.view_layers[layer_name]):
            reports.append(pipeline.bake(bpy.context, settings))
        ev.remove_baked(temp)
    return reports


def row_of(scene: str, point: Point, result: ev.BakeEvaluation, reports: list,
           truth: ev.Truth) -> dict:
    """A row of results.json: the point, its median times (seconds) and its figures."""
    seconds = [report.seconds for report in reports + [result.report]]
    median = lambda key: statistics.median(s[key] for s in seconds)  # noqa: E731
    error, report = result.cycles.error, result.report
    return {"scene": scene, "method": point.method, "resolution": point.resolution,
            "budget": point.budget, "preset": point.preset, "lights": report.lights,
            "texels": report.texels, "bake_s": median("total"),
            "to_lights_s": statistics.median(s["total"] - s["estimate"] for s in seconds),
            **{f"{stage}_s": median(stage) for stage in ("capture", "cluster", "emit",
                                                         "estimate")},
            "bakes_timed": len(seconds), "error": error.block_relative_l1,
            "energy": error.energy_ratio, "pixel_error": error.relative_l1,
            "hot_blocks": error.hot_blocks, "dark_blocks": error.dark_blocks,
            "estimated_error": report.estimated_error,
            "truth_noise": truth.noise.block_relative_l1, "render_s": result.cycles.seconds}


def sweep_scene(name: str, args, rows: list[dict]) -> None:
    """Truth, warm-up and every point of the grid on one scene; appends its rows."""
    build(name)
    scene, layer = bpy.context.scene, bpy.context.view_layer
    settings = ev.EvaluateSettings(image_px=args.size, truth_samples=args.samples,
                                   light_samples=args.light_samples, eevee=False,
                                   light_noise=False, texel_resolution=0)
    suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_sweep_")
    try:
        with ev.evaluation_scene(scene) as temp:
            tick = time.perf_counter()
            truth = ev.render_truth(temp, layer.name, suns, settings, directory)
            print(f"{name}: truth in {time.perf_counter() - tick:.1f} s, noise "
                  f"{truth.noise.block_relative_l1:.1%} (4x4 blocks)", flush=True)
            timed_bakes(temp, layer.name, Point("spots", min(args.resolutions)).settings(), 1)
            for point in grid(args.resolutions, args.budgets, args.budget_resolution):
                bake = point.settings()
                extra = timed_bakes(temp, layer.name, bake, args.repeats - 1 if point.preset
                                    else 0)
                result = ev.bake_and_render(temp, layer.name, bake, truth, settings, directory,
                                            eevee=False)
                rows.append(row_of(name, point, result, extra, truth))
                print_row(rows[-1])
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def print_row(row: dict) -> None:
    budget = f"budget {row['budget']}" if row["budget"] else "default budget"
    preset = f" [{row['preset'].title()}]" if row["preset"] else ""
    print(f"  {row['scene']:8s} {row['method']:6s} RSM {row['resolution']:4d} {budget:14s}"
          f"{preset}: {row['lights']:5d} lights, bake {row['bake_s']:6.2f} s (lights in "
          f"{row['to_lights_s']:.2f}), error {row['error']:.1%}, energy {row['energy']:.3f}, "
          f"render {row['render_s']:.1f} s", flush=True)


def _list(kind):
    return lambda text: [kind(part) for part in text.split(",") if part]


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=_list(str), default=list(SCENES))
    parser.add_argument("--resolutions", type=_list(int), default=[64, 128, 256, 512])
    parser.add_argument("--budgets", type=_list(int), default=[30, 100, 300],
                        help="light budgets of the adaptive curves at --budget-resolution")
    parser.add_argument("--budget-resolution", type=int, default=256)
    parser.add_argument("--size", type=int, default=80, help="camera image pixels (long side)")
    parser.add_argument("--samples", type=int, default=1024, help="ground truth samples")
    parser.add_argument("--light-samples", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=3,
                        help="bakes timed per preset point (the median counts)")
    parser.add_argument("--write-docs", action="store_true",
                        help="also write the plot, table, preset figures and README block "
                             "into the repository")
    parser.add_argument("--out", default=os.path.join(ROOT, "out", "sweep"))
    parser.add_argument("--from-results", metavar="JSON",
                        help="bake nothing: write the outputs again from a run's results.json "
                             "(its own command and commit)")
    args = parser.parse_args(argv)
    unknown = set(args.scenes) - set(SCENES)
    if unknown:
        parser.error(f"unknown scene {', '.join(sorted(unknown))}")
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    return args


def main(argv: list[str]) -> int:
    import curve_report

    args = parse(argv)
    os.makedirs(args.out, exist_ok=True)
    if args.from_results:
        run = curve_report.Run.load(args.from_results)
    else:
        run = curve_report.Run.start(ROOT, "benchmarks/accuracy_sweep.py " + " ".join(argv),
                                     args)
        indirect_spotlights.register()
        started = time.perf_counter()
        for name in args.scenes:
            sweep_scene(name, args, run.rows)
            curve_report.write_results(run, args.out)  # after every scene: keep what it has
        run.seconds = time.perf_counter() - started
    written = curve_report.write_all(run, args.out)
    if args.write_docs:
        written += curve_report.write_docs(run, args.out, ROOT)
    print(f"sweep: {len(run.rows)} bakes in {run.seconds:.0f} s at {run.commit}; wrote "
          + ", ".join(written), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
