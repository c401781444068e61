"""The reflective shadow map (RSM) as plain arrays: the hand-over from capture to clustering.

No bpy here. A texel is one sample of the first surface the sun's rays hit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

# A texel's surface area is its sun-perpendicular footprint divided by cos(theta). At grazing
# incidence that ratio diverges; the stored area is clamped here. Flux does not depend on it.
MIN_COS_INCIDENCE = 0.05


COARSE_RESOLUTION = 256
"""The capture size a finer capture's lights are made as if at: its texel count sets the
adaptive budget (refine.default_budget), its pixels are the sample the adaptive splits and
the estimates take (refine.grid_sample)."""


@dataclass(frozen=True)
class ReflectiveShadowMap:
    """Lit texels of one sun, in world space.

    positions_m : ndarray, shape (n, 3), float64, metres (world space).
    normals : ndarray, shape (n, 3), float64, unit length, each facing the sun.
    flux_w : ndarray, shape (n, 3), float64, reflected flux per texel in W per RGB channel
        (albedo x sun strength x sun colour x texel footprint).
    surface_area_m2 : ndarray, shape (n,), float64, the surface area each texel covers.
    texel_size_m : float, edge of one square texel perpendicular to the sun.
    sun_direction : ndarray, shape (3,), unit vector the sun's light travels along.
    resolution : int, texels along each side of the map.
    sun_name : str, the sun lamp object's name.
    origin_m : ndarray, shape (3,), float64, the world point the map was rendered around:
        positions_m - origin_m are the texels' positions as rendered (local, full precision).
    pixel_index : ndarray, shape (n,), int64, each texel's row-major index in the rendered
        image of shape image_shape (h, w), row 0 at the top; None when not known.
    """

    positions_m: np.ndarray
    normals: np.ndarray
    flux_w: np.ndarray
    surface_area_m2: np.ndarray
    texel_size_m: float
    sun_direction: np.ndarray
    resolution: int
    sun_name: str
    origin_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    pixel_index: np.ndarray | None = None
    image_shape: tuple[int, int] | None = None

    def __post_init__(self):
        n = len(self.positions_m)
        for name in ("positions_m", "normals", "flux_w"):
            arr = getattr(self, name)
            if arr.shape != (n, 3):
                raise ValueError(f"{name} must have shape ({n}, 3), got {arr.shape}")
        if self.surface_area_m2.shape != (n,):
            raise ValueError(f"surface_area_m2 must have shape ({n},), got {self.surface_area_m2.shape}")
        if self.pixel_index is not None and self.pixel_index.shape != (n,):
            raise ValueError(f"pixel_index must have shape ({n},), got {self.pixel_index.shape}")

    @property
    def texel_count(self) -> int:
        return len(self.positions_m)

    def without(self, drop: np.ndarray) -> "ReflectiveShadowMap":
        """The map without the texels flagged in drop (n,) bool."""
        keep = ~drop
        return dataclasses.replace(
            self, positions_m=self.positions_m[keep], normals=self.normals[keep],
            flux_w=self.flux_w[keep], surface_area_m2=self.surface_area_m2[keep],
            pixel_index=None if self.pixel_index is None else self.pixel_index[keep])

    @property
    def coarse_step(self) -> int:
        """Texels of this map along one texel of a capture at COARSE_RESOLUTION of the same
        frame: round(resolution / COARSE_RESOLUTION), at least 1."""
        return max(1, int(round(self.resolution / COARSE_RESOLUTION)))

    @property
    def level_size_m(self) -> float:
        """The sun's view across (its longer side), metres."""
        return self.resolution * self.texel_size_m

    @property
    def total_flux_w(self) -> np.ndarray:
        """Summed flux, shape (3,), W per RGB channel."""
        return self.flux_w.sum(axis=0)


def surface_area_from_footprint(normals: np.ndarray, sun_direction: np.ndarray,
                                footprint_m2: float) -> np.ndarray:
    """Surface area per texel, shape (n,), m², from the footprint perpendicular to the sun.

    normals : (n, 3) unit, facing the sun; sun_direction : (3,) unit, direction light travels.
    """
    cos_incidence = np.clip(-(normals @ sun_direction), MIN_COS_INCIDENCE, 1.0)
    return footprint_m2 / cos_incidence


