"""Time and peak memory of a 2048² RSM (about 4M lit texels): capture, then clustering.

The scene is a 40 m textured floor with a few boxes under a sun almost straight down, so the
sun's view is nearly all lit texels. Stages are timed one by one; after each the script prints
the process's peak resident memory so far (resource.getrusage, which counts Blender's own
render buffers too) and the peak of Python/NumPy allocations within the stage (tracemalloc).
Clustering is stopped after --cluster-seconds (default 300) through its progress callback,
and the fraction it reached is printed with the time it would take at that pace.

Run: .venv/bin/python benchmarks/rsm_2048.py [--resolution 2048] [--cluster-seconds 300]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import sys
import tempfile
import time
import tracemalloc
from dataclasses import replace

import bpy
import numpy as np

import indirect_spotlights
from indirect_spotlights.bake.blender import capture, exr
from indirect_spotlights.bake.core import solve
from indirect_spotlights.bake.core import clustering
from indirect_spotlights.bake.core.matching import limits_for_level
from indirect_spotlights.bake.core.settings import BakeSettings
from indirect_spotlights.bake.core.rsm import texture_smoothed_flux
from indirect_spotlights.bake.core.sun_camera import fit_sun_camera, render_origin

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "tests"))
import builders  # noqa: E402  (the test scenes' builders)


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


class Stage:
    """Times a stage and measures its Python/NumPy allocation peak."""

    def __init__(self, name):
        self.name = name

    def __enter__(self):
        tracemalloc.start()
        self.started = time.perf_counter()
        return self

    def __exit__(self, *exc):
        seconds = time.perf_counter() - self.started
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"{self.name:34s} {seconds:8.2f} s   NumPy/Python peak {peak / 2 ** 20:8.0f} MiB   "
              f"process peak so far {peak_rss_mib():8.0f} MiB", flush=True)
        return False


def build_scene():
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    floor = builders.plane(scene, "Floor", size=40.0, rgb=(0.6, 0.5, 0.4))
    tree = floor.active_material.node_tree
    noise = tree.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 40.0
    tree.links.new(noise.outputs["Color"], tree.nodes["Diffuse BSDF"].inputs["Color"])
    for index, (x, y) in enumerate([(-10, -8), (6, 9), (12, -12), (-14, 13)]):
        bpy.ops.mesh.primitive_cube_add(size=3.0, location=(x, y, 1.5))
        bpy.context.active_object.data.materials.append(
            builders.diffuse_material(f"Box {index}", (0.2 + 0.2 * index, 0.5, 0.8 - 0.2 * index)))
    sun = builders.sun(scene)
    # Tilted a little, not spun about the vertical: the sun's view is square to the floor.
    sun.rotation_mode = "XYZ"
    sun.rotation_euler = (0.05, 0.03, 0.0)
    bpy.context.view_layer.update()
    return scene


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--resolution", type=int, default=2048)
    parser.add_argument("--cluster-seconds", type=float, default=300.0)
    args = parser.parse_args()
    indirect_spotlights.register()
    scene = build_scene()
    view_layer, depsgraph = bpy.context.view_layer, bpy.context.evaluated_depsgraph_get()
    sun = capture.find_suns(view_layer, depsgraph)[0]
    corners = capture.lit_geometry_corners(view_layer, depsgraph)
    print(f"Blender {bpy.app.version_string}, {args.resolution}² RSM; process peak before the "
          f"bake {peak_rss_mib():.0f} MiB", flush=True)

    # capture.capture, stage by stage.
    camera = fit_sun_camera(corners, sun.rotation, args.resolution)
    origin = render_origin(corners)
    directory = tempfile.mkdtemp(prefix="indirect_spotlights_")
    try:
        with Stage("render (Cycles, 1 sample)"):
            path = capture.render_sun_view(scene, view_layer, camera, "CYCLES", directory, origin)
        size_mib = os.path.getsize(path) / 2 ** 20
        with Stage(f"read EXR ({size_mib:.0f} MiB on disk)"):
            channels = exr.read_channels(path)
        with Stage("passes to texels (rsm_from_passes)"):
            rsm = capture.rsm_from_passes(channels, view_layer.name,
                                          replace(camera, location_m=camera.location_m - origin),
                                          sun, "CYCLES", origin)
        del channels
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    print(f"{rsm.texel_count} lit texels of {args.resolution ** 2}", flush=True)

    settings = BakeSettings(mode="thesis", resolution=args.resolution)
    limits = limits_for_level(settings.limits, rsm.texel_size_m, rsm.level_size_m)
    radius = int(round(solve.TEXTURE_SMOOTHING_FRACTION * limits.distance_m / rsm.texel_size_m))
    with Stage(f"texture smoothing (radius {radius} texels)"):
        match_flux = texture_smoothed_flux(rsm.flux_w, rsm.normals, rsm.pixel_index,
                                           rsm.image_shape, radius,
                                           solve.TEXTURE_COLOR_RANGE * limits.color)

    class OutOfTime(Exception):
        pass

    reached = {"fraction": 0.0}
    started = time.perf_counter()

    def progress(fraction):
        reached["fraction"] = fraction
        if time.perf_counter() - started > args.cluster_seconds:
            raise OutOfTime

    finished = False
    with Stage("clustering (thesis)"):
        try:
            lights = clustering.cluster(rsm.positions_m - rsm.origin_m, rsm.normals, match_flux,
                                        rsm.surface_area_m2, "thesis", limits, progress)
            finished = True
        except OutOfTime:
            pass
    elapsed = time.perf_counter() - started
    if finished:
        print(f"clustering finished: {lights.count} lights in {elapsed:.1f} s")
    else:
        fraction = reached["fraction"]
        # Progress runs 0..0.5 through refinement (by texels claimed), 0.5..1 through
        # aggregation (by samplers): a pace before 0.5 extrapolates refinement only.
        print(f"clustering stopped at the {args.cluster_seconds:.0f} s bound: progress "
              f"{fraction:.3f} of 1 (refinement claimed {min(fraction, 0.5) * 2:.1%} of the "
              f"texels); at that pace refinement alone would take "
              f"{elapsed / max(min(fraction, 0.5) * 2, 1e-9):.0f} s")
    print(f"process peak {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
