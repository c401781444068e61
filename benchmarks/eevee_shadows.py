"""Why EEVEE's shadows of the baked lights occlude less than Cycles' (issue #32, goal 4).

Bakes a level once (the default bake, adaptive spots at RSM 256), then renders the generated lights alone
with Cycles and with EEVEE, with each light's shadow as baked and with every shadow off, at
several image sizes and EEVEE settings; prints EEVEE's light over Cycles' light of the same
lights (metrics.inner_energy_ratio) and how much light each engine's shadows take away.

Run: .venv/bin/python benchmarks/eevee_shadows.py [--scene outdoor] [--sizes 64,192]
        [--variants default,pool-1024,res-0.25] [--mode adaptive]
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
from indirect_spotlights.bake.blender import emit, pipeline  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402
from indirect_spotlights.bake.evaluation import evaluate as ev  # noqa: E402
from indirect_spotlights.bake.evaluation import metrics  # noqa: E402

import level_suite  # noqa: E402

VARIANTS = {
    "default": {},
    "pool-1024": {"scene.eevee.shadow_pool_size": "1024"},
    "res-0.25": {"scene.eevee.shadow_resolution_scale": 0.25},
    "jitter": {"light.use_shadow_jitter": True},
    "limit-0.2": {"light.shadow_maximum_resolution": 0.2},
    "filter-0": {"light.shadow_filter_radius": 0.0},
    "rays-4": {"scene.eevee.shadow_ray_count": 4, "scene.eevee.shadow_step_count": 16},
}


def _apply(temp, variant: dict) -> None:
    for name, value in variant.items():
        owner, attribute = name.split(".", 1)
        if owner == "scene":
            target, attribute = attribute.split(".", 1)
            setattr(getattr(temp, target), attribute, value)
        else:
            for ob in emit.generated_lights(temp):
                setattr(ob.data, attribute, value)


def _shadows(temp, on: bool | None, baked: dict) -> None:
    for ob in emit.generated_lights(temp):
        ob.data.use_shadow = baked[ob.name] if on is None else on


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default="outdoor")
    parser.add_argument("--sizes", default="64,192")
    parser.add_argument("--variants", default="default,pool-1024,res-0.25")
    parser.add_argument("--mode", default="adaptive", help="the bake's mode (the default bake: adaptive)")
    parser.add_argument("--eevee-samples", type=int, default=64)
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    level_suite.build(args.scene)
    scene, layer = bpy.context.scene, bpy.context.view_layer
    suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_eevee_")
    try:
        with ev.evaluation_scene(scene) as temp:
            with bpy.context.temp_override(scene=temp, view_layer=temp.view_layers[layer.name]):
                report = pipeline.bake(bpy.context, BakeSettings(resolution=256, mode=args.mode))
            baked = {ob.name: ob.data.use_shadow for ob in emit.generated_lights(temp)}
            print(f"{args.scene}: {report.lights} lights, {sum(baked.values())} with shadows")
            for size in (int(part) for part in args.sizes.split(",")):
                settings = ev.EvaluateSettings(image_px=size, truth_samples=64,
                                               light_samples=256, eevee=True,
                                               eevee_samples=args.eevee_samples,
                                               light_noise=False, texel_resolution=0)
                truth = ev.render_truth(temp, layer.name, suns, settings, directory)
                for variant in args.variants.split(","):
                    _apply(temp, VARIANTS[variant])
                    row = {}
                    for label, on in (("baked", None), ("off", False)):
                        _shadows(temp, on, baked)
                        tick = time.perf_counter()
                        cycles = ev.render_lights(temp, layer.name, "CYCLES", truth, settings,
                                                  directory)
                        eevee = ev.render_lights(temp, layer.name, "EEVEE", truth, settings,
                                                 directory)
                        row[label] = (cycles.image, eevee.image, time.perf_counter() - tick)
                    _shadows(temp, None, baked)
                    cb, eb, _ = row["baked"]
                    co, eo, _ = row["off"]
                    ratio = metrics.inner_energy_ratio(eb, cb, truth.mask)
                    cycles_taken = 1 - metrics.inner_energy_ratio(cb, co, truth.mask)
                    eevee_taken = 1 - metrics.inner_energy_ratio(eb, eo, truth.mask)
                    print(f"  {size:4d} px {variant:10s} EEVEE/Cycles {ratio:.3f}; shadows take "
                          f"away Cycles {cycles_taken:.1%}, EEVEE {eevee_taken:.1%}; "
                          f"off: EEVEE/Cycles {metrics.inner_energy_ratio(eo, co, truth.mask):.3f}",
                          flush=True)
                    for key in VARIANTS[variant]:  # back to a new file's settings
                        _apply(temp, {key: VARIANTS["default"].get(key, _DEFAULTS[key])})
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    return 0


_DEFAULTS = {"scene.eevee.shadow_pool_size": "512", "scene.eevee.shadow_resolution_scale": 1.0,
             "light.use_shadow_jitter": False, "light.shadow_filter_radius": 1.0,
             "light.shadow_maximum_resolution": 0.001,
             "scene.eevee.shadow_ray_count": 1, "scene.eevee.shadow_step_count": 6}


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code)
