"""The main job: bake the bundled Cornell box headless and show before/after.

Writes into out/demo/:
  cornell_box.blend         the sun-lit box, unbaked
  cornell_box_baked.blend   after the bake (through the same command as the CLI)
  report.json               the bake report
  before_after.png          sun only | sun + baked lights | Cycles one-bounce reference
Run: .venv/bin/python scripts/demo.py
"""

from __future__ import annotations

import json
import os
import sys

import bpy
import numpy as np

import indirect_spotlights
from indirect_spotlights.cli import run
from indirect_spotlights.demo import cornell_box

OUT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "out", "demo")
SIZE_PX = 240
SAMPLES = 64


def render_png(path: str, bounces: int, show_generated: bool) -> np.ndarray:
    """Render the open file's camera view with Cycles; returns RGBA float pixels (h, w, 4)."""
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = SAMPLES
    scene.cycles.max_bounces = bounces
    scene.cycles.diffuse_bounces = bounces
    scene.cycles.glossy_bounces = 0
    scene.cycles.transparent_max_bounces = 0
    scene.cycles.light_sampling_threshold = 0.0  # never drop weak bounce lights' samples
    scene.cycles.use_denoising = False
    scene.render.resolution_x = scene.render.resolution_y = SIZE_PX
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = path
    scene.view_settings.view_transform = "Standard"
    for ob in scene.objects:
        if ob.type == "LIGHT" and ob.indirect_spotlight.generated:
            ob.hide_render = not show_generated
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path)
    pixels = np.array(image.pixels[:], dtype=np.float32).reshape(SIZE_PX, SIZE_PX, 4)
    bpy.data.images.remove(image)
    return pixels


def save_strip(panels: list[np.ndarray], path: str) -> None:
    gap = np.ones((SIZE_PX, 4, 4), dtype=np.float32)
    strip = np.concatenate([p for panel in panels for p in (panel, gap)][:-1], axis=1)
    image = bpy.data.images.new("before_after", strip.shape[1], strip.shape[0], alpha=True)
    image.pixels[:] = strip.ravel()
    image.filepath_raw = path
    image.file_format = "PNG"
    image.save()
    bpy.data.images.remove(image)


def main() -> int:
    os.makedirs(OUT, exist_ok=True)
    indirect_spotlights.register()
    source = os.path.join(OUT, "cornell_box.blend")
    baked = os.path.join(OUT, "cornell_box_baked.blend")
    report_path = os.path.join(OUT, "report.json")
    cornell_box.build()
    bpy.ops.wm.save_as_mainfile(filepath=source)
    code = run(["bake", source, "--output", baked, "--json", report_path], open_file=True)
    if code != 0:
        return code

    bpy.ops.wm.open_mainfile(filepath=baked)
    before = render_png(os.path.join(OUT, "before.png"), bounces=0, show_generated=False)
    after = render_png(os.path.join(OUT, "after.png"), bounces=0, show_generated=True)
    reference = render_png(os.path.join(OUT, "reference.png"), bounces=1, show_generated=False)
    save_strip([before, after, reference], os.path.join(OUT, "before_after.png"))

    with open(report_path, encoding="utf-8") as stream:
        report = json.load(stream)
    print(f"demo: {report['lights']} lights from {report['texels']} texels in "
          f"{report['seconds']['total']:.2f} s; flux texels {np.round(report['flux_texels_w'], 4)} W, "
          f"lights {np.round(report['flux_lights_w'], 4)} W")
    print(f"demo: wrote {baked}, {report_path} and {os.path.join(OUT, 'before_after.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
