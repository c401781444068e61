"""The level suite of issue #18: every method against Cycles on every kind of level.

For each scene the one-bounce ground truth is rendered once (two seeds, for its noise); then
the thesis defaults, adaptive spots, adaptive area lights and one spot per texel (shadows
On, the same RSM) are baked and their lights rendered alone with Cycles, and compared with
the truth (bake/evaluation/evaluate.py, metrics.py: the README's error, relative L1 over
4x4 blocks). For every bake it also measures whether each light sees its own texels: rays
from each light (its texel, half a texel off the surface) to up to visibility.SAMPLES of
its cluster's texels, cast with the bake's own ray caster (bake/blender/surfaces.py):
"blind" is the share of the texel area held by lights that see less than half of their
texels' area, "median seen" the area-weighted median of the lights' seen shares.

Scenes: cornell, interior, outdoor, samurai (benchmarks/accuracy_sweep.py; the monastery
comes from the pybullet wheel, see there), nave, storeys (benchmarks/enclosed_levels.py),
hall, cloister (benchmarks/occluded_levels.py), basilica, castle
(benchmarks/pillared_levels.py).

Writes --out (default out/levels): results.json, table.md (the markdown table, headed by
the command), <scene>/<method>/*.png (truth | one spot per texel | baked; differences),
<scene>/sheet.png (a row per method: truth | baked | difference, three times enlarged).

Run: .venv/bin/python benchmarks/level_suite.py [--scenes nave,storeys] [--methods
        thesis,spots,area,texel (also spots-on, area-on: adaptive with shadows On; draft,
        thesis-draft: Live's drafts now and before)] [--resolution 128] [--size 64] [--samples 1024]
        [--light-samples 128] [--dark-light-samples 0] [--light-noise] [--append]
        [--receivers 1024]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import sys
import tempfile
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import pipeline  # noqa: E402
from indirect_spotlights.bake.core import estimate, landing, ownership  # noqa: E402
from indirect_spotlights.bake.core import visibility  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402
from indirect_spotlights.bake.evaluation import evaluate as ev  # noqa: E402
from indirect_spotlights.bake.evaluation import metrics, png  # noqa: E402

import accuracy_sweep  # noqa: E402
import enclosed_levels  # noqa: E402
import occluded_levels  # noqa: E402
import pillared_levels  # noqa: E402

ROOT = accuracy_sweep.ROOT
SCENES = ("cornell", "interior", "outdoor", "samurai", "nave", "storeys", "hall", "cloister",
          "basilica", "castle")
METHODS = {
    "thesis": dict(mode="thesis"),
    "spots": dict(mode="adaptive", light_model="SPOT"),
    "area": dict(mode="adaptive", light_model="AREA"),
    "texel": dict(mode="texel", shadows="ON"),
    "thesis-area": dict(mode="thesis", light_model="AREA"),
    "spots-own": dict(mode="adaptive", light_model="SPOT"),
    "area-own": dict(mode="adaptive", light_model="AREA"),
    "spots-unmerged": dict(mode="adaptive", light_model="SPOT"),
    "area-unmerged": dict(mode="adaptive", light_model="AREA"),
    "spots-on": dict(mode="adaptive", light_model="SPOT", shadows="ON"),
    "area-on": dict(mode="adaptive", light_model="AREA", shadows="ON"),
    # Live's drafts (bake/blender/live.py draft_settings, DRAFT_FIXED), and the thesis
    # drafts that they replaced.
    "draft": dict(mode="draft", shadows="ON"),
    "thesis-draft": dict(mode="thesis", shadows="ON"),
}
FIXED = {"draft": ("reach",), "thesis-draft": ("reach",), "spots-own": ("choice",),
         "area-own": ("choice",), "spots-unmerged": ("choice", "reach"),
         "area-unmerged": ("choice", "reach")}
"""The decisions a method's bakes make the fixed way (BakeSettings.fixed_effects)."""
DEFAULT_METHODS = ("thesis", "spots", "area", "texel")
DARK = ("nave", "hall", "basilica", "castle")
"""Closed buildings whose lit share is small: hundreds of lights near their surfaces make
the lights' own Cycles render noisy (the basilica's adaptive spots: 34.6% between two seeds
at 256 samples, 8.8% at 2,048), so their lights render with --dark-light-samples."""
LABELS = {"thesis": "thesis defaults", "spots": "adaptive spots", "area": "adaptive area",
          "thesis-area": "thesis, area lights",
          "spots-own": "adaptive spots, never the thesis",
          "area-own": "adaptive area, never the thesis",
          "spots-unmerged": "adaptive spots, no negligible-light merge (nor reach)",
          "area-unmerged": "adaptive area, no negligible-light merge (nor reach)",
          "texel": "one spot per texel (shadows On)", "spots-on": "adaptive spots, shadows On",
          "area-on": "adaptive area, shadows On", "draft": "Live draft (grid)",
          "thesis-draft": "Live draft before (thesis, shadows On)"}


