"""Speed and memory of capture, clustering and emission at growing RSM sizes.

Run: .venv/bin/python benchmarks/scaling.py [--sizes 128 256 512 1024 2048] [--baseline-max 300]

Prints, per RSM size: texel count, wall time (best of --repeat runs) and peak traced memory
of each stage, the growth exponent of clustering time with texel count, and the ratio to a
straightforward implementation of the thesis's greedy loop (benchmarks/thesis_baseline.py)
run in the same process on the same texels, up to --baseline-max² texels (it grows about
quadratically). Then the emission of 5,000 lights and their replacement by a re-bake, and a
full bake of a thesis-sized case (the Cornell box, ~15k lit texels), capture to lights.
Clustering runs on procedural levels of 12 m and 48 m (synthetic_level.py; the larger one
has clusters that multiply with the resolution, as a big level's do once the distance limit
is clamped to 8 texels); capture on the Cornell box.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from synthetic_level import LEVEL_SIZE_M, synthetic_rsm  # noqa: E402
from thesis_baseline import baseline_labels  # noqa: E402

from indirect_spotlights.bake.core import clustering  # noqa: E402
from indirect_spotlights.bake.core.matching import MatchLimits, limits_for_level  # noqa: E402


def timed(function, repeat=1):
    """(best wall seconds, peak traced MiB, result) of function().

    Timed runs go without tracing (tracemalloc slows Python-level work several times); one
    more run under tracemalloc measures the peak of memory allocated through Python and
    NumPy (not Blender's own C allocations: see the process peak RSS printed at the end).
    """
    best, result = math.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    tracemalloc.start()
    function()
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return best, peak, result


def cluster_rows(sizes, baseline_max, repeat, level_m):
    blocks = int(round(24 * (level_m / LEVEL_SIZE_M) ** 2))
    print(f"clustering (procedural {level_m:g} m level, {blocks} blocks, thesis defaults "
          "clamped to the level as a bake does)")
    print(f"{'RSM':>6} {'texels':>9} {'lights':>6} {'limit m':>7} {'seconds':>8} "
          f"{'peak MiB':>9} {'exponent':>8} {'baseline s':>10} {'ratio':>6}")
    previous, differ = None, False
    for size in sizes:
        positions, normals, flux, area = synthetic_rsm(size, blocks=blocks, level_size_m=level_m,
                                                       jitter_texels=1e-4)
        limits = limits_for_level(MatchLimits(), level_m / size, level_m)
        seconds, peak, lights = timed(
            lambda: clustering.cluster(positions, normals, flux, area, limits=limits), repeat)
        exponent = ""
        if previous is not None:
            exponent = f"{math.log(seconds / previous[1]) / math.log(len(positions) / previous[0]):.2f}"
        previous = (len(positions), seconds)
        base_text, ratio_text = "-", "-"
        if size <= baseline_max:
            base_seconds, _, base = timed(lambda: baseline_labels(positions, normals, flux,
                                                                  limits))
            same = np.array_equal(base, lights.labels)
            differ |= not same
            base_text = f"{base_seconds:.3f}"
            ratio_text = f"{base_seconds / seconds:.1f}" + ("" if same else "*")
        print(f"{size:>5}² {len(positions):>9} {lights.count:>6} {limits.distance_m:>7.3g} "
              f"{seconds:>8.3f} {peak:>9.0f} {exponent:>8} {base_text:>10} {ratio_text:>6}")
    if differ:
        print("(* the baseline's labels differ: a bug, as the texels are jittered off the "
              "lattice so that nothing ties at a limit)")


def blender_rows(sizes, repeat):
    import bpy

    import indirect_spotlights
    from indirect_spotlights.bake.blender import capture, emit
    from indirect_spotlights.bake.core import solve
    from indirect_spotlights.bake.core.clustering import drain
    from indirect_spotlights.bake.core.clustering import AggregateLights
    from indirect_spotlights.bake.core.settings import BakeSettings
    from indirect_spotlights.bake.blender.pipeline import bake
    from indirect_spotlights.demo import cornell_box

    indirect_spotlights.register()
    scene = cornell_box.build()
    layer = bpy.context.view_layer
    depsgraph = bpy.context.evaluated_depsgraph_get()
    sun = capture.find_suns(layer, depsgraph)[0]
    corners = capture.lit_geometry_corners(layer, depsgraph)
    print("\ncapture (Cornell box, Cycles: render, EXR write and read), then the bake's whole "
          "cluster stage\n(texture-smoothed colour test, clustering, aggregation)")
    print(f"{'RSM':>6} {'texels':>9} {'capture s':>9} {'peak MiB':>9} {'cluster s':>9} "
          f"{'peak MiB':>9} {'lights':>6}")
    for size in sizes:
        seconds, peak, rsm = timed(
            lambda: capture.capture(scene, layer, corners, sun, size, "CYCLES"), repeat)
        settings = BakeSettings(mode="thesis", resolution=size)
        limits = limits_for_level(settings.limits, rsm.texel_size_m, rsm.level_size_m)
        cluster_s, cluster_peak, lights = timed(
            lambda: drain(solve.clustered_steps(rsm, settings, limits), None), repeat)
        print(f"{size:>5}² {rsm.texel_count:>9} {seconds:>9.3f} {peak:>9.0f} {cluster_s:>9.3f} "
              f"{cluster_peak:>9.0f} {lights.count:>6}")

    rng = np.random.default_rng(0)
    count = 5000
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    lights = AggregateLights(rng.uniform(0, 10, (count, 3)), directions,
                             rng.uniform(0.1, 1.0, (count, 3)), np.ones(count, dtype=np.int64),
                             np.ones(count), np.zeros(0, dtype=np.int64), np.full(count, 0.5))
    batch = emit.LightBatch(bpy.data.objects["Sun"], lights, 0.01, 20.0)
    first, _, _ = timed(lambda: emit.emit(scene, [batch]))
    again, _, _ = timed(lambda: emit.emit(scene, [batch]))
    clear, _, _ = timed(lambda: emit.remove_generated(scene))
    print(f"\nemission of {count} lights: first {first:.3f} s, re-bake {again:.3f} s, "
          f"clear {clear:.3f} s")

    bake(bpy.context, BakeSettings(
        mode="thesis", resolution=150))  # warm, as in a batch of many files
    runs = []
    for _ in range(repeat):
        report = bake(bpy.context, BakeSettings(mode="thesis", resolution=150))
        runs.append(report.seconds)
    best = min(runs, key=lambda seconds: seconds["total"])
    print(f"\nfull bake, Cornell box at 150² ({report.texels} lit texels -> {report.lights} "
          f"lights): " + ", ".join(f"{k} {v:.3f} s" for k, v in best.items()))
    indirect_spotlights.unregister()


def _peak_rss_mib() -> float:
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512, 1024, 2048])
    parser.add_argument("--baseline-max", type=int, default=300)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-blender", action="store_true", help="clustering only")
    parser.add_argument("--levels", type=float, nargs="+", default=[12.0, 48.0],
                        help="procedural level sizes in metres (blocks in proportion to area)")
    args = parser.parse_args()
    sizes = sorted(set(args.sizes) | {s for s in (256, 300) if s <= args.baseline_max})
    for level_m in args.levels:
        cluster_rows(sizes, args.baseline_max, args.repeat, level_m)
    print(f"process peak RSS after clustering: {_peak_rss_mib():.0f} MiB")
    if not args.no_blender:
        blender_rows(args.sizes, args.repeat)
        print(f"process peak RSS at the end: {_peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    main()
