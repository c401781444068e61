"""What each per-scene decision of the bake (issue #7) gives and costs, per scene.

For each scene (the suite's Cornell box, interior, outdoor, samurai monastery, and an 8 m
noise-textured floor with a wall) one Cycles one-bounce ground truth, then bakes that differ
in one decision each, every one rendered with Cycles (and EEVEE where asked):
  decided     every decision made per scene (the default bake)
  fixed       all done the thesis's fixed way (fixed effects colour, reach, texels; shadows On)
  colour      the colour test at the thesis's fixed limit, the rest decided
  texels      every texel clustered, the rest decided
  reach       every light reaching the level's diagonal, none merged, the rest decided
  shadows-on  the default bake with Shadows On (every light) instead of Automatic
  no-shadows  the default bake with Shadows Off (the most a shadow decision can save)
  drop-outside  the default bake with Drop Outside on (off by default)
Prints one line per bake: lights, bake seconds, error (4x4-block relative L1 against the
truth), energy ratio, render seconds per engine, and the decisions' figures.

Run: .venv/bin/python benchmarks/decisions.py [--scenes cornell,interior,outdoor,samurai,textured]
       (also cloister and hall: benchmarks/occluded_levels.py)
       [--resolution 128] [--size 64] [--samples 64] [--eevee cornell,interior,outdoor]
       [--repeat 2] [--json out/decisions.json]   (then a markdown table: with / without)
     .venv/bin/python benchmarks/decisions.py --table out/decisions.json
EEVEE renders through software GL on a CPU-only machine: slow, so only for the scenes named.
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
from indirect_spotlights.demo import scenes

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import occluded_levels  # noqa: E402
from accuracy_sweep import build  # noqa: E402

ALL_FIXED = ("colour", "reach", "texels")
VARIANTS = {
    "decided": {},
    "fixed": {"fixed": ALL_FIXED, "shadows": "ON"},
    "colour": {"fixed": ("colour",)},
    "texels": {"fixed": ("texels",)},
    "reach": {"fixed": ("reach",)},
    "shadows-on": {"shadows": "ON"},
    "no-shadows": {"shadows": "OFF"},
    "drop-outside": {"drop_outside": True},
}
EEVEE_VARIANTS = ("decided", "fixed", "reach", "shadows-on", "no-shadows")


def build_textured() -> bpy.types.Scene:
    """An 8 m floor of noise-textured albedo, a grey back wall, a sun and a camera."""
    scene = scenes.reset((4, 3))
    floor_material = scenes.diffuse_material("Noise floor", (0.6, 0.5, 0.4))
    tree = floor_material.node_tree
    noise = tree.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 20.0
    tree.links.new(noise.outputs["Color"], tree.nodes["Diffuse BSDF"].inputs["Color"])
    scenes.box(scene, "Floor", (-4.0, -4.0, -0.1), (4.0, 4.0, 0.0), floor_material)
    scenes.box(scene, "Wall", (-4.0, 4.0, 0.0), (4.0, 4.2, 3.0),
               scenes.diffuse_material("Wall", (0.7, 0.7, 0.7)))
    scenes.sun(scene, (0.3, 0.6, -0.75), 3.0)
    scenes.camera(scene, (0.0, -6.0, 3.0), (0.0, 2.0, 1.0), 60.0)
    return scene


def _figures(decisions: list[dict]) -> str:
    parts = []
    for decision in decisions:
        figures = decision["figures"]
        effect = decision["effect"]
        if effect == "colour test":
            parts.append(f"colour {decision['decided']} (greyness {figures['greyness']:.3f})"
                         if "greyness" in figures else f"colour {decision['decided']}")
        elif effect == "reach":
            parts.append(f"reach f={figures['fraction_of_local_level']:g} median "
                         f"{figures['median_m']:.3g}/{figures['diagonal_m']:.3g} m, est. loss "
                         f"{figures['estimated_loss']:.2%}")
        elif effect == "negligible lights":
            parts.append(f"merged {figures['merged_lights']} lights "
                         f"({figures['merged_flux_share']:.2%} of flux)")
        elif effect == "texels":
            parts.append(f"dropped {figures['dropped_texels']} texels")
        elif effect == "texels outside":
            parts.append(f"dropped {figures['dropped_texels']} outside "
                         f"({figures['dropped_flux_share']:.1%} of flux)")
        elif effect == "shadows":
            parts.append(f"shadows {figures['shadowed_lights']}/{figures['lights']}")
    return "; ".join(parts)


def run_scene(name: str, args, rows: list[dict]) -> None:
    if name == "textured":
        build_textured()
    elif name in occluded_levels.BUILDERS:
        occluded_levels.build(name)
    else:
        build(name)
    scene, layer = bpy.context.scene, bpy.context.view_layer
    settings = ev.EvaluateSettings(image_px=args.size, truth_samples=args.samples,
                                   light_samples=args.samples, eevee_samples=args.eevee_samples,
                                   eevee_max_lights=args.eevee_max_lights, light_noise=False,
                                   texel_resolution=0)
    suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    eevee = name in args.eevee
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_decisions_")
    try:
        with ev.evaluation_scene(scene) as temp:
            tick = time.perf_counter()
            truth = ev.render_truth(temp, layer.name, suns, settings, directory)
            print(f"{name}: truth {time.perf_counter() - tick:.1f} s, noise "
                  f"{truth.noise.block_relative_l1:.1%}", flush=True)
            if eevee:  # compile this scene's EEVEE shaders before timing EEVEE
                ev.render_lights(temp, layer.name, "EEVEE", truth, settings, directory)
            found: dict[str, dict] = {}
            # Rounds over all variants: a busy machine slows neighbouring renders alike.
            for _ in range(args.repeat):
                for variant in args.variants:
                    options = dict(VARIANTS[variant])
                    fixed = options.pop("fixed", ())
                    bake = replace(BakeSettings(
                        mode="thesis", resolution=args.resolution,
                        fixed_effects=frozenset(fixed)), **options)
                    result = ev.bake_and_render(temp, layer.name, bake, truth, settings,
                                                directory,
                                                eevee=eevee and variant in EEVEE_VARIANTS)
                    row = _row(name, variant, result, truth)
                    if variant in found:  # the same bake again: keep the fastest times
                        for key in ("bake_s", "cluster_s", "cycles_render_s",
                                    "eevee_render_s"):
                            if key in row:
                                found[variant][key] = min(found[variant][key], row[key])
                    else:
                        found[variant] = row
            for variant in args.variants:
                rows.append(found[variant])
                print(_line(found[variant]), flush=True)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def _row(scene: str, variant: str, result: ev.BakeEvaluation, truth: ev.Truth) -> dict:
    report = result.report
    row = {"scene": scene, "variant": variant, "lights": report.lights,
           "texels": report.texels, "bake_s": report.seconds["total"],
           "cluster_s": report.seconds["cluster"],
           "truth_noise": truth.noise.block_relative_l1,
           "cycles_error": result.cycles.error.block_relative_l1,
           "cycles_energy": result.cycles.error.energy_ratio,
           "cycles_render_s": result.cycles.seconds, "decisions": report.decisions}
    if result.eevee is not None and result.eevee.error is not None:
        row.update(eevee_error=result.eevee.error.block_relative_l1,
                   eevee_energy=result.eevee.error.energy_ratio,
                   eevee_render_s=result.eevee.seconds)
    return row


def _line(row: dict) -> str:
    eevee = (f", EEVEE {row['eevee_error']:.1%} / {row['eevee_energy']:.3f} in "
             f"{row['eevee_render_s']:.1f} s" if "eevee_error" in row else "")
    return (f"  {row['scene']:9s} {row['variant']:10s} {row['lights']:5d} lights "
            f"{row['texels']:6d} texels, bake {row['bake_s']:.2f} s (cluster "
            f"{row['cluster_s']:.2f}); Cycles {row['cycles_error']:.1%} / "
            f"{row['cycles_energy']:.3f} in {row['cycles_render_s']:.1f} s{eevee}; "
            f"{_figures(row['decisions'])}")


# For the table: each decision against the bake without it (the default bake is "decided").
WITHOUT = {"colour test": "colour", "texels": "texels", "reach": "reach",
           "shadows": "shadows-on", "drop outside": "drop-outside"}


def _what(row: dict, effect: str) -> str:
    """What the default bake decided for one effect, in a few words."""
    if effect == "drop outside":
        found = [d for d in row["decisions"] if d["effect"] == "texels outside"]
        return found[0]["decided"] if found else "off"
    words = []
    for decision in row["decisions"]:
        if decision["effect"] == effect or (effect == "reach"
                                            and decision["effect"] == "negligible lights"):
            words.append(decision["decided"])
    return "; ".join(words)


def markdown(rows: list[dict]) -> str:
    """One table row per scene and decision: with it (the default bake) / without it."""
    lines = ["| scene | decision | decided | lights | Cycles error | EEVEE error | "
             "bake s | EEVEE render s |", "|---|---|---|---|---|---|---|---|"]
    by_key = {(row["scene"], row["variant"]): row for row in rows}
    pair = lambda a, b, f: f"{f(a)} / {f(b)}"  # noqa: E731
    for scene in dict.fromkeys(row["scene"] for row in rows):
        decided = by_key.get((scene, "decided"))
        if decided is None:
            continue
        for effect, variant in WITHOUT.items():
            other = by_key.get((scene, variant))
            if other is None:
                continue
            with_it, without = (other, decided) if effect == "drop outside" else (decided, other)
            eevee = ("–" if "eevee_error" not in with_it or "eevee_error" not in without else
                     pair(with_it["eevee_error"], without["eevee_error"], "{:.1%}".format))
            render = ("–" if "eevee_render_s" not in with_it or "eevee_render_s" not in without
                      else pair(with_it["eevee_render_s"], without["eevee_render_s"],
                                "{:.1f}".format))
            lines.append(
                f"| {scene} | {effect} | {_what(with_it, effect)} | "
                f"{with_it['lights']} / {without['lights']} | "
                f"{pair(with_it['cycles_error'], without['cycles_error'], '{:.1%}'.format)} | "
                f"{eevee} | {pair(with_it['bake_s'], without['bake_s'], '{:.2f}'.format)} | "
                f"{render} |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="cornell,interior,outdoor,samurai,textured")
    parser.add_argument("--variants", default=",".join(VARIANTS),
                        help="comma-separated, of: " + ", ".join(VARIANTS))
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--samples", type=int, default=64)
    parser.add_argument("--eevee", default="cornell,interior,outdoor",
                        help="scenes whose bakes EEVEE renders too ('' for none)")
    parser.add_argument("--eevee-samples", type=int, default=8)
    parser.add_argument("--eevee-max-lights", type=int, default=500)
    parser.add_argument("--repeat", type=int, default=2,
                        help="rounds of every bake and render; the fastest times are kept")
    parser.add_argument("--json", default="")
    parser.add_argument("--table", default="",
                        help="print the markdown table of this JSON of an earlier run and stop")
    args = parser.parse_args(argv)
    args.variants = [v for v in args.variants.split(",") if v]
    args.eevee = {s for s in args.eevee.split(",") if s}
    unknown = set(args.variants) - set(VARIANTS)
    if unknown:
        parser.error(f"unknown variants {sorted(unknown)}")
    if args.table:
        with open(args.table, encoding="utf-8") as stream:
            print(markdown(json.load(stream)))
        return 0
    indirect_spotlights.register()
    rows: list[dict] = []
    for name in [s for s in args.scenes.split(",") if s]:
        run_scene(name, args, rows)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as stream:
            json.dump(rows, stream, indent=2)
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
