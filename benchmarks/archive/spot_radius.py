"""Tried for the hall's near field (docs/levels.md): spots given a soft radius.

A spot is a point: within its cluster's equal-area radius r of a surface in front of it, it
lights that surface brighter than the cluster itself could (benchmarks/hall_near_field.py).
Here each scene is baked once (Cycles truth as benchmarks/level_suite.py renders it) and its
spots rendered again with Blender's radius (shadow_soft_size) set to r on every spot, or
only on the spots whose nearest surface in front (rays over the hemisphere) is nearer than
a share of r, the spots staying where they are. An experiment, not the product: the bake
emits spots of radius 0.

Run: .venv/bin/python benchmarks/archive/spot_radius.py [--scenes hall,cornell,interior,nave]
        [--resolution 256] [--method spots] [--size 64] [--samples 1024] [--light-samples 128]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile

import bpy
import numpy as np

# Archived: the siblings it imports (level_suite, ...) are in benchmarks/, one folder up.
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import emit  # noqa: E402
from indirect_spotlights.bake.blender.surfaces import RenderedSurfaces  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402
from indirect_spotlights.bake.evaluation import evaluate as ev  # noqa: E402
from indirect_spotlights.bake.evaluation import metrics  # noqa: E402

import hall_near_field  # noqa: E402
import level_suite  # noqa: E402

RULES = (("none (as baked)", None), ("nearest surface < r/2", 0.5),
         ("nearest surface < r", 1.0), ("every spot", np.inf))
"""(label, share of r): a spot gets radius r where its nearest surface in front is nearer
than share x r or as near (None: no spot does; inf: every spot)."""


def run_scene(name: str, args) -> list[str]:
    """The scene's table rows, one per rule."""
    level_suite.build(name)
    scene, layer = bpy.context.scene, bpy.context.view_layer.name
    settings = ev.EvaluateSettings(image_px=args.size, truth_samples=args.samples,
                                   light_samples=args.light_samples, eevee=False,
                                   light_noise=False, texel_resolution=0)
    suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_radius_")
    rows = []
    try:
        with ev.evaluation_scene(scene) as temp:
            truth = ev.render_truth(temp, layer, suns, settings, directory)
            solved = hall_near_field.bake(temp, layer, BakeSettings(
                resolution=args.resolution, **level_suite.METHODS[args.method]))
            spots = [ob for ob in emit.generated_lights(temp) if ob.data.type == "SPOT"]
            at_m = np.array([tuple(ob.matrix_world.translation) for ob in spots])
            index = np.argmin(np.linalg.norm(at_m[:, None] - solved["emitted_m"][None], axis=2),
                              axis=1)
            radius_m = np.sqrt(solved["areas_m2"][index] / np.pi)
            rays = RenderedSurfaces(temp.view_layers[layer],
                                    bpy.context.evaluated_depsgraph_get(), np.zeros(3))
            nearest_m = np.array([hall_near_field.nearest_in_front_m(
                rays, point, -np.array(ob.matrix_world.to_3x3().col[2]))
                for point, ob in zip(at_m, spots)])
            for label, share in RULES:
                given = (np.zeros(len(spots), dtype=bool) if share is None
                         else nearest_m <= share * radius_m)
                for ob, radius, on in zip(spots, radius_m, given):
                    ob.data.shadow_soft_size = float(radius) if on else 0.0
                image = hall_near_field.render_lights(
                    temp, layer, [ob.name for ob in emit.generated_lights(temp)], settings,
                    directory)
                error = metrics.compare(image, truth.image, truth.mask)
                rows.append(f"| {name} | {label} | {int(given.sum())} of {len(spots)} | "
                            f"{error.block_relative_l1:.1%} | {error.energy_ratio:.3f} |")
                print(rows[-1], flush=True)
            ev.remove_baked(temp)
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    return rows


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=level_suite.list_argument,
                        default=["hall", "cornell", "interior", "nave"])
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--method", default="spots", choices=["thesis", "spots"])
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--samples", type=int, default=1024)
    parser.add_argument("--light-samples", type=int, default=128)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    rows = [row for name in args.scenes for row in run_scene(name, args)]
    print(f"\n`benchmarks/archive/spot_radius.py {' '.join(argv)}`\n\n| scene | radius r given to | "
          "spots with a radius | error | energy |\n|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
