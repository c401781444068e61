"""How long Live takes from a turn of the sun to the lights being updated.

Per scene (the Cornell box; a 12 m level: a floor with 24 blocks, the thesis's 12 m scene
as benchmarks/synthetic_level.py makes it, built in Blender; with --scenes also the
monastery of benchmarks/accuracy_sweep.py, a messy real level) and draft RSM resolution:
Live is turned on, warmed up, and the sun is turned by 2 degrees 20 times. Each latency is
the wall time from setting the sun's rotation, through the depsgraph update that Live's
handler hears, to the end of the timer call that baked the draft (what a viewport waits
for). Prints the median and the worst, and the median split of the draft's stages
(capture, cluster, emit; "rest": reading the scene, the handlers, the depsgraph update).
Then the same while another process keeps one core busy.

Run: .venv/bin/python benchmarks/live_latency.py [--turns 20] [--resolutions 64,128]
       [--repeat 1]   (of several runs of the turns, the one with the lowest median)
       [--scenes cornell,level,monastery] [--draft-mode thesis]   (the drafts before the
       grid clustering: the thesis's clustering, every light shadowed)
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import os
import statistics
import sys
import time

import bpy
from mathutils import Quaternion

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import live  # noqa: E402
from indirect_spotlights.demo import cornell_box  # noqa: E402
from indirect_spotlights.demo.scenes import box, diffuse_material  # noqa: E402
import accuracy_sweep  # noqa: E402
from blas_threads import busy_cores  # noqa: E402
from synthetic_level import LEVEL_SIZE_M  # noqa: E402

STAGES = ("capture", "cluster", "emit")


def build_level(blocks: int = 24, seed: int = 0) -> bpy.types.Scene:
    """The 12 m level in Blender: a floor and `blocks` boxes of the synthetic level's sizes,
    heights and colours (synthetic_level.synthetic_rsm's draws), under a sun."""
    import numpy as np

    cornell_box.build()  # an empty file with a black world and a sun
    scene = bpy.context.scene
    for ob in [ob for ob in scene.objects if ob.type == "MESH"]:
        bpy.data.objects.remove(ob)
    rng = np.random.default_rng(seed)
    box(scene, "Floor", (0.0, 0.0, -0.2), (LEVEL_SIZE_M, LEVEL_SIZE_M, 0.0),
        diffuse_material("Floor", (0.65, 0.65, 0.65)))
    for index in range(blocks):
        x0, y0 = rng.uniform(0.0, LEVEL_SIZE_M - 2.0, size=2)
        w, d = rng.uniform(0.8, 2.5, size=2)
        height = rng.uniform(0.3, 3.0)
        colour = tuple(rng.uniform(0.05, 0.9, size=3))
        box(scene, f"Block {index}", (x0, y0, 0.0), (x0 + w, y0 + d, height),
            diffuse_material(f"Block {index}", colour))
    return scene


def turns(count: int) -> tuple[list[float], list[dict]]:
    """(latency s, the draft's stage seconds) of `count` turns of the sun by 2 degrees."""
    sun = bpy.data.objects["Sun"]
    latencies, stages = [], []
    for _ in range(count):
        start = time.perf_counter()
        sun.rotation_quaternion = Quaternion((0.0, 0.0, 1.0), math.radians(2.0)) \
            @ sun.rotation_quaternion
        bpy.context.view_layer.update()  # the depsgraph update a redraw makes
        drafts = live.session().drafts
        live.tick()
        latencies.append(time.perf_counter() - start)
        if live.session() is None or live.session().drafts != drafts + 1:
            raise SystemExit(f"Live did not bake: {bpy.context.scene.indirect_spotlights.live_error}")
        stages.append(live.session().last_draft.seconds)
    return latencies, stages


def measure(scene_name: str, resolution: int, count: int, load: str, repeat: int) -> None:
    """Print one row: of `repeat` runs of `count` turns, the one with the lowest median (the
    machine is shared: the others carry more of its other load)."""
    live.DRAFT_RESOLUTION = resolution
    live.start(bpy.context)
    try:
        turns(3)  # warm: the first render, the ray-cast tree, caches
        runs = [turns(count) for _ in range(repeat)]
    finally:
        live.stop()
    latencies, stages = min(runs, key=lambda run: statistics.median(run[0]))
    median = statistics.median(latencies)
    split = {stage: statistics.median(run[stage] for run in stages) for stage in STAGES}
    rest = median - sum(split.values())
    print(f"| {scene_name} | {resolution} | {load} | {1e3 * median:.0f} | "
          f"{1e3 * max(latencies):.0f} | "
          + " | ".join(f"{1e3 * split[stage]:.0f}" for stage in STAGES)
          + f" | {1e3 * rest:.0f} |", flush=True)


@contextlib.contextmanager
def drafts_clustered_by(mode: str):
    """Within the block Live's drafts cluster in `mode` ("draft": as they ship; "thesis": as
    before the grid), everything else about them as it is."""
    shipped = live.draft_settings
    live.draft_settings = lambda settings: dataclasses.replace(shipped(settings), mode=mode)
    try:
        yield
    finally:
        live.draft_settings = shipped


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--turns", type=int, default=20)
    parser.add_argument("--resolutions", default="64,128")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--scenes", default="cornell,level")
    parser.add_argument("--draft-mode", choices=("draft", "thesis"), default="draft")
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    live.QUIET_S = math.inf  # drafts only: the final bake is as any bake's
    resolutions = [int(value) for value in args.resolutions.split(",")]
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores)")
    print("| scene | RSM | other load | median ms | worst ms | capture ms | cluster ms "
          "| emit ms | rest ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    scenes = {"cornell": ("Cornell box", cornell_box.build), "level": ("12 m level", build_level),
              "monastery": ("monastery", lambda: accuracy_sweep.build("samurai"))}
    with drafts_clustered_by(args.draft_mode):
        for scene_name, build in (scenes[name] for name in args.scenes.split(",")):
            for busy in (0, 1):
                build()
                bpy.context.scene.indirect_spotlights.resolution = max(resolutions)
                for resolution in resolutions:
                    if busy:
                        with busy_cores(1, 600.0):
                            measure(scene_name, resolution, args.turns, "1 core busy",
                                    args.repeat)
                    else:
                        measure(scene_name, resolution, args.turns, "idle", args.repeat)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    indirect_spotlights.unregister()
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code)  # the bpy module's teardown can hang after a run (tests/conftest.py)