def _dominant_axis_class(normals: np.ndarray) -> np.ndarray:
    """0..5 per normal (n, 3): which of +x, -x, +y, -y, +z, -z it is closest to."""
    axis = np.argmax(np.abs(normals), axis=1)
    negative = normals[np.arange(len(normals)), axis] < 0.0
    return axis * 2 + negative


SMOOTHING_TAPS = 2
"""texture_smoothed_flux samples a (2 SMOOTHING_TAPS + 1)² grid of neighbours."""


def texture_smoothed_flux(flux_w: np.ndarray, normals: np.ndarray, pixel_index: np.ndarray,
                          image_shape: tuple[int, int], radius_texels: int,
                          color_range: float) -> np.ndarray:
    """Each texel's flux averaged with its neighbours of similar colour, shape (n, 3), W per
    channel: a range-limited (bilateral) average, for the colour test only.

    A texture whose colour varies continuously (noise, wood, dirt) would otherwise split a
    wall into hundreds of lights by colour, though a light cannot show detail finer than
    itself. The neighbours are a (2 SMOOTHING_TAPS + 1)² grid of image texels spread over
    radius_texels; one counts when its normal faces the same dominant axis and its colour
    direction (matching.chromaticity) is within color_range of the texel's. Colour steps
    larger than color_range (a red wall meeting a white one, a two-colour checker) are kept.
    flux_w, normals : (n, 3); pixel_index : (n,) row-major into image_shape (h, w).
    """
    from .matching import chromaticity  # matching has no dependency on rsm

    flux_w = np.asarray(flux_w, dtype=np.float64)
    if radius_texels < 1 or len(flux_w) == 0:
        return flux_w.copy()
    h, w = image_shape
    rows, cols = np.divmod(np.asarray(pixel_index, dtype=np.int64), w)
    step = max(1, int(round(min(radius_texels, max(h, w)) / SMOOTHING_TAPS)))
    group = np.full((h, w), -1, dtype=np.int8)  # -1: no lit texel there
    group[rows, cols] = _dominant_axis_class(normals)
    # Channel-first images (3, h, w): every operation below runs along whole image rows.
    chroma_image = np.zeros((3, h, w), dtype=np.float32)
    chroma_image[:, rows, cols] = chromaticity(flux_w).T
    flux_image = np.zeros((3, h, w), dtype=np.float32)  # W per channel
    flux_image[:, rows, cols] = flux_w.T
    # Shifted views of the whole image (slices, not gathers): each tap reads and writes
    # contiguous memory, and only the result is gathered at the lit texels. "Near" is
    # symmetric, so each mask of a tap (dy, dx) also serves the opposite tap (-dy, -dx).
    total = flux_image.copy()          # the centre tap: every texel is its own neighbour
    count = np.ones((h, w), dtype=np.float32)
    reach = step * SMOOTHING_TAPS
    limit2 = np.float32(color_range ** 2)
    for dy in range(0, reach + 1, step):
        for dx in range(-reach, reach + 1, step):
            if (dy == 0 and dx <= 0) or dy >= h or abs(dx) >= w:
                continue
            here = (slice(0, h - dy), slice(max(0, -dx), w - max(0, dx)))
            there = (slice(dy, h), slice(max(0, dx), w + min(0, dx)))
            difference = chroma_image[(slice(None),) + there] - chroma_image[(slice(None),) + here]
            np.square(difference, out=difference)
            near = (group[there] == group[here]) & (difference.sum(axis=0) < limit2)
            total[(slice(None),) + here] += flux_image[(slice(None),) + there] * near
            total[(slice(None),) + there] += flux_image[(slice(None),) + here] * near
            count[here] += near
            count[there] += near
    total, count = total[:, rows, cols].T, count[rows, cols]
    # count >= 1: every texel is its own neighbour. Single precision is plenty for a colour
    # direction (the test's limits are 0.1-ish); it halves the memory every tap streams.
    return (total / count[:, None]).astype(np.float64)
