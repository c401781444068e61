"""Precision of a bake 20 km from the origin: rendered in place vs moved near the origin.

Blender keeps object and camera transforms in float32, and Cycles and EEVEE work in float32
world space, so a level rendered where it sits gets positions in steps of 2 mm at 20 km. The
capture renders it instead through a collection instance moved by an exact offset
(sun_camera.render_origin) and adds the offset back in float64. This script prints:

1. the distance of captured texel positions from the analytic plane they lie on, for the
   level at 0, 1 km and 20 km, rendered in place (origin 0) and moved (the bake's way);
2. a whole bake of a small level at the origin and 20 km away: light counts and the largest
   difference of light positions (shifted back), flux and direction.

Run: .venv/bin/python benchmarks/far_from_origin.py [--eevee]
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
from dataclasses import replace

import bpy
import numpy as np

import indirect_spotlights
from indirect_spotlights.bake.blender import capture, exr
from indirect_spotlights.bake.core import solve
from indirect_spotlights.bake.core.clustering import drain
from indirect_spotlights.bake.core.matching import limits_for_level
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.core.sun_camera import fit_sun_camera, render_origin

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "tests"))
import builders  # noqa: E402  (the test scenes' builders)

SHIFTS = {"origin": (0.0, 0.0, 0.0), "1 km": (1000.0, -700.0, 50.0),
          "20 km": (20000.0, -20000.0, 256.0)}


def tilted_plane_scene(shift):
    """A 4 m plane tilted about two axes and a sun at 30°: no axis lines up with anything."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    plane = builders.plane(scene, size=4.0, location=np.add(shift, (0.3, -0.2, 0.1)).tolist())
    plane.rotation_euler = (0.3, -0.2, 0.1)
    tilt = math.radians(30.0)
    builders.sun(scene, direction=(math.sin(tilt), 0.2, -math.cos(tilt)))
    bpy.context.view_layer.update()
    return scene, plane


def rsm_of(scene, engine, resolution, moved):
    """The RSM of the scene's sun, rendered moved near the origin (the bake) or in place."""
    view_layer = bpy.context.view_layer
    depsgraph = bpy.context.evaluated_depsgraph_get()
    sun = capture.find_suns(view_layer, depsgraph)[0]
    corners = capture.lit_geometry_corners(view_layer, depsgraph)
    if moved:
        return capture.capture(scene, view_layer, corners, sun, resolution, engine)
    camera = fit_sun_camera(corners, sun.rotation, resolution)
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_")
    try:
        path = capture.render_sun_view(scene, view_layer, camera, engine, directory)
        return capture.rsm_from_passes(exr.read_channels(path), view_layer.name, camera, sun,
                                       engine)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def plane_errors(engine):
    print(f"1. Texel distance from the analytic plane ({engine}, 128 texels), mm")
    for label, shift in SHIFTS.items():
        row = [f"   {label:7s}"]
        for moved in (False, True):
            scene, plane = tilted_plane_scene(shift)
            rsm = rsm_of(scene, engine, 128, moved)
            matrix = np.array(plane.matrix_world, dtype=np.float64)  # as Blender stores it
            normal = matrix[:3, 2] / np.linalg.norm(matrix[:3, 2])
            error = (rsm.positions_m - matrix[:3, 3]) @ normal
            row.append(f"{'moved' if moved else 'in place'}: max {np.abs(error).max() * 1e3:.4f}"
                       f" rms {np.sqrt(np.mean(error ** 2)) * 1e3:.4f} ({rsm.texel_count} texels)")
        print("  ".join(row), flush=True)


def lights_of(shift, engine, moved):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    builders.small_level(scene, shift)
    bpy.context.view_layer.update()
    rsm = rsm_of(scene, engine, 128, moved)
    settings = BakeSettings(mode="thesis", engine=engine, resolution=128)
    limits = limits_for_level(settings.limits, rsm.texel_size_m, rsm.level_size_m)
    return drain(solve.clustered_steps(rsm, settings, limits), None).shifted(rsm.origin_m)


def bake_comparison(engine):
    print(f"2. Whole bake at the origin vs 20 km away, shifted back ({engine}, 128 texels)")
    shift = np.array(SHIFTS["20 km"])
    for moved in (False, True):
        near, far = lights_of((0.0, 0.0, 0.0), engine, moved), lights_of(shift, engine, moved)
        label = "moved   " if moved else "in place"
        if near.count != far.count:
            print(f"   {label}: {near.count} lights at the origin, {far.count} at 20 km")
            continue
        print(f"   {label}: {near.count} lights each; largest position difference "
              f"{np.abs(far.positions_m - shift - near.positions_m).max():.3g} m, "
              f"flux {np.abs(far.flux_w - near.flux_w).max():.3g} W, direction "
              f"{np.abs(far.directions - near.directions).max():.3g}; same texel groups: "
              f"{np.array_equal(near.labels, far.labels)}", flush=True)


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--eevee", action="store_true",
                        help="render the sun's view with EEVEE instead of Cycles")
    args = parser.parse_args(argv)  # before registering: --help costs no Blender work
    indirect_spotlights.register()
    engine = "EEVEE" if args.eevee else "CYCLES"
    print(f"Blender {bpy.app.version_string}")
    plane_errors(engine)
    bake_comparison(engine)


if __name__ == "__main__":
    main(sys.argv[1:])
