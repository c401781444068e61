"""An experiment for issue #33: which side of the camera-view estimate is off, the gathered
truth or the lights, against Cycles renders at the receivers themselves.

The scene's render aspect is set to 3:2 and the camera renders 48 x 32 pixels, one per cell
of the estimate's grid (seen.py), so each receiver has its own pixel. Cycles' Diffuse
Indirect pass of the sun alone (the truth) and Diffuse Direct of the lights alone are both
light without the surfaces' albedo, irradiance / pi, as the estimate's two sides are. Prints,
per level and method: the estimate's error, the error of the same grid's renders (lights
against truth), and each side against its render (the gathered truth against the truth
render, the lights' model against the lights' render), all as relative L1 over 4 x 4 cells.

Run: .venv/bin/python benchmarks/seen_vs_render.py [--scenes nave,interior] [--methods area]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

GRID = (48, 32)  # seen.COLUMNS, seen.ROWS
GRID_LOOKUP = os.environ.get("SEEN_LOOKUP", "grid") == "grid"
"""Look hit points up by the sun view's pixel (seen_estimate.grid_texel), else by distance
in the sun's view (projected_texel)."""


def _pixels(image, receivers, flip: tuple[bool, bool]):
    """(m,) each receiver's pixel value (the mean of its 3 channels), the grid flipped."""
    import numpy as np

    columns = GRID[0]
    rows, cols = receivers.cells // columns, receivers.cells % columns
    if flip[0]:
        rows = GRID[1] - 1 - rows
    if flip[1]:
        cols = columns - 1 - cols
    return np.asarray(image, dtype=np.float64)[rows, cols].mean(axis=1)


def _compare(captured, truth_image, lights_image) -> dict:
    import numpy as np
    import seen_estimate
    from seen_floor import _split_rectangles
    from indirect_spotlights.bake.core import landing, seen

    rsm, settings, level, solved = captured[0]
    receivers = seen.shifted(level.seen, rsm.origin_m)
    local_m = rsm.positions_m - rsm.origin_m
    lights = _split_rectangles(seen_estimate.candidate(
        solved.lights, solved.shadows, settings.light_model, rsm.texel_size_m,
        solved.area.clearance_m if solved.area else None), solved.area)
    modelled = seen_estimate.candidate_irradiance(
        lights, receivers, landing.visibility_test(level.rays, rsm.origin_m),
        rsm.texel_size_m) / np.pi
    gathered = seen_estimate.gathered_truth(
        level.rays, rsm.origin_m, local_m, rsm.normals, rsm.flux_w.sum(axis=1),
        rsm.surface_area_m2, rsm.texel_size_m, receivers, level.reach_m,
        sun_direction=rsm.sun_direction, gather_rays=1024,
        pixels=(rsm.pixel_index, rsm.image_shape) if GRID_LOOKUP else None) / np.pi / 3.0
    modelled = modelled / 3.0  # per channel, as the renders' mean of channels
    flips = [(a, b) for a in (False, True) for b in (False, True)]
    flip = max(flips, key=lambda f: np.corrcoef(_pixels(truth_image, receivers, f),
                                                gathered)[0, 1])
    truth_px = _pixels(truth_image, receivers, flip)
    lights_px = _pixels(lights_image, receivers, flip)
    error = seen_estimate.block_error
    return {"estimate": error(modelled, gathered, receivers),
            "renders": error(lights_px, truth_px, receivers),
            "gather vs truth render": error(gathered, truth_px, receivers),
            "lights vs their render": error(modelled, lights_px, receivers),
            "gather / truth energy": float(gathered.sum() / truth_px.sum()),
            "model / lights energy": float(modelled.sum() / lights_px.sum())}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="nave,interior,cornell")
    parser.add_argument("--methods", default="area,spots")
    parser.add_argument("--truth-samples", type=int, default=1024)
    parser.add_argument("--light-samples", type=int, default=512)
    args = parser.parse_args(argv)

    import bpy
    import indirect_spotlights
    import level_suite
    from indirect_spotlights.bake.blender import pipeline
    from indirect_spotlights.bake.core.settings import BakeSettings
    from indirect_spotlights.bake.evaluation import evaluate as ev

    indirect_spotlights.register()
    ev.image_size = lambda render, image_px: GRID  # one pixel per receiver cell
    original = pipeline.solve_steps
    print("scene | method | estimate | renders | gather vs truth render | lights vs their "
          "render | gather / truth energy | model / lights energy", flush=True)
    for name in args.scenes.split(","):
        level_suite.build(name)
        scene, layer = bpy.context.scene, bpy.context.view_layer
        scene.render.resolution_x, scene.render.resolution_y = 480, 320
        scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
        suns = [ob.name for ob in scene.objects if ob.type == "LIGHT" and ob.data.type == "SUN"]
        settings = ev.EvaluateSettings(image_px=GRID[0], truth_samples=args.truth_samples,
                                       light_samples=args.light_samples, eevee=False,
                                       light_noise=False, texel_resolution=0)
        directory = tempfile.mkdtemp(prefix="indirect_spotlights_seen_")
        try:
            with ev.evaluation_scene(scene) as temp:
                truth = ev.render_truth(temp, layer.name, suns, settings, directory)
                for method in args.methods.split(","):
                    captured = []

                    def solve_steps(rsm, bake_settings, limits, level, sun_color=(1.0,) * 3):
                        solved = yield from original(rsm, bake_settings, limits, level,
                                                     sun_color)
                        captured.append((rsm, bake_settings, level, solved))
                        return solved

                    pipeline.solve_steps = solve_steps
                    try:
                        bake = BakeSettings(resolution=256, **level_suite.METHODS[method],
                                            fixed_effects=frozenset(
                                                level_suite.FIXED.get(method, ())))
                        result = ev.bake_and_render(temp, layer.name, bake, truth, settings,
                                                    directory, eevee=False)
                    finally:
                        pipeline.solve_steps = original
                    found = _compare(captured, truth.image, result.cycles.image)
                    print(f"{name} | {method} | " + " | ".join(
                        f"{value:.1%}" if "energy" not in key else f"{value:.3f}"
                        for key, value in found.items()), flush=True)
        finally:
            shutil.rmtree(directory, ignore_errors=True)
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code)
