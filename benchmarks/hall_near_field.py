"""Where the hall's bounce light goes wrong (issue #18): by the object the camera sees, and
by the lights inside the hall.

The hall (benchmarks/occluded_levels.py) is baked with each method at each RSM resolution
and its lights rendered with Cycles against the one-bounce truth, as benchmarks/
level_suite.py does. Each image's light is then split by the object under each pixel (one
ray per pixel from the level's camera) and by the lights: those that stand inside the hall
are rendered alone, one by one, and the one that gives the camera most light is described:
its flux, its cluster's size and how close the nearest surface in front of it stands
(rays over its hemisphere, cast from where it is emitted, bake/blender/surfaces.py).

Writes --out (default out/hall_near_field): results.json and sheet.png (a row per bake:
truth | lights | difference, one exposure), and prints a markdown table headed by the
command.

Run: .venv/bin/python benchmarks/hall_near_field.py [--resolutions 128,256]
        [--methods thesis,spots,area] [--size 64] [--samples 1024] [--light-samples 128]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import emit, pipeline  # noqa: E402
from indirect_spotlights.bake.blender.surfaces import RenderedSurfaces  # noqa: E402
from indirect_spotlights.bake.core import light_models  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402
from indirect_spotlights.bake.evaluation import evaluate as ev  # noqa: E402
from indirect_spotlights.bake.evaluation import metrics, png  # noqa: E402

import level_suite  # noqa: E402

INTERIOR_M = ((-12.0, -5.0, 0.0), (12.0, 5.0, 8.0))
"""The hall's inside, world space (m): lowest and highest corner (occluded_levels.py)."""
BY_OBJECT = "Pillar -9 +1.8"
"""The pillar nearest the camera, 2.9 m from it: a quarter of the image's pixels."""
HEMISPHERE_RAYS = 512
"""Rays over a light's hemisphere that find the nearest surface in front of it."""


def camera_objects(scene: bpy.types.Scene, shape: tuple[int, int]) -> np.ndarray:
    """(h, w) object names: what the scene camera sees at each pixel's centre."""
    camera, depsgraph = scene.camera, bpy.context.evaluated_depsgraph_get()
    top_right, bottom_right, bottom_left, top_left = (
        camera.matrix_world @ corner for corner in camera.data.view_frame(scene=scene))
    origin = camera.matrix_world.translation
    h, w = shape
    names = np.full((h, w), "-", dtype=object)
    for row in range(h):
        for col in range(w):
            u, v = (col + 0.5) / w, (row + 0.5) / h
            point = top_left.lerp(top_right, u).lerp(bottom_left.lerp(bottom_right, u), v)
            hit, _, _, _, ob, _ = scene.ray_cast(depsgraph, origin, (point - origin).normalized())
            names[row, col] = ob.name if hit else "-"
    return names


def hemisphere(normal: np.ndarray, count: int) -> np.ndarray:
    """(count, 3) unit directions spread evenly over the hemisphere round normal (3,)."""
    index = np.arange(count) + 0.5
    z = 1.0 - index / count
    radius, angle = np.sqrt(1.0 - z * z), index * np.pi * (3.0 - np.sqrt(5.0))
    local = np.stack([radius * np.cos(angle), radius * np.sin(angle), z], axis=1)
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    tangent = np.cross(normal, helper)
    tangent /= np.linalg.norm(tangent)
    return local @ np.stack([tangent, np.cross(normal, tangent), normal])


def nearest_in_front_m(rays: RenderedSurfaces, point_m: np.ndarray, normal: np.ndarray) -> float:
    """Distance (m) from point_m (3,) to the nearest surface its hemisphere round normal
    (3,) meets (inf where none)."""
    directions = hemisphere(normal, HEMISPHERE_RAYS)
    starts_m = np.broadcast_to(point_m, directions.shape)
    hit, locations_m, _ = rays.cast(starts_m, directions, 1e3)
    if not hit.any():
        return float("inf")
    return float(np.linalg.norm(locations_m[hit] - starts_m[hit], axis=1).min())


