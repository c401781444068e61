"""Which clustering spends a light budget best: thesis (greedy refinement), thesis with
tighter limits merged to the budget (clustering.merge_to_budget), flux-weighted k-means in
(position, normal, colour), and error-driven splitting (refine.py), all judged by the NumPy
estimate against one light per texel (estimate.py; no visibility), on real captures.

Run: .venv/bin/python benchmarks/adaptive_compare.py [--scenes cornell,interior,outdoor,samurai]
     [--resolution 256] [--share 0.02]
(scenes from benchmarks/suite_blends.py in out/suite/). Prints per scene and method: lights,
estimated error, seconds; and the shuffle check of the adaptive mode (same texels, shuffled).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import bpy
import numpy as np

from indirect_spotlights import register
from indirect_spotlights.bake.blender import capture
from indirect_spotlights.bake.core import clustering, estimate, refine
from indirect_spotlights.bake.core.matching import MatchLimits, limits_for_level

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def capture_rsm(path: str, resolution: int):
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    scene, layer = bpy.context.scene, bpy.context.view_layer
    depsgraph = bpy.context.evaluated_depsgraph_get()
    sun = capture.find_suns(layer, depsgraph, "")[0]
    corners = capture.lit_geometry_corners(layer, depsgraph)
    return capture.capture(scene, layer, corners, sun, resolution, "CYCLES")


def kmeans_labels(p, n, f, k, scale_m, iterations=8):
    """Flux-weighted Lloyd iterations in (position / scale_m, normal, chroma), seeded by the
    k texels of smallest position hash (order-independent). Labels (n,) int64."""
    chroma = f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-30)
    x = np.hstack([p / scale_m, n, chroma])
    w = f.sum(axis=1)
    centres = x[np.argsort(estimate.position_hash(p), kind="stable")[:k]]
    labels = np.zeros(len(p), dtype=np.int64)
    for _ in range(iterations):
        x2 = np.einsum("ij,ij->i", x, x)
        for start in range(0, len(x), 4096):
            part = x[start:start + 4096]
            d = x2[start:start + 4096, None] - 2.0 * part @ centres.T + np.einsum(
                "ij,ij->i", centres, centres)[None, :]
            labels[start:start + 4096] = np.argmin(d, axis=1)
        weight = np.bincount(labels, weights=w, minlength=k)
        for column in range(x.shape[1]):
            total = np.bincount(labels, weights=w * x[:, column], minlength=k)
            centres[:, column] = np.where(weight > 0, total / np.where(weight > 0, weight, 1),
                                          centres[:, column])
    _, compact = np.unique(labels, return_inverse=True)
    return compact.astype(np.int64)


def adaptive_lights(p, n, f, a, t, budget):
    """The adaptive mode's spots, anchored on their texels as the bake anchors them."""
    labels, _ = clustering.drain(refine.adaptive_label_steps(p, n, f, a, t, budget), None)
    return refine.anchored(clustering.aggregate(labels, p, n, f, a), p, n, t)


def main(argv):
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", default="cornell,interior,outdoor,samurai")
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--share", type=float, default=0.02)
    args = parser.parse_args(argv)
    register()
    for name in args.scenes.split(","):
        rsm = capture_rsm(os.path.join(REPO, "out", "suite", f"{name}.blend"), args.resolution)
        p = rsm.positions_m - rsm.origin_m
        n, f, a, t = rsm.normals, rsm.flux_w, rsm.surface_area_m2, rsm.texel_size_m
        budget = refine.default_budget(rsm.texel_count, rsm.resolution)
        limits = limits_for_level(MatchLimits(), t, rsm.level_size_m)
        print(f"\n{name}: {rsm.texel_count} texels, texel {t:.3f} m, budget {budget} lights")

        def row(label, make):
            tick = time.perf_counter()
            lights = make()
            seconds = time.perf_counter() - tick
            error = refine.estimated_error(lights, p, n, f, a, t)
            print(f"  {label:<38} {lights.count:>6} lights  estimate {error:6.1%}  "
                  f"{seconds:6.2f} s", flush=True)
            return lights

        row("thesis defaults", lambda: clustering.cluster(p, n, f, a, "thesis", limits))
        for factor in (0.5, 0.25):
            tight = MatchLimits(limits.distance_m * factor, limits.direction * factor,
                                limits.color * factor, limits.depth_m * factor)
            row(f"thesis x{factor} limits, merged to budget", lambda: clustering.merge_to_budget(
                clustering.cluster(p, n, f, a, "thesis", tight), p, n, f, a, budget))
        row("flux-weighted k-means (p, n, colour)", lambda: clustering.aggregate(
            kmeans_labels(p, n, f, budget, limits.distance_m), p, n, f, a))
        row("k-means, lights on their nearest texel", lambda: refine.anchored(
            clustering.aggregate(kmeans_labels(p, n, f, budget, limits.distance_m), p, n, f, a),
            p, n, t))
        adaptive = row("adaptive (error-driven splits)",
                       lambda: adaptive_lights(p, n, f, a, t, budget))
        row("adaptive, lights at the cluster mean", lambda: clustering.aggregate(
            adaptive.labels, p, n, f, a))
        shuffle = np.random.default_rng(1).permutation(len(p))
        moved = adaptive_lights(p[shuffle], n[shuffle], f[shuffle], a[shuffle], t, budget)
        same = np.array_equal(moved.labels, adaptive.labels[shuffle])
        print(f"  shuffled texels: same labels {same}, largest light move "
              f"{np.abs(moved.positions_m - adaptive.positions_m).max():.2e} m, flux "
              f"{np.abs(moved.flux_w - adaptive.flux_w).max():.2e} W")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]))