def build(name: str) -> bpy.types.Scene:
    if name in enclosed_levels.BUILDERS:
        return enclosed_levels.build(name)
    if name in occluded_levels.BUILDERS:
        return occluded_levels.build(name)
    if name in pillared_levels.BUILDERS:
        return pillared_levels.build(name)
    return accuracy_sweep.build(name)


@contextlib.contextmanager
def measured_sight(found: list):
    """While inside, every sun's solve also measures whether its lights see their texels:
    appends visibility.blind_summary(...) of each solve to `found`."""
    original = pipeline.solve_steps

    def solve_steps(rsm, settings, limits, level, sun_color=(1.0, 1.0, 1.0)):
        solved = yield from original(rsm, settings, limits, level, sun_color)
        lights = solved.lights
        local_m = rsm.positions_m - rsm.origin_m
        shares = visibility.visible_shares(
            landing.visibility_test(level.rays, rsm.origin_m), lights.labels,
            lights.positions_m, lights.directions, local_m, rsm.normals, rsm.surface_area_m2,
            estimate.position_hash(local_m), rsm.texel_size_m)
        area = np.bincount(lights.labels, weights=rsm.surface_area_m2, minlength=lights.count)
        landed = landing.landing_receivers(
            level.rays, rsm.positions_m, rsm.normals, rsm.flux_w, rsm.origin_m,
            estimate.HELD_OUT_RECEIVERS, estimate.HELD_OUT_SEED, level.reach_m)
        found.append({**visibility.blind_summary(shares, area),
                      "landed_seen_share": visibility.landed_seen_share(
                          landed.visible, lights.labels, lights.positions_m,
                          lights.directions, local_m, rsm.normals, landed.sources,
                          rsm.texel_size_m)})
        return solved

    pipeline.solve_steps = solve_steps
    try:
        yield
    finally:
        pipeline.solve_steps = original


def run_scene(name: str, args, rows: list[dict]) -> None:
    build(name)
    scene, layer = bpy.context.scene, bpy.context.view_layer
    light_samples = max(args.light_samples, args.dark_light_samples if name in DARK else 0)
    settings = ev.EvaluateSettings(image_px=args.size, truth_samples=args.samples,
                                   light_samples=light_samples, eevee=False,
                                   light_noise=args.light_noise, texel_resolution=0)
    suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_levels_")
    results = {}
    try:
        with ev.evaluation_scene(scene) as temp:
            tick = time.perf_counter()
            truth = ev.render_truth(temp, layer.name, suns, settings, directory)
            print(f"{name}: truth in {time.perf_counter() - tick:.1f} s, noise "
                  f"{truth.noise.block_relative_l1:.1%}", flush=True)
            for resolution, method in ((r, m) for r in args.resolutions for m in args.methods):
                bake = BakeSettings(resolution=resolution, **METHODS[method],
                                    fixed_effects=frozenset(FIXED.get(method, ())))
                sight: list[dict] = []
                with measured_sight(sight):
                    result = ev.bake_and_render(temp, layer.name, bake, truth, settings,
                                                directory, eevee=False)
                results[method] = result
                rows.append(row_of(name, method, result, truth, sight))
                rows[-1]["light_samples"] = light_samples
                print_row(rows[-1])
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    for method, result in results.items():
        folder = os.path.join(args.out, name, method)
        os.makedirs(folder, exist_ok=True)
        ev.write_pictures(folder, truth, result, results.get("texel"))
    png.write_png(os.path.join(args.out, name, "sheet.png"), sheet(truth, results))