def render_lights(temp: bpy.types.Scene, layer: str, names: list[str], settings,
                  directory: str) -> np.ndarray:
    """(h, w, 3) Cycles render of the named lights alone (DiffDir, as evaluate.py)."""
    with ev.only_these_lights_render(temp, set(names)):
        ev.configure(temp, layer, ev.image_size(temp.render, settings.image_px), "")
        ev.configure_cycles(temp, settings.light_samples, bounces=0, seed=1)
        passes, _ = ev.render(temp, layer, directory, "lights", ("diffuse_direct",))
    return passes["diffuse_direct"]


def inside(point_m) -> bool:
    low, high = INTERIOR_M
    return all(low[i] < point_m[i] < high[i] for i in range(3))


def measure(temp, layer: str, truth: ev.Truth, objects: np.ndarray, settings, directory: str,
            solved: dict) -> dict:
    """The figures of the bake that lights temp now (see the module docstring).
    solved : 'areas_m2' (k,) of the clusters, 'emitted_m' (k, 3) world space, 'texel_m'."""
    lights = emit.generated_lights(temp)
    image = render_lights(temp, layer, [ob.name for ob in lights], settings, directory)
    total = float(truth.image[truth.mask].sum())
    share = lambda picture, where: float(picture[where & truth.mask].sum()) / total  # noqa
    chosen = objects == BY_OBJECT
    inner = [ob for ob in lights if inside(np.array(ob.matrix_world.translation))]
    alone = [(share(render_lights(temp, layer, [ob.name], settings, directory),
                    np.ones_like(chosen)), ob) for ob in inner]
    energy, top = max(alone, key=lambda pair: pair[0])
    at_m = np.array(top.matrix_world.translation)
    normal = -np.array(top.matrix_world.to_3x3().col[2])
    index = int(np.argmin(np.linalg.norm(solved["emitted_m"] - at_m, axis=1)))
    rays = RenderedSurfaces(temp.view_layers[layer], bpy.context.evaluated_depsgraph_get(),
                            np.zeros(3))
    error = metrics.compare(image, truth.image, truth.mask)
    return {"error": error.block_relative_l1, "energy": error.energy_ratio,
            "pillar_energy": share(image, chosen),
            "inside_lights": len(inner), "inside_energy": sum(pair[0] for pair in alone),
            "top_energy": energy, "top_at_m": at_m.round(2).tolist(),
            "top_flux_w": float(emit.emitted_flux_w([top]).mean()),
            "top_radius_m": float(np.sqrt(solved["areas_m2"][index] / np.pi)),
            "top_nearest_m": nearest_in_front_m(rays, at_m, normal),
            "texel_m": solved["texel_m"], "image": image}


def bake(temp, layer: str, settings: BakeSettings) -> dict:
    """Bake into temp; returns what measure needs of the solved lights."""
    found = []
    original = pipeline.solve_steps

    def solve_steps(rsm, bake_settings, limits, level, sun_color=(1.0, 1.0, 1.0)):
        solved = yield from original(rsm, bake_settings, limits, level, sun_color)
        found.append((rsm, solved))
        return solved

    pipeline.solve_steps = solve_steps
    try:
        with bpy.context.temp_override(scene=temp, view_layer=temp.view_layers[layer]):
            pipeline.bake(bpy.context, settings)
    finally:
        pipeline.solve_steps = original
    rsm, solved = found[0]
    lights = solved.lights
    emitted_m = light_models.emitted_m(
        settings.light_model, lights.positions_m, lights.directions, lights.area_m2,
        rsm.texel_size_m, solved.area.clearance_m if solved.area else None) + rsm.origin_m
    return {"areas_m2": lights.area_m2, "emitted_m": emitted_m, "texel_m": rsm.texel_size_m}


