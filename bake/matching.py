"""The thesis's matching test (Orsvärn 2014, appendix A), vectorised over candidates.

Spotlight b matches sampler a when all four hold:
  distance   |p_b - p_a|          < distance_m
  direction  1 - n_a . n_b        < direction
  colour     |c^_a - c^_b|        < color        (c^ = rgb / |rgb|)
  depth      |(p_b - p_a) . n_a|  < depth_m      (the "positional angle" test)
The test is not symmetric: depth is measured along the sampler's own direction.
No bpy here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MatchLimits:
    """The four matching limits; the defaults are the thesis's (section 4.1)."""

    distance_m: float = 1.0
    direction: float = 0.1
    color: float = 0.1
    depth_m: float = 0.1

    def __post_init__(self):
        for name in ("distance_m", "direction", "color", "depth_m"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"matching limit {name} must be a positive number, got {value!r}")


def chromaticity(flux_w: np.ndarray) -> np.ndarray:
    """Colour direction rgb / |rgb|, shape (n, 3) from flux (n, 3).

    The thesis normalises the colour vector, which divides by zero for black. A colour of
    zero length gets the zero vector here: it matches other black texels only (distance 1 to
    any unit vector, far above any sensible colour limit).
    """
    flux_w = np.asarray(flux_w, dtype=np.float64)
    length = np.linalg.norm(flux_w, axis=-1, keepdims=True)
    return np.divide(flux_w, length, out=np.zeros_like(flux_w), where=length > 0.0)


def match_mask(sampler_position_m: np.ndarray, sampler_normal: np.ndarray,
               sampler_chroma: np.ndarray, positions_m: np.ndarray, normals: np.ndarray,
               chroma: np.ndarray, limits: MatchLimits) -> np.ndarray:
    """Which candidates match the sampler, shape (m,) bool.

    sampler_* : shape (3,); positions_m, normals, chroma : shape (m, 3) (metres, unit, unit).
    """
    offset = positions_m - sampler_position_m
    distance2 = np.einsum("ij,ij->i", offset, offset)
    depth = np.abs(offset @ sampler_normal)
    direction = 1.0 - normals @ sampler_normal
    color_diff = chroma - sampler_chroma
    color2 = np.einsum("ij,ij->i", color_diff, color_diff)
    return ((distance2 < limits.distance_m ** 2) & (direction < limits.direction)
            & (color2 < limits.color ** 2) & (depth < limits.depth_m))
