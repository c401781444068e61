"""The 12 m procedural level of synthetic_level.py as a Blender scene, for whole bakes.

The same random blocks (seed, sizes, heights, colours) as synthetic_rsm draws, built as boxes
on a 12 m x 12 m grey floor under a sun straight down, so that a bake captures, casts its
rays and clusters what the NumPy benchmarks give the clustering. Where blocks overlap, the
synthetic map shows the later one's top at its height; here the taller box shows.
"""

from __future__ import annotations

import numpy as np

from synthetic_level import LEVEL_SIZE_M

from indirect_spotlights.demo import scenes

FLOOR_GREY = 0.65
"""The floor's albedo: the synthetic map's grey, 0.6-0.7 across the level."""


def block_boxes(seed: int = 0, blocks: int = 24, level_size_m: float = LEVEL_SIZE_M):
    """[(low (3,) m, high (3,) m, albedo (3,))] as synthetic_rsm draws them."""
    rng = np.random.default_rng(seed)
    boxes = []
    for _ in range(blocks):
        x0, y0 = rng.uniform(0.0, level_size_m - 2.0, size=2)
        w, d = rng.uniform(0.8, 2.5, size=2)
        height = rng.uniform(0.3, 3.0)
        albedo = rng.uniform(0.05, 0.9, size=3)
        boxes.append(((x0, y0, 0.0), (x0 + w, y0 + d, height), tuple(albedo)))
    return boxes


def build_block_level(seed: int = 0, blocks: int = 24):
    """Reset to an empty file and build the level (floor from (0, 0) to (12, 12) m, top at
    z = 0) with its sun; returns the scene."""
    scene = scenes.reset()
    size = LEVEL_SIZE_M
    floor = scenes.diffuse_material("Floor", (FLOOR_GREY,) * 3)
    scenes.box(scene, "Floor", (0.0, 0.0, -0.2), (size, size, 0.0), floor)
    for index, (low, high, albedo) in enumerate(block_boxes(seed, blocks)):
        material = scenes.diffuse_material(f"Block {index}", albedo)
        scenes.box(scene, f"Block {index}", low, high, material)
    scenes.sun(scene, (0.0, 0.0, -1.0), 3.0)
    scenes.camera(scene, (size / 2, -4.0, 9.0), (size / 2, size / 2, 0.0), 60.0)
    return scene
