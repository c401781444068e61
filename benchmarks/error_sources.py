"""Where the error of the baked lights comes from: light profile, RSM resolution, clustering.

For each scene, against the same one-bounce ground truth (bake/evaluation/evaluate.py):
  * RSM resolution: one spot light per texel at several resolutions (the error floor);
  * light placement: the same per-texel bake with every light moved from one texel off its
    surface (what the bake does) to 1 mm off;
  * light profile: that bake with every spot (profile 3c^2 - 2c^3) swapped for a disk area
    light of the texel's area and the same flux (an exact Lambertian emitter, profile c;
    blender-facts.md), so only the emitter's profile and size differ;
  * clustering: the thesis defaults at the same resolution, plus where its lights sit: the
    share of flux in lights whose position lies inside geometry (a ray along the light's
    direction first meets a back face), which no light escapes from.
Prints one line per case and writes pictures to --out/<scene>/ (difference images: 0-0.5 of
the display scale remapped to black-white).

Run: .venv/bin/python benchmarks/error_sources.py [--scenes cornell,interior,outdoor]
       [--resolution 128] [--size 96] [--samples 256]
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile

import bpy
import numpy as np
from mathutils import Vector

import indirect_spotlights
from indirect_spotlights.bake.blender import emit
from indirect_spotlights.bake.evaluation import metrics, png
from indirect_spotlights.bake.evaluation import evaluate as ev
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.blender.pipeline import bake

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from accuracy_sweep import ROOT, build  # noqa: E402


def swap_to_area_lights(scene: bpy.types.Scene) -> None:
    """Turn every generated spot into a disk area light of its texels' area and the same
    flux (area power = emitted flux; the spot had power 4 x flux)."""
    for ob in emit.generated_lights(scene):
        light = ob.data
        power = light.energy / 4.0
        light.type = "AREA"
        light = ob.data
        light.shape = "DISK"
        light.size = 2.0 * math.sqrt(ob.indirect_spotlight.area_m2 / math.pi)  # diameter
        light.energy = power
        light.spread = math.pi


def move_towards_surface(scene: bpy.types.Scene, from_m: float, to_m: float) -> None:
    """Move every generated light along its axis from `from_m` off its surface to `to_m`."""
    for ob in emit.generated_lights(scene):
        direction = ob.matrix_world.to_quaternion() @ Vector((0.0, 0.0, -1.0))
        ob.location = ob.location - direction * (from_m - to_m)


def inside_geometry_share(scene: bpy.types.Scene) -> float:
    """Share of the generated lights' flux in lights that sit inside closed geometry."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    inside = total = 0.0
    for ob in emit.generated_lights(scene):
        flux = float(sum(ob.indirect_spotlight.flux_w))
        direction = ob.matrix_world.to_quaternion() @ Vector((0.0, 0.0, -1.0))
        hit, _, normal, *_ = scene.ray_cast(depsgraph, ob.location, direction)
        if hit and normal.dot(direction) > 0.0:
            inside += flux
        total += flux
    return inside / total if total else 0.0


def case(temp, layer, truth, settings, directory, bake_settings, label, out, reference=None,
         area=False, offset_m=None):
    with bpy.context.temp_override(scene=temp, view_layer=temp.view_layers[layer]):
        report = bake(bpy.context, bake_settings)
        inside = inside_geometry_share(temp) if bake_settings.mode == "thesis" else 0.0
    try:
        if offset_m is not None:  # the bake puts each light one texel off its surface
            move_towards_surface(temp, report.suns[0]["texel_size_m"], offset_m)
        if area:
            swap_to_area_lights(temp)
        render = ev.render_lights(temp, layer, "CYCLES", truth, settings, directory)
    finally:
        ev.remove_baked(temp)
    error = render.error
    print(f"  {label:34s} {report.lights:6d} lights: error {error.block_relative_l1:6.1%} "
          f"(per pixel {error.relative_l1:6.1%}), energy {error.energy_ratio:.3f}"
          + (f", flux in lights inside geometry {inside:.1%}" if bake_settings.mode == "thesis"
             else ""), flush=True)
    scale = metrics.display_scale(truth.image, truth.mask)
    name = label.replace(" ", "_").replace(",", "")
    png.write_png(os.path.join(out, f"{name}.png"),
                  metrics.to_display(render.image * truth.mask[:, :, None], scale))
    png.write_png(os.path.join(out, f"{name}_difference.png"),
                  metrics.difference_image(render.image, truth.image, scale))
    if reference is not None:
        png.write_png(os.path.join(out, f"{name}_vs_per_texel.png"),
                      metrics.difference_image(render.image, reference, scale))
    return render.image


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="cornell,interior,outdoor")
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--size", type=int, default=96)
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--out", default=os.path.join(ROOT, "out", "error_sources"))
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    settings = ev.EvaluateSettings(image_px=args.size, truth_samples=args.samples,
                                   light_samples=args.samples, light_noise=False)
    res = args.resolution
    for name in args.scenes.split(","):
        build(name)
        scene, layer = bpy.context.scene, bpy.context.view_layer.name
        out = os.path.join(args.out, name)
        os.makedirs(out, exist_ok=True)
        suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
        directory = tempfile.mkdtemp(prefix="indirect_spotlights_sources_")
        try:
            with ev.evaluation_scene(scene) as temp:
                truth = ev.render_truth(temp, layer, suns, settings, directory)
                scale = metrics.display_scale(truth.image, truth.mask)
                png.write_png(os.path.join(out, "truth.png"),
                              metrics.to_display(truth.image * truth.mask[:, :, None], scale))
                print(f"{name}: ground-truth noise {truth.noise.block_relative_l1:.1%} "
                      f"(per pixel {truth.noise.relative_l1:.1%})", flush=True)
                texel = None
                for resolution in (res // 2, res):
                    texel = case(temp, layer, truth, settings, directory,
                                 BakeSettings(resolution=resolution, mode="texel"),
                                 f"per texel spot, res {resolution}", out)
                case(temp, layer, truth, settings, directory,
                     BakeSettings(resolution=res, mode="texel"),
                     f"per texel spot 1 mm off, res {res}", out, offset_m=0.001)
                case(temp, layer, truth, settings, directory,
                     BakeSettings(resolution=res, mode="texel"),
                     f"per texel Lambertian disk 1 mm off, res {res}", out, area=True,
                     offset_m=0.001)
                for resolution in (res // 2, res):
                    case(temp, layer, truth, settings, directory,
                         BakeSettings(resolution=resolution, mode="thesis"),
                         f"thesis clusters, res {resolution}", out, reference=texel)
        finally:
            shutil.rmtree(directory, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