def sheet(truth: ev.Truth, results: dict, scale_px: int = 3) -> np.ndarray:
    """One picture of a scene's bakes, each pixel scale_px times: a row per method (in
    METHODS order), ground truth | the method's lights (Cycles) | their difference (|b - g|,
    0-0.5 of the display scale black-white), one exposure for all."""
    scale = metrics.display_scale(truth.image, truth.mask)
    rows = []
    for method in (m for m in METHODS if m in results):
        image = results[method].cycles.image
        rows.append(metrics.side_by_side([
            metrics.to_display(truth.image * truth.mask[:, :, None], scale),
            metrics.to_display(image * truth.mask[:, :, None], scale),
            metrics.difference_image(image, truth.image, scale)]))
        rows.append(np.full((4, rows[-1].shape[1], 3), 255, dtype=np.uint8))
    joined = np.concatenate(rows[:-1])
    return np.repeat(np.repeat(joined, scale_px, axis=0), scale_px, axis=1)


def row_of(name: str, method: str, result: ev.BakeEvaluation, truth: ev.Truth,
           sight: list[dict]) -> dict:
    report, error = result.report, result.cycles.error
    # One sun per scene of the suite; with more, the first sun's figures.
    sighted = sight[0] if sight else {"blind_area_share": 0.0, "median_visible_share": 1.0,
                                   "landed_seen_share": 1.0}
    return {"scene": name, "method": method, "resolution": report.settings["resolution"],
            "lights": report.lights, "texels": report.texels,
            "error": error.block_relative_l1, "energy": error.energy_ratio,
            "truth_noise": truth.noise.block_relative_l1,
            "light_noise": (result.cycles.noise.block_relative_l1
                            if result.cycles.noise is not None else None),
            "estimated_error": report.estimated_error,
            "camera_error": report.camera_error, "camera_range": report.camera_range,
            "bake_s": report.seconds["total"], "render_s": result.cycles.seconds, **sighted}


def print_row(row: dict) -> None:
    print(f"  {row['scene']:9s} {row['method']:7s} RSM {row['resolution']:4d} "
          f"{row['lights']:6d} lights "
          f"({row['lights'] / max(row['texels'], 1):.1%} of {row['texels']}), error "
          f"{row['error']:.1%}, energy {row['energy']:.3f}, blind {row['blind_area_share']:.1%}"
          f", median seen {row['median_visible_share']:.2f}, landed seen "
          f"{row['landed_seen_share']:.1%}, bake {row['bake_s']:.1f} s, estimated "
          f"{row['estimated_error']:.1%}, from the camera "
          + (f"{row['camera_error']:.1%}, " if row.get("camera_error") is not None else "-, ")
          + (f"light noise {row['light_noise']:.1%}, " if row.get("light_noise") else "")
          + f"render {row['render_s']:.1f} s", flush=True)


def table(rows: list[dict], command: str) -> str:
    lines = [f"`{command}`", "",
             "| scene | method | RSM | error | energy | lights (share of texels) | blind | "
             "median seen | landed seen | truth noise |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(
            f"| {row['scene']} | {LABELS[row['method']]} | {row['resolution']} | "
            f"{row['error']:.1%} | "
            f"{row['energy']:.3f} | {row['lights']:,} ({row['lights'] / max(row['texels'], 1):.2%}"
            f" of {row['texels']:,}) | {row['blind_area_share']:.1%} | "
            f"{row['median_visible_share']:.2f} | {row['landed_seen_share']:.1%} | "
            f"{row['truth_noise']:.1%} |")
    return "\n".join(lines) + "\n"


