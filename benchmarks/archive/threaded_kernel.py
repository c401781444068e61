"""Tried for issue #23 goal 2, not kept: the adaptive clustering's kernel on two threads.

estimate.irradiance is patched to split its receivers in two halves, each computed on a
thread of a pool of two (NumPy releases the GIL in its loops and matrix products). Each
level is baked once with adaptive spots and area lights at RSM 256 to capture the
clustering's arguments; then refine.adaptive_label_steps runs 3 times each way, alternating,
with NumPy's BLAS held to one thread as the bake holds it. Prints the fastest of each and
whether the labels are the same.

Run: .venv/bin/python benchmarks/archive/threaded_kernel.py [--scenes cornell,level]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import bpy
import numpy as np

# Archived: the siblings it imports (level_suite, ...) are in benchmarks/, one folder up.
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import pipeline  # noqa: E402
from indirect_spotlights.bake.core import clustering, estimate, refine, threads  # noqa: E402
from indirect_spotlights.bake.core.settings import BakeSettings  # noqa: E402

import accuracy_sweep  # noqa: E402
from block_level import build_block_level  # noqa: E402
from recording import Recorder  # noqa: E402

ONE_THREAD = estimate.irradiance
POOL = ThreadPoolExecutor(2)


def two_threads(light_m, direction, flux_w, radius2_m2, lambertian, receiver_m,
                receiver_normal, texel_size_m, group=None):
    """estimate.irradiance with its receivers in two halves, one per thread."""
    m = len(receiver_m)
    if m < 256 or len(light_m) < 64:
        return ONE_THREAD(light_m, direction, flux_w, radius2_m2, lambertian, receiver_m,
                          receiver_normal, texel_size_m, group)
    parts = [POOL.submit(ONE_THREAD, light_m, direction, flux_w, radius2_m2, lambertian,
                         receiver_m[half], receiver_normal[half], texel_size_m, group)
             for half in (slice(0, m // 2), slice(m // 2, m))]
    return np.hstack([part.result() for part in parts])


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", default="cornell,level")
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    recorder = Recorder(refine.adaptive_label_steps)
    steps = recorder.function
    refine.adaptive_label_steps = recorder
    print(f"bpy {bpy.app.version_string}, load average {os.getloadavg()[0]:.2f}")
    print("| level | light model | one thread s | two threads s | same labels |\n"
          "|---|---|---|---|---|")
    for name in args.scenes.split(","):
        build_block_level() if name == "level" else accuracy_sweep.build(name)
        for model in ("SPOT", "AREA"):
            recorder.calls.clear()
            pipeline.bake(bpy.context, BakeSettings(resolution=256, mode="adaptive",
                                                    light_model=model))
            call_args, call_kwargs = recorder.calls[0]
            seconds, labels = {ONE_THREAD: [], two_threads: []}, {}
            with threads.single_threaded_blas():
                for _ in range(3):
                    for kernel in (ONE_THREAD, two_threads):
                        estimate.irradiance = kernel
                        tick = time.perf_counter()
                        labels[kernel], _ = clustering.drain(steps(*call_args, **call_kwargs),
                                                             None)
                        seconds[kernel].append(time.perf_counter() - tick)
            estimate.irradiance = ONE_THREAD
            print(f"| {name} | {model} | {min(seconds[ONE_THREAD]):.3f} | "
                  f"{min(seconds[two_threads]):.3f} | "
                  f"{np.array_equal(labels[ONE_THREAD], labels[two_threads])} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