def run(args) -> tuple[list[dict], np.ndarray]:
    """Every bake's row, and the sheet (uint8 image)."""
    level_suite.build("hall")
    scene, layer = bpy.context.scene, bpy.context.view_layer.name
    settings = ev.EvaluateSettings(image_px=args.size, truth_samples=args.samples,
                                   light_samples=args.light_samples, eevee=False,
                                   light_noise=False, texel_resolution=0)
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_hall_")
    rows, panels = [], []
    try:
        with ev.evaluation_scene(scene) as temp:
            truth = ev.render_truth(temp, layer, ["Sun"], settings, directory)
            objects = camera_objects(scene, truth.image.shape[:2])
            rows.append({"resolution": 0, "method": "truth", "energy": 1.0, "error": 0.0,
                         "pillar_energy": float(truth.image[(objects == BY_OBJECT)
                                                            & truth.mask].sum()
                                                / truth.image[truth.mask].sum()),
                         "pillar_pixels": float(np.mean(objects == BY_OBJECT)),
                         "noise": truth.noise.block_relative_l1})
            for resolution in args.resolutions:
                for method in args.methods:
                    bake_settings = BakeSettings(resolution=resolution,
                                                 **level_suite.METHODS[method])
                    solved = bake(temp, layer, bake_settings)
                    row = measure(temp, layer, truth, objects, settings, directory, solved)
                    ev.remove_baked(temp)
                    panels.append(picture(truth, row.pop("image")))
                    rows.append({"resolution": resolution, "method": method, **row})
                    print(line(rows[-1]), flush=True)
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    return rows, np.concatenate(panels)


def picture(truth: ev.Truth, image: np.ndarray, scale_px: int = 3) -> np.ndarray:
    """One row of the sheet: truth | lights | difference, scale_px times, a white gap under."""
    scale = metrics.display_scale(truth.image, truth.mask)
    mask = truth.mask[:, :, None]
    row = metrics.side_by_side([metrics.to_display(truth.image * mask, scale),
                                metrics.to_display(image * mask, scale),
                                metrics.difference_image(image, truth.image, scale)])
    row = np.concatenate([row, np.full((4, row.shape[1], 3), 255, dtype=np.uint8)])
    return np.repeat(np.repeat(row, scale_px, axis=0), scale_px, axis=1)


def line(row: dict) -> str:
    if row["method"] == "truth":
        return (f"| truth | - | - | 1.000 | {row['pillar_energy']:.3f} | - | - | - | - | - |")
    return (f"| {row['resolution']} | {level_suite.LABELS[row['method']]} | {row['error']:.1%} | "
            f"{row['energy']:.3f} | {row['pillar_energy']:.3f} | {row['inside_lights']} / "
            f"{row['inside_energy']:.3f} | {row['top_energy']:.3f} at "
            f"({', '.join(f'{v:.2f}' for v in row['top_at_m'])}) | {row['top_flux_w']:.2f} W | "
            f"{row['top_radius_m']:.2f} m | {row['top_nearest_m']:.2f} m |")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolutions", type=lambda t: [int(v) for v in t.split(",")],
                        default=[128, 256])
    parser.add_argument("--methods", type=level_suite.list_argument,
                        default=["thesis", "spots", "area"])
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--samples", type=int, default=1024)
    parser.add_argument("--light-samples", type=int, default=128)
    parser.add_argument("--out", default=os.path.join(level_suite.ROOT, "out", "hall_near_field"))
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    indirect_spotlights.register()
    rows, sheet = run(args)
    png.write_png(os.path.join(args.out, "sheet.png"), sheet)
    with open(os.path.join(args.out, "results.json"), "w", encoding="utf-8") as stream:
        json.dump({"blender_version": bpy.app.version_string, "rows": rows}, stream, indent=1)
    print(f"`benchmarks/hall_near_field.py {' '.join(argv)}`\n\n| RSM | method | error | "
          f"energy | on the near pillar | lights inside / their energy | most from one "
          f"light | its flux | its cluster's radius | nearest surface in front |\n"
          + "|---" * 10 + "|")
    for row in rows:
        print(line(row))
    print(f"\n'{BY_OBJECT}' fills {rows[0]['pillar_pixels']:.1%} of the image; truth noise "
          f"{rows[0]['noise']:.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