def salted(salt: int) -> None:
    """Every caller's estimate.position_hash mixes `salt` into its keys from now on."""
    original = estimate.position_hash
    mix = np.uint64((salt * 0x9E3779B97F4A7C15) % 2 ** 64)

    def position_hash(positions_m):
        key = original(positions_m) ^ mix
        with np.errstate(over="ignore"):
            key *= np.uint64(0xBF58476D1CE4E5B9)
            key ^= key >> np.uint64(31)
        return key

    estimate.position_hash = position_hash
    ownership.position_hash = position_hash


def list_argument(text: str) -> list[str]:
    """The names of a comma-separated command-line value (empty parts dropped); other
    scripts' parsers use it too, so that their --scenes and --methods read alike."""
    return [part for part in text.split(",") if part]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=list_argument, default=list(SCENES))
    parser.add_argument("--methods", type=list_argument, default=list(DEFAULT_METHODS))
    parser.add_argument("--resolution", type=int, default=128, help="RSM resolution")
    parser.add_argument("--resolutions", type=list_argument, default=None,
                        help="several RSM resolutions against one truth per scene (the "
                             "pictures are the last one's)")
    parser.add_argument("--size", type=int, default=64, help="camera image pixels (long side)")
    parser.add_argument("--samples", type=int, default=1024, help="ground truth samples")
    parser.add_argument("--light-samples", type=int, default=128)
    parser.add_argument("--dark-light-samples", type=int, default=0,
                        help=f"light samples for the closed levels {', '.join(DARK)} "
                             "(at least --light-samples)")
    parser.add_argument("--light-noise", action="store_true",
                        help="render each bake's lights twice and report their own noise")
    parser.add_argument("--append", action="store_true",
                        help="keep the rows of other scenes and methods in --out/results.json")
    parser.add_argument("--out", default=os.path.join(ROOT, "out", "levels"))
    parser.add_argument("--receivers", type=int, default=estimate.RECEIVERS,
                        help="landing receivers that steer the adaptive splits (an experiment: "
                             f"the bake's are {estimate.RECEIVERS})")
    parser.add_argument("--hash-salt", type=int, default=0,
                        help="an experiment: mix this into every texel's sampling key "
                             "(estimate.position_hash), another equally valid draw of the "
                             "bake's receivers and samples, to see how far a table row "
                             "moves with the draw alone")
    args = parser.parse_args(argv)
    args.resolutions = ([int(value) for value in args.resolutions] if args.resolutions
                        else [args.resolution])
    estimate.RECEIVERS = args.receivers
    if args.hash_salt:
        salted(args.hash_salt)
    unknown = (set(args.scenes) - set(SCENES)) | (set(args.methods) - set(METHODS))
    if unknown:
        parser.error(f"unknown scene or method {', '.join(sorted(unknown))}")
    os.makedirs(args.out, exist_ok=True)
    indirect_spotlights.register()
    rows: list[dict] = []
    path = os.path.join(args.out, "results.json")
    if args.append and os.path.isfile(path):
        with open(path, encoding="utf-8") as stream:
            rows = [row for row in json.load(stream)["rows"]
                    if row["scene"] not in args.scenes or row["method"] not in args.methods
                    or row["resolution"] not in args.resolutions]
    command = "benchmarks/level_suite.py " + " ".join(argv)
    for name in args.scenes:
        run_scene(name, args, rows)
        rows.sort(key=lambda row: (SCENES.index(row["scene"]), row["resolution"],
                                   list(METHODS).index(row["method"])))
        with open(path, "w", encoding="utf-8") as stream:
            json.dump({"blender_version": bpy.app.version_string, "command": command,
                       "rows": rows}, stream, indent=1)
        with open(os.path.join(args.out, "table.md"), "w", encoding="utf-8") as stream:
            stream.write(table(rows, command))
    print(table(rows, command), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
