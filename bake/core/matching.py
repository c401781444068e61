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

from . import setting_table


@dataclass(frozen=True)
class MatchLimits:
    """The four matching limits; the defaults are the thesis's (section 4.1), written in
    setting_table.BAKE with the other settings."""

    distance_m: float = setting_table.default("distance_m")
    direction: float = setting_table.default("direction")
    color: float = setting_table.default("color")
    depth_m: float = setting_table.default("depth_m")

    def __post_init__(self):
        for name in ("distance_m", "direction", "color", "depth_m"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise ValueError(f"matching limit {name} must be a positive number, got {value!r}")


# How the bake keeps the metre limits sensible at any scale (limits_for_level). Texels
# farther apart than the distance limit never share a light, so a limit under a few texels
# makes nearly every texel its own light (a kilometre level at 256 texels has 4 m texels);
# a limit past the level's size merges whole walls (a millimetre model).
MIN_DISTANCE_TEXELS = 8.0
"""The bake's distance limit is at least this many texels."""
MAX_DISTANCE_LEVEL_FRACTION = 0.5
"""...and at most this fraction of the level's size (the sun's view across), unless that is
below the texel minimum."""


def limits_for_level(limits: MatchLimits, texel_size_m: float,
                     level_size_m: float) -> MatchLimits:
    """The limits a bake uses for an RSM of square texels of edge texel_size_m (metres) over a
    level level_size_m across (metres).

    The distance limit is clamped to [MIN_DISTANCE_TEXELS texels, MAX_DISTANCE_LEVEL_FRACTION
    of the level] (the lower bound wins when they cross), and the plane-depth limit is scaled
    by the same factor, so clusters keep their shape. Limits inside the range are used as
    given, in metres: the thesis's 1 m / 0.1 m hold for levels at least 2 m across with
    texels up to 0.125 m (up to 32 m across at 256 texels, 128 m at 1024). Outside it the
    limits scale with the level: a model scaled by k gets limits scaled by k, hence the same
    lights, scaled.
    """
    if not (texel_size_m > 0.0 and np.isfinite(texel_size_m)
            and level_size_m > 0.0 and np.isfinite(level_size_m)):
        raise ValueError(f"texel size and level size must be positive, got {texel_size_m!r}, "
                         f"{level_size_m!r}")
    low_m = MIN_DISTANCE_TEXELS * texel_size_m
    high_m = max(low_m, MAX_DISTANCE_LEVEL_FRACTION * level_size_m)
    distance_m = min(max(limits.distance_m, low_m), high_m)
    if distance_m == limits.distance_m:
        return limits
    scale = distance_m / limits.distance_m
    return MatchLimits(distance_m=distance_m, direction=limits.direction, color=limits.color,
                       depth_m=limits.depth_m * scale)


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
