"""What drawing the sidebar costs with 0, 1,000 and 10,000 generated lights.

The small level of tests/builders.py is baked once (its figures and decisions fill the
panel), then its sun's lights are replaced by N generated lights (emit.emit, as a bake
makes them) and counted as a bake counts them. Each draw is the top panel and all five
sub-panels, open, through the recording layout of tests/test_panel.py, with every button's
poll run as Blender runs it to grey a button out. Prints the median ms per draw, its ratio to
the draw with no lights, and what counting the lights costs (after a bake, a Clear, a load
or an undo; never on draw).

Run: .venv/bin/python benchmarks/panel_draw.py [--lights 0,1000,10000] [--draws 200]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, os.pardir, "tests"))
import builders  # noqa: E402
from test_panel import draw_sidebar  # noqa: E402

import indirect_spotlights  # noqa: E402
from indirect_spotlights.bake.blender import emit  # noqa: E402
from indirect_spotlights.bake.core.clustering import AggregateLights  # noqa: E402
from indirect_spotlights.properties import count_lights  # noqa: E402


def _lights(count: int) -> AggregateLights:
    rng = np.random.default_rng(1)
    up = np.tile([0.0, 0.0, 1.0], (count, 1))
    return AggregateLights(rng.uniform(-3.0, 3.0, (count, 3)), up, np.full((count, 3), 0.01),
                           np.ones(count, np.int64), np.full(count, 0.01),
                           np.arange(count), np.full(count, 0.05))


def _with_lights(scene, sun, count: int) -> float:
    """Replace the sun's lights by `count` generated lights; returns the count's seconds."""
    if count:
        emit.emit(scene, [emit.LightBatch(sun=sun, lights=_lights(count), offset_m=0.05,
                                          reach_m=5.0)])
    else:
        emit.remove_generated(scene)
    bpy.context.view_layer.update()
    tick = time.perf_counter()
    count_lights(scene)
    return time.perf_counter() - tick


def _draw_ms(draws: int) -> float:
    times = []
    for _ in range(draws):
        tick = time.perf_counter()
        draw_sidebar(poll=True)
        times.append(time.perf_counter() - tick)
    return 1e3 * statistics.median(times)


def _light_panel_ms(scene, draws: int) -> float:
    """Median ms to draw a generated light's own Light properties panel, for a light with a
    partner (a return light's pair: the panel says whether the partner keeps it)."""
    from test_panel import draw
    from indirect_spotlights.ui.panel import DATA_PT_indirect_spotlight

    lights = emit.generated_lights(scene)
    if len(lights) < 2:
        return float("nan")
    first, second = lights[0], lights[1]
    first.indirect_spotlight.partner_id = second.indirect_spotlight.bake_id
    second.indirect_spotlight.partner_id = first.indirect_spotlight.bake_id
    count_lights(scene)
    times = []
    with bpy.context.temp_override(object=first):
        for _ in range(draws):
            tick = time.perf_counter()
            draw(DATA_PT_indirect_spotlight)
            times.append(time.perf_counter() - tick)
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lights", default="0,1000,10000")
    parser.add_argument("--draws", type=int, default=200)
    args = parser.parse_args()
    indirect_spotlights.register()
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    builders.small_level(scene)
    sun = builders.sun(scene, direction=(0.3, 0.2, -1.0))
    builders.camera(scene)
    scene.indirect_spotlights.resolution = 32
    assert bpy.ops.indirect_spotlights.bake() == {"FINISHED"}
    scene.indirect_spotlights.eval_done = True  # the evaluation's lines drawn too
    rows = []
    for count in (int(value) for value in args.lights.split(",")):
        count_s = _with_lights(scene, sun, count)
        assert scene.indirect_spotlights.light_count == count
        _draw_ms(10)  # warm up
        rows.append((count, _draw_ms(args.draws), count_s, _light_panel_ms(scene, args.draws)))
    # The same lights with no sun in the file (every button that bakes then asks whether
    # there is one).
    scene.indirect_spotlights.sun = None
    bpy.data.objects.remove(sun)
    bpy.context.view_layer.update()
    _draw_ms(10)
    no_sun_ms = _draw_ms(args.draws)
    base = rows[0][1]
    print(f"bpy {bpy.app.version_string}, {args.draws} draws each, median")
    print("| generated lights | ms per draw | ratio to the first | counting them, s | "
          "a light's own panel, ms |")
    print("|---|---|---|---|---|")
    for count, ms, count_s, light_ms in rows:
        print(f"| {count:,} | {ms:.3f} | {ms / base:.2f} | {count_s:.3f} | {light_ms:.3f} |")
    print(f"| {rows[-1][0]:,}, no sun in the file | {no_sun_ms:.3f} | {no_sun_ms / base:.2f} "
          "| | |")
    sys.stdout.flush()
    os._exit(0)  # the bpy module's teardown after registering can hang (tests/conftest.py)


if __name__ == "__main__":
    main()
