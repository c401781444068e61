"""What Clear costs with 1,000 to 20,000 generated lights, against deleting the lights and
their data in one batch_remove (the code before) in the same process.

The small level of tests/builders.py gets N generated lights (emit.emit, as a bake makes
them, panel_draw.py's), then the Clear operator's execute runs (the confirmation is the
invoke's); the same N lights again, then one batch_remove of the objects and their data.
Prints seconds and the ratio.

Run: .venv/bin/python benchmarks/clear_speed.py [--lights 1000,10000,20000]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, os.pardir, "tests"))
import builders  # noqa: E402
from panel_draw import _lights  # noqa: E402

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import emit  # noqa: E402


def _made(scene, sun, count: int) -> list:
    emit.emit(scene, [emit.LightBatch(sun=sun, lights=_lights(count), offset_m=0.05,
                                      reach_m=5.0)])
    return emit.generated_lights(scene)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--lights", default="1000,10000,20000")
    args = parser.parse_args(argv)
    indirect_spotlights.register()
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    builders.small_level(scene)
    sun = next(ob for ob in scene.objects if ob.type == "LIGHT")
    print(f"Blender {bpy.app.version_string}")
    print("| lights | Clear s | one batch_remove s (before) | ratio |")
    print("| --- | --- | --- | --- |")
    for count in (int(value) for value in args.lights.split(",")):
        _made(scene, sun, count)
        tick = time.perf_counter()
        bpy.ops.indirect_spotlights.clear("EXEC_DEFAULT")
        clear_s = time.perf_counter() - tick
        objects = _made(scene, sun, count)
        tick = time.perf_counter()
        bpy.data.batch_remove(ids=objects + [ob.data for ob in objects])
        scene.indirect_spotlights.sources.clear()
        before_s = time.perf_counter() - tick
        print(f"| {count:,} | {clear_s:.2f} | {before_s:.2f} | {before_s / clear_s:.2f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
