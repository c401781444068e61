"""What cutting area lights off covered geometry (bake/core/covered.py) gains, and what it costs.

For each scene and mode, in one process and against one ground truth: the bake with whole
rectangles (BakeSettings.fixed_effects "cover") and with the cut, rendered with Cycles; prints error, energy,
hot and dark blocks (metrics.py), the rectangles' covered share, the lights cut, and the
cluster stage's seconds (fastest of --repeat bakes each) with their ratio.

Scenes: the suite's (benchmarks/accuracy_sweep.py: cornell, interior, outdoor, samurai) and
the village (benchmarks/village_scene.py), built after the cut's test was chosen.

Run: .venv/bin/python benchmarks/covered_cut.py [--scenes samurai,village] [--modes adaptive,texel]
     [--resolution 128] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from accuracy_sweep import build  # noqa: E402
from village_scene import build_village  # noqa: E402

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.evaluation import evaluate as ev  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402
from indirect_spotlights.bake.blender.pipeline import bake  # noqa: E402


def _cluster_s(temp, layer_name: str, settings: BakeSettings, repeat: int) -> float:
    """Fastest cluster stage (s) of `repeat` bakes into the temporary scene."""
    fastest = float("inf")
    for _ in range(repeat):
        with bpy.context.temp_override(scene=temp, view_layer=temp.view_layers[layer_name]):
            report = bake(bpy.context, settings)
        fastest = min(fastest, report.seconds["cluster"])
    ev.remove_baked(temp)
    return fastest


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="samurai,village")
    parser.add_argument("--modes", default="adaptive,texel")
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    settings = ev.EvaluateSettings(image_px=96, truth_samples=128, light_samples=128,
                                   eevee=False, light_noise=False, texel_resolution=0)
    print(f"RSM {args.resolution}, 96 px, 128 samples, Cycles, bpy {bpy.app.version_string}")
    print("scene | mode | lights | whole: error / energy / hot / dark | cut: error / energy / "
          "hot / dark | covered share | cut lights | cluster s whole / cut (ratio)")
    for name in args.scenes.split(","):
        build_village() if name == "village" else build(name)
        scene, layer = bpy.context.scene, bpy.context.view_layer
        layer.update()
        suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
        directory = tempfile.mkdtemp()
        with ev.evaluation_scene(scene) as temp:
            truth = ev.render_truth(temp, layer.name, suns, settings, directory)
            for mode in args.modes.split(","):
                figures, seconds = {}, {}
                for variant, fixed in (("whole", ("cover",)), ("cut", ())):
                    bake_settings = BakeSettings(mode=mode, resolution=args.resolution,
                                                 light_model="AREA",
                                                 fixed_effects=frozenset(fixed))
                    seconds[variant] = _cluster_s(temp, layer.name, bake_settings, args.repeat)
                    result = ev.bake_and_render(temp, layer.name, bake_settings, truth,
                                                settings, directory, eevee=False)
                    error = result.cycles.error
                    figures[variant] = (f"{error.block_relative_l1:.1%} / {error.energy_ratio:.3f}"
                                        f" / {error.hot_blocks:.1%} / {error.dark_blocks:.1%}")
                    lights = result.report.lights
                    found = [d for d in result.report.decisions if d["effect"] == "covered area"]
                    if found:
                        cut = found[0]["figures"]
                print(f"{name} | {mode} | {lights} | {figures['whole']} | {figures['cut']} | "
                      f"{cut['covered_share']:.1%} | {cut['cut_lights']} | "
                      f"{seconds['whole']:.2f} / {seconds['cut']:.2f} "
                      f"({seconds['cut'] / seconds['whole']:.2f}x)", flush=True)
    return 0


if __name__ == "__main__":
    started = time.perf_counter()
    status = main(sys.argv[1:])
    print(f"({time.perf_counter() - started:.0f} s)")
    sys.exit(status)
