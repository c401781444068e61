"""A reflective shadow map of a procedural level, made in NumPy for benchmarks.

A 12 m x 12 m floor with coloured blocks of several heights, seen by a sun straight down:
what the thesis's 12 m test scene gives the clustering to do, at any resolution.
"""

from __future__ import annotations

import numpy as np

LEVEL_SIZE_M = 12.0


def synthetic_rsm(resolution: int, seed: int = 0, blocks: int = 24,
                  level_size_m: float = LEVEL_SIZE_M, jitter_texels: float = 0.0):
    """Texels (positions_m (n,3), normals (n,3), flux_w (n,3), area_m2 (n,)), n = resolution².

    Row-major texel order as a capture produces. Block tops are flat at their height; the
    floor is grey with a soft gradient; each block has its own colour. A larger level
    (level_size_m, metres) keeps the blocks' sizes; pass blocks in proportion to its area.
    jitter_texels moves each texel by up to that fraction of a texel along x and y: off the
    exact lattice, no two texels tie at a matching limit, so two implementations of the
    same method must agree texel for texel.
    """
    rng = np.random.default_rng(seed)
    LEVEL_SIZE_M = level_size_m  # noqa: N806 (the module default, overridden)
    texel_m = LEVEL_SIZE_M / resolution
    centres = (np.arange(resolution) + 0.5) * texel_m
    x, y = np.meshgrid(centres, centres, indexing="xy")
    height = np.zeros_like(x)
    albedo = np.empty(x.shape + (3,))
    albedo[...] = 0.6 + 0.1 * (x / LEVEL_SIZE_M)[..., None]
    for _ in range(blocks):
        x0, y0 = rng.uniform(0.0, LEVEL_SIZE_M - 2.0, size=2)
        w, d = rng.uniform(0.8, 2.5, size=2)
        inside = (x >= x0) & (x < x0 + w) & (y >= y0) & (y < y0 + d)
        height[inside] = rng.uniform(0.3, 3.0)
        albedo[inside] = rng.uniform(0.05, 0.9, size=3)
    n = resolution * resolution
    positions = np.stack([x.ravel(), y.ravel(), height.ravel()], axis=1)
    if jitter_texels:
        positions[:, 0:2] += rng.uniform(-jitter_texels, jitter_texels, (n, 2)) * texel_m
    normals = np.tile([0.0, 0.0, 1.0], (n, 1))
    flux = albedo.reshape(n, 3) * 3.0 * texel_m ** 2
    area = np.full(n, texel_m ** 2)
    return positions, normals, flux, area
